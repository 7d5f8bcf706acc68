"""The public name of the packing fraction: ``packing_fraction``, with ``eta`` deprecated.

The formulas keep the paper's symbol eta in their code; the public keyword is the one
the Scene and the command line use (see :mod:`granlmp.theory`).
"""

from __future__ import annotations

import functools
import inspect
import sys
import warnings
from collections.abc import Callable
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])


def packing_fraction_keyword(fn: F) -> F:
    """Expose ``fn``'s parameter ``eta`` as ``packing_fraction``; ``eta=`` still works.

    Positional calls are unchanged; the keyword ``eta=`` gives a DeprecationWarning.

    Example
    -------
    >>> @packing_fraction_keyword
    ... def chi(dim, eta):
    ...     return eta
    >>> chi(3, packing_fraction=0.1)
    0.1
    """
    sig = inspect.signature(fn)
    if "eta" not in sig.parameters:  # pragma: no cover - a decoration mistake
        raise TypeError(f"{fn.__name__} has no parameter 'eta'")

    @functools.wraps(fn)
    def wrapper(*args: Any, **kw: Any) -> Any:
        if kw:
            if "packing_fraction" in kw:
                if "eta" in kw:
                    raise TypeError(f"{fn.__name__}() got both packing_fraction and eta")
                kw["eta"] = kw.pop("packing_fraction")
            elif "eta" in kw:
                warnings.warn(f"{fn.__name__}(eta=...) is deprecated; use packing_fraction=",
                              DeprecationWarning, stacklevel=2)
        return fn(*args, **kw)

    params = [p.replace(name="packing_fraction") if p.name == "eta" else p
              for p in sig.parameters.values()]
    wrapper.__signature__ = sig.replace(parameters=params)  # type: ignore[attr-defined]
    return wrapper  # type: ignore[return-value]


_WRAPPER_CODE = packing_fraction_keyword(lambda dim, eta: eta).__code__


def warn(message: str, category: type[Warning]) -> None:
    """``warnings.warn(message, category, stacklevel=2)`` as seen from outside the wrappers.

    The warning is attributed to the caller of the function that warns, skipping the
    frames of :func:`packing_fraction_keyword` wrappers (which are no caller of interest).
    """
    level, frame = 3, sys._getframe(2)
    while frame is not None and frame.f_code is _WRAPPER_CODE:
        level, frame = level + 1, frame.f_back
    warnings.warn(message, category, stacklevel=level)
