"""Text and Markdown renderings of results."""

from __future__ import annotations

import math
from typing import Any


def pm(v: Any, e: Any, digits: int = 4) -> str:
    """'v ± e' with None/NaN shown as '-'."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if e is None or (isinstance(e, float) and not math.isfinite(e)):
        return f"{v:.{digits}g}"
    return f"{v:.{digits}g} ± {e:.2g}"


def ratio(a: Any, b: Any) -> str:
    if a is None or b is None or b == 0:
        return "-"
    return f"{a / b:.4f}"


def error_basis(res: dict[str, Any]) -> str:
    """What the error bars were computed from, with a caution where they run low: groups
    of tracers (or time blocks) of fewer than 4 replicas miss the fluctuations of the
    box's collective modes (measured, README "Analysis": up to 2.9x low at packing 0.45)."""
    kind, nb = res.get("block_kind"), res.get("n_blocks")
    if kind is None:
        return "-"
    if kind == "replicas":
        return f"{nb} replicas"
    return (f"{nb} {'tracer groups' if kind == 'tracers' else 'time blocks'} of "
            f"{res.get('n_replicas', 1)} replica(s): can be too small in dense or "
            "near-unstable boxes; use n_replicas >= 4")


def result_rows(res: dict[str, Any]) -> list[tuple[str, Any]]:
    """Human-readable rows of one results dictionary."""
    h = res.get("homogeneity", {})
    rows = [
        ("engine", res["engine"]),
        ("D* Einstein", pm(res["D_einstein"], res["D_einstein_err"])),
        ("D* Green-Kubo", pm(res["D_green_kubo"], res["D_green_kubo_err"])),
        ("D* theory (Eq. 4.7/5.1)", pm(res["D_theory"], None)),
        ("D* theory, 2nd Sonine", pm(res.get("D_theory_sonine2"), None)),
        ("D* theory, converged Sonine", pm(res.get("D_theory_enskog"), None)),
        ("D_E/D_theory", ratio(res["D_einstein"], res["D_theory"])),
        ("phi measured / theory", f"{pm(res['phi_measured'], res.get('phi_measured_err'))}"
                                  f" / {res.get('phi_theory', float('nan')):.4g}"),
        ("zeta* measured / theory", f"{pm(res['zeta_measured'], res.get('zeta_measured_err'))}"
                                    f" / {res.get('zeta_theory', float('nan')):.4g}"),
        ("omega1* fit / theory", f"{pm(res['omega1_fit'], res.get('omega1_fit_err'))}"
                                 f" / {res.get('omega1_theory', float('nan')):.4g}"),
        ("collisions per particle", res["collisions_per_particle"]),
        ("homogeneous", f"{h.get('homogeneous')} (flags: {', '.join(h.get('flags', [])) or '-'})"),
        ("diffusive regime reached", res.get("diffusive", True)),
        ("error bars from", error_basis(res)),
        ("wall / cpu s", f"{res['wall_s']:.3g} / {res['cpu_s']:.3g}"),
    ]
    return rows
