"""The error budget of a quoted D*: every source of error, relative and one-sigma.

Each component is a relative one-sigma error on D* (``None`` where it does not apply or
was not assessed, with the reason in ``notes``); ``total`` adds the assessed components
in quadrature and ``dominant`` names the largest.

Example
-------
>>> b = ErrorBudget(statistical=0.004, fit_window=0.01)
>>> round(b.total, 5), b.dominant
(0.01077, 'fit_window')
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

#: the components, in the order they are reported (JSON keys scripts may rely on)
COMPONENTS = ("statistical", "fit_window", "finite_size", "concentration", "softness")


@dataclass(frozen=True)
class ErrorBudget:
    """Relative one-sigma errors on D*; ``None`` where a component does not apply."""

    #: spread of independent blocks (replicas by default)
    statistical: float | None = None
    #: relative uncertainty of the statistical bar itself, about 1/sqrt(2(B-1))
    statistical_uncertainty: float | None = None
    #: how far D* moves over defensible fit windows
    fit_window: float | None = None
    #: the periodic box's effect on D*
    finite_size: float | None = None
    #: the impurities' effect on the bath (tracer limit)
    concentration: float | None = None
    #: soft-sphere bias against hard spheres (LAMMPS only)
    softness: float | None = None
    #: why a component is None, or how it was assessed
    notes: dict[str, str] = field(default_factory=dict)

    @property
    def total(self) -> float | None:
        """The assessed components added in quadrature (None if none is assessed)."""
        vals = [v for v in (getattr(self, c) for c in COMPONENTS) if v is not None]
        return math.sqrt(sum(v * v for v in vals)) if vals else None

    @property
    def dominant(self) -> str | None:
        """The name of the largest assessed component."""
        vals = [(getattr(self, c), c) for c in COMPONENTS if getattr(self, c) is not None]
        return max(vals)[1] if vals else None

    def to_dict(self) -> dict[str, Any]:
        """JSON form: the components, ``statistical_uncertainty``, ``total``, ``dominant``
        and ``notes``."""
        out: dict[str, Any] = {c: getattr(self, c) for c in COMPONENTS}
        out["statistical_uncertainty"] = self.statistical_uncertainty
        out["total"] = self.total
        out["dominant"] = self.dominant
        out["notes"] = dict(self.notes)
        return out
