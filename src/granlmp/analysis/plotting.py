"""Curves of :class:`~granlmp.analysis.diffusion.Results` on matplotlib Axes, with theory.

Measured curves carry their one-sigma band; the theory curves are the first-cumulant
forms of DBL: C_vv*(s) (Eq. 4.2), MSD*(s) (Eq. 4.3a) and D*(s) (Eq. 4.4), and for D*(s)
the second-Sonine and converged Enskog-Lorentz D* as horizontal lines. Used by
:meth:`DiffusionAnalysis.plot <granlmp.analysis.diffusion.DiffusionAnalysis.plot>` and by
the figures the workflow writes (:mod:`granlmp.workflow.plots`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from granlmp.analysis.diffusion import Results


@dataclass(frozen=True)
class CurveSpec:
    """What one kind of figure shows: axis label, Results attributes, scale."""

    ylabel: str
    attr: str
    err_attr: str
    observable: str
    logy: bool


KINDS: dict[str, CurveSpec] = {
    "msd": CurveSpec("MSD*(s) = <|q*(s)-q*(0)|^2>", "msd", "msd_err", "msd", False),
    "cvv": CurveSpec("C_vv*(s)", "cvv", "cvv_err", "vacf", True),
    "D_s": CurveSpec("D*(s) (Green-Kubo, Eq. 3.20)", "D_gk_s", "D_gk_s_err", "vacf", False),
}


def spec(kind: str) -> CurveSpec:
    """The :class:`CurveSpec` of ``kind`` (ValueError naming the allowed kinds)."""
    if kind not in KINDS:
        raise ValueError(f"kind: must be one of {tuple(KINDS)}, got {kind!r}")
    return KINDS[kind]


def has_curve(results: Results, kind: str) -> bool:
    """Whether ``results`` hold the curve of ``kind`` (its observable was analysed)."""
    return bool(np.asarray(getattr(results, spec(kind).attr)).size)


def theory_curves(theory: dict[str, Any], s: np.ndarray, dim: int) -> dict[str, np.ndarray]:
    """First-cumulant forms: C_vv* (Eq. 4.2), MSD* (Eq. 4.3a), D*(s) (Eq. 4.4).

    ``theory`` is a :func:`granlmp.theory.theory_table` (keys ``omega1``, ``phi``, ``D``).
    """
    from granlmp.theory import C_vv_star, D_star_of_s, msd_star

    w, phi = theory["omega1"], theory["phi"]
    return {
        "cvv": C_vv_star(s, w),
        "msd": msd_star(s, dim, phi, w),
        "D_s": D_star_of_s(s, theory["D"], w),
    }


def new_axes() -> Axes:
    """A fresh figure's Axes (pyplot, so it shows in a notebook)."""
    import matplotlib.pyplot as plt

    _, ax = plt.subplots(figsize=(5.5, 4))
    return ax


def plot_measured(ax: Axes, results: Results, kind: str, label: str | None = None) -> None:
    """The measured curve of ``kind`` with its one-sigma band."""
    sp = spec(kind)
    if not has_curve(results, kind):
        raise ValueError(f"kind: {kind!r} needs the observable {sp.observable!r}, which "
                         f"these results do not hold (observables {results.observables})")
    y, e = getattr(results, sp.attr), getattr(results, sp.err_attr)
    (line,) = ax.plot(results.s, y, label=label)
    ax.fill_between(results.s, y - e, y + e, alpha=0.3, color=line.get_color())


def plot_theory(ax: Axes, kind: str, theory: dict[str, Any], dim: int, s_max: float) -> None:
    """The theory curve of ``kind`` on [0, s_max] (and, for D_s, the Sonine lines)."""
    s = np.linspace(0.0, s_max, 400)
    spec(kind)
    ax.plot(s, theory_curves(theory, s, dim)[kind], "k--", label="theory (first cumulant)")
    if kind == "D_s":
        for key, style in (("D_sonine2", ":"), ("D_enskog", "-.")):
            v = theory.get(key)
            if v is not None and math.isfinite(v):
                ax.axhline(v, color="gray", ls=style, label=key)


def decorate(ax: Axes, kind: str, s_max: float, omega1: float | None) -> None:
    """Axis labels, legend, and for C_vv* a log scale over its decay (8/omega1)."""
    sp = spec(kind)
    if sp.logy:
        ax.set_yscale("log")
        ax.set_ylim(1e-3, 1.2)
        if omega1 is not None and math.isfinite(omega1) and omega1 > 0:
            ax.set_xlim(0, min(s_max, 8.0 / omega1))
    ax.set_xlabel("s (collision number)")
    ax.set_ylabel(sp.ylabel)
    ax.legend(fontsize=8)
