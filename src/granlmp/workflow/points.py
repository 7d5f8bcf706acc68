"""Names of sweep grid points, shared by the sweep runner and its report."""

from __future__ import annotations

from typing import Any


def point_name(point: dict[str, Any], sep: str = ",") -> str:
    """``"alpha=0.9,packing_fraction=0.1"``: the point's settings in their given order.

    Example
    -------
    >>> point_name({"alpha": 0.9, "packing_fraction": 0.1}, ", ")
    'alpha=0.9, packing_fraction=0.1'
    """
    return sep.join(f"{k}={v}" for k, v in point.items())
