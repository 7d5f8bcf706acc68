"""Figures of MSD*(s), C_vv*(s) and D*(s) for one or more engines, with theory curves."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from granlmp.analysis.diffusion import Results


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def theory_curves(theory: dict[str, Any], s: np.ndarray, dim: int) -> dict[str, np.ndarray]:
    """First-cumulant forms: C_vv* (Eq. 4.2), MSD* (Eq. 4.3a), D*(s) (Eq. 4.4)."""
    from granlmp.theory import C_vv_star, D_star_of_s, msd_star

    w, phi = theory["omega1"], theory["phi"]
    return {
        "cvv": C_vv_star(s, w),
        "msd": msd_star(s, dim, phi, w),
        "D_s": D_star_of_s(s, theory["D"], w),
    }


def plot_observables(results: dict[str, Results], theory: dict[str, Any], out_dir: Path,
                     dim: int, prefix: str = "") -> list[str]:
    """Write ``{prefix}msd.png``, ``{prefix}cvv.png`` and ``{prefix}D_s.png``; return names."""
    plt = _plt()
    out_dir = Path(out_dir)
    s_max = max(r.s[-1] for r in results.values())
    s_th = np.linspace(0, s_max, 400)
    names = []
    curves = theory_curves(theory, s_th, dim)
    specs = [
        ("msd", "MSD*(s) = <|q*(s)-q*(0)|^2>", "msd", "msd_err", False),
        ("cvv", "C_vv*(s)", "cvv", "cvv_err", True),
        ("D_s", "D*(s) (Green-Kubo, Eq. 3.20)", "D_gk_s", "D_gk_s_err", False),
    ]
    for key, ylabel, attr, err_attr, logy in specs:
        # a curve whose observable the Scene leaves out was not computed: no figure
        if not any(getattr(r, attr).size for r in results.values()):
            continue
        fig, ax = plt.subplots(figsize=(5.5, 4))
        for engine, r in results.items():
            y, e = getattr(r, attr), getattr(r, err_attr)
            if not y.size:
                continue
            ax.plot(r.s, y, label=engine)
            ax.fill_between(r.s, y - e, y + e, alpha=0.3)
        ax.plot(s_th, curves[key], "k--", label="theory (first cumulant)")
        if key == "D_s":
            for tk, style in (("D_sonine2", ":"), ("D_enskog", "-.")):
                if theory.get(tk) is not None:
                    ax.axhline(theory[tk], color="gray", ls=style, label=tk)
        if logy:
            ax.set_yscale("log")
            ax.set_ylim(1e-3, 1.2)
            ax.set_xlim(0, min(s_max, 8.0 / theory["omega1"]))
        ax.set_xlabel("s (collision number)")
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=8)
        fig.tight_layout()
        name = f"{prefix}{key}.png"
        fig.savefig(out_dir / name, dpi=110)
        plt.close(fig)
        names.append(name)
    return names
