"""Why box size matters: D* of one inelastic state at boxes below, near and above L_c.

One HCS state (default: 3D, packing fraction 0.1, alpha = 0.8, self-diffusion) is run
with the event-driven engine at several box sides L, chosen as multiples of the
predicted shear-instability length L_c (granlmp.theory.instability_lengths). The
figure shows D*/D*_theory and the window mean of the transverse-velocity energy ratio
against L/L_c: below L_c the ratio stays near 1 and D* is flat; above it vortices grow,
the ratio rises, and D* is biased upwards.

    python benchmarks/study_box_size.py [--ratios 0.5 0.8 1.2 2] [--engine edmd] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from granlmp.scene import Scene
from granlmp.theory import instability_lengths, number_density
from granlmp.workflow.run import run_scene


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dim", type=int, default=3)
    ap.add_argument("--packing-fraction", "--eta", dest="eta", type=float, default=0.1)
    ap.add_argument("--alpha", type=float, default=0.8)
    ap.add_argument("--ratios", type=float, nargs="+", default=[0.5, 0.8, 1.2, 2.0])
    ap.add_argument("--s-max", type=float, default=40.0)
    ap.add_argument("--engine", default="edmd")
    ap.add_argument("--out", default="runs/study_box_size")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    lc = instability_lengths(a.dim, a.eta, a.alpha)["shear"]
    rows = []
    for r in a.ratios:
        n = max(50, int(round(number_density(a.dim, a.eta) * (r * lc) ** a.dim)))
        sc = Scene.from_dict({"dim": a.dim, "n_particles": n, "packing_fraction": a.eta,
                              "alpha": a.alpha, "s_equilibrate": 2.0, "s_max": a.s_max,
                              "sample_interval": 0.05,
                              "tracers": {"count": min(n, 2000)}}, warn=False)
        res = run_scene(sc, a.engine, Path(a.out) / f"ratio{r:g}", progress=not a.json,
                        plots=False)
        h = res["homogeneity"]
        rows.append({"L_over_Lc": sc.box_length / lc, "n_particles": n,
                     "D_einstein": res["D_einstein"], "D_einstein_err": res["D_einstein_err"],
                     "D_theory": res["D_theory"],
                     "transverse_ratio_mean": h.get("transverse_ratio_mean"),
                     "structure_factor_kmin_mean": h.get("structure_factor_kmin_mean"),
                     "flags": h.get("flags")})
    if a.json:
        print(json.dumps(rows, indent=2))
    else:
        print(f"L_c(shear) = {lc:.3g} sigma at d={a.dim}, eta={a.eta}, alpha={a.alpha}")
        print("| L/L_c | N | D*/D*_th | transverse ratio | S(k_min) | flags |")
        print("|---|---|---|---|---|---|")
        for r in rows:
            print(f"| {r['L_over_Lc']:.2f} | {r['n_particles']} | "
                  f"{r['D_einstein'] / r['D_theory']:.3f} ± "
                  f"{r['D_einstein_err'] / r['D_theory']:.3f} | "
                  f"{r['transverse_ratio_mean']:.2f} | {r['structure_factor_kmin_mean']:.2f} | "
                  f"{','.join(r['flags']) or '-'} |")
    _plot(rows, Path(a.out) / "box_size.png")


def _plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = [r["L_over_Lc"] for r in rows]
    y = [r["D_einstein"] / r["D_theory"] for r in rows]
    e = [r["D_einstein_err"] / r["D_theory"] for r in rows]
    t = [r["transverse_ratio_mean"] or math.nan for r in rows]
    fig, ax = plt.subplots(figsize=(5.5, 4))
    ax.errorbar(x, y, yerr=e, marker="o", capsize=3, label="D*/D*_theory")
    ax.axvline(1.0, color="k", ls=":")
    ax.set_xlabel("L / L_c (shear mode)")
    ax.set_ylabel("D* / D*_theory")
    ax2 = ax.twinx()
    ax2.plot(x, t, "s--", color="C3", label="transverse-mode energy ratio")
    ax2.set_yscale("log")
    ax2.set_ylabel("transverse ratio (1 = homogeneous)", color="C3")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
