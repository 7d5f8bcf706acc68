"""How the box shapes D*: measured box series beside the mode-coupling box term.

Three states, event-driven engine, self-diffusion with every particle tagged, one common
fit window s in [2, 20] (units of the collision number s) for every box:

* elastic hard spheres at n sigma^3 = 0.5, N = 300 ... 100000 (the Yeh-Hummer regime);
* the rescaled cooling state at packing fraction 0.1, alpha = 0.9 and 0.8, at box sides
  0.3 ... 0.95 L_shear (granlmp.theory.instability_lengths);
* (``e0.1``) elastic spheres at packing 0.1 in the boxes of the alpha = 0.8 series: the
  same k_min times mean free path, without the cooling enhancement;
* (``disks``) elastic disks at packing fraction 0.35, N = 200 ... 30000, and (``disks-a0.9``)
  the rescaled cooling state of disks at alpha = 0.9, 0.4 ... 0.9 L_shear, both over the
  longer window s in [10, 100] (d = 2 has no infinite-box limit: only the differences
  between boxes are compared with granlmp.theory.finite_size.box_difference).

For every box the script prints D* (replica error bars), the predicted box term
(granlmp.theory.finite_size.box_term over the same window, with its uncertainty from
the transport coefficients), the measured and predicted differences to the smallest
box, the fitted amplitude of the box law, and the transverse-mode energy ratio beside
its prediction k^2/(k^2 - k_perp^2) at the box's smallest wavevector. One figure per
state goes to --figures (default docs/; the two disk states share docs/finite-size-disks.png).

    python benchmarks/study_finite_size.py [--states elastic a0.9 a0.8 e0.1 disks disks-a0.9]
        [--quick] [--json]

``--quick`` runs small series (seconds; for tests). Trajectories are cached in --out,
so a second call only re-analyses.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from granlmp.scene import Scene
from granlmp.theory import chi, number_density, theory_table
from granlmp.theory.finite_size import (
    Hydro,
    box_difference,
    box_term,
    box_term_uncertainty,
    hydro,
    yeh_hummer_shift,
)
from granlmp.workflow.box_series import _box_point, fit_box_law, measure_box

WINDOW = (2.0, 20.0)
#: boxes with k_min lambda below this count as hydrodynamic in the restricted fit
K_LAMBDA_MAX = 0.5
S_MAX = 60.0
DS = 0.2
#: elastic: (N, replicas, s_max), about 4e4 tagged particle-replicas per box (at most
#: 20000 tagged per replica); the largest box runs half as long (CPU)
ELASTIC = [(300, 128, S_MAX), (1000, 40, S_MAX), (3000, 16, S_MAX), (10000, 4, S_MAX),
           (30000, 4, S_MAX), (100000, 4, 30.0)]
RATIOS = (0.3, 0.45, 0.6, 0.75, 0.85, 0.95)
QUICK_ELASTIC = [(300, 8, S_MAX), (1000, 4, S_MAX)]
QUICK_RATIOS = (0.45, 0.75)
#: disks: a dense state (k_min lambda <= 0.12 in every elastic box) and a window long enough that
#: the boxes up to N ~ 1000 relax inside it (L^2/(4 pi^2 (nu + D)) < 25 in units of s)
PHI_2D = 0.35
WINDOW_2D = (10.0, 100.0)
S_MAX_2D = 300.0
DS_2D = 0.5
#: elastic disks: (N, replicas), 1.2e5 tagged particle-replicas per box (measured: 0.23-0.43%
#: on D* up to N = 1000, 0.56-0.97% above, where the box's frozen modes dominate)
DISKS = [(200, 600), (500, 240), (1000, 120), (3000, 40), (10000, 12), (30000, 6)]
RATIOS_2D = (0.4, 0.5, 0.6, 0.7, 0.8, 0.9)
QUICK_DISKS = [(200, 8), (1000, 4)]
QUICK_RATIOS_2D = (0.5, 0.8)


@dataclass(frozen=True)
class Row:
    """One box: the measurement and the predictions beside it."""

    state: str
    n_particles: int
    n_replicas: int
    box_length: float
    L_over_L_shear: float | None
    D: float
    D_err: float
    box_term: float
    box_term_err: float
    diff_measured: float
    diff_measured_err: float
    diff_predicted: float
    yh_static: float | None
    k_lambda: float
    transverse_ratio: float | None
    transverse_predicted: float | None
    cpu_s: float
    #: d = 2: the static logarithm T ln(L/L_0)/(4 pi (eta + rho D)) to the smallest box
    diff_static: float | None = None


def mean_free_path(packing_fraction: float, dim: int = 3) -> float:
    """Enskog mean free path lambda = 1/(sqrt2 pi n sigma^2 chi) (d = 3), with the
    cross-section 2 sigma in place of pi sigma^2 for d = 2."""
    cross = math.pi if dim == 3 else 2.0
    return 1.0 / (math.sqrt(2.0) * cross * number_density(dim, packing_fraction)
                  * chi(dim, packing_fraction))


def elastic_scene(n: int, reps: int, s_max: float = S_MAX) -> Scene:
    return Scene.from_dict({"dim": 3, "n_particles": n, "reduced_density": 0.5, "alpha": 1.0,
                            "s_equilibrate": 2.0, "s_max": s_max, "sample_interval": DS,
                            "n_replicas": reps, "observables": ["msd", "homogeneity"],
                            "tracers": {"count": min(n, 20000)}}, warn=False)


def cooling_scene(alpha: float, x: float, quick: bool = False, dim: int = 3) -> Scene:
    """The rescaled HCS in a box of x L_shear (d = 3: packing 0.1; d = 2: PHI_2D and the
    2D window's s_max); equilibrated for three growth times 1/(2 nu (k_min^2 - k_perp^2))
    of the slowest transverse mode's energy."""
    phi, s_max, ds = (0.1, S_MAX, DS) if dim == 3 else (PHI_2D, S_MAX_2D, DS_2D)
    h = hydro(dim, phi, alpha, theory_table(dim, phi, alpha)["D"])
    n = round(h.n * (x * h.L_shear) ** dim)
    # d = 2: the window is five times longer; half the particle-replicas (CPU)
    target = (4e3 if quick else 4e4) / (1 if dim == 3 else 2)
    reps = min(400, max(4, round(target / n)))
    g = h.nu * ((2 * math.pi / (x * h.L_shear)) ** 2 - h.k_perp**2) * h.s_unit
    seq = round(max(5.0, 3.0 / (2 * g)), 1)
    return Scene.from_dict({"dim": dim, "n_particles": n, "packing_fraction": phi,
                            "alpha": alpha, "s_equilibrate": seq, "s_max": s_max,
                            "sample_interval": ds, "n_replicas": reps,
                            "observables": ["msd", "homogeneity"]}, warn=False)


def disk_scene(n: int, reps: int) -> Scene:
    """Elastic disks at PHI_2D, every particle tagged up to 20000 per replica."""
    return Scene.from_dict({"dim": 2, "n_particles": n, "packing_fraction": PHI_2D,
                            "alpha": 1.0, "s_equilibrate": 5.0, "s_max": S_MAX_2D,
                            "sample_interval": DS_2D, "n_replicas": reps,
                            "observables": ["msd"], "tracers": {"count": min(n, 20000)}},
                           warn=False)


def dilute_elastic_scene(x: float, quick: bool = False) -> Scene:
    """Elastic spheres at packing 0.1 in the boxes of the alpha = 0.8 series (x L_shear of
    alpha = 0.8): the same k_min lambda without the cooling enhancement."""
    sc = cooling_scene(0.8, x, quick)
    return sc.replace(alpha=1.0, s_equilibrate=5.0)


def state_scenes(state: str, out: Path, quick: bool) -> tuple[list[Scene], list[Path]]:
    """The Scenes of one state's series and their cache folders."""
    ratios = QUICK_RATIOS if quick else RATIOS
    if state == "elastic":
        scenes = [elastic_scene(n, r, t) for n, r, t in (QUICK_ELASTIC if quick else ELASTIC)]
        dirs = [out / "elastic" / f"N{sc.n_particles}" for sc in scenes]
    elif state == "e0.1":
        scenes = [dilute_elastic_scene(x, quick) for x in ratios]
        dirs = [out / "elastic0.1" / f"x{x}" for x in ratios]
    elif state == "disks":
        scenes = [disk_scene(n, r) for n, r in (QUICK_DISKS if quick else DISKS)]
        dirs = [out / "disks" / f"N{sc.n_particles}" for sc in scenes]
    elif state.startswith("disks-a"):
        alpha = float(state[len("disks-a"):])
        ratios = QUICK_RATIOS_2D if quick else RATIOS_2D
        scenes = [cooling_scene(alpha, x, quick, dim=2) for x in ratios]
        dirs = [out / f"disks-alpha{alpha}" / f"x{x}" for x in ratios]
    else:
        alpha = float(state[1:])
        scenes = [cooling_scene(alpha, x, quick) for x in ratios]
        dirs = [out / f"alpha{alpha}" / f"x{x}" for x in ratios]
    if quick:
        dirs = [d.parent / (d.name + "_quick") for d in dirs]
    return scenes, dirs


def run_state(state: str, out: Path, quick: bool) -> tuple[list[Row], dict]:
    scenes, dirs = state_scenes(state, out, quick)
    sc0 = scenes[0]
    win, ds = (WINDOW, DS) if sc0.dim == 3 else (WINDOW_2D, DS_2D)
    meas = [measure_box(sc, d, win) for sc, d in zip(scenes, dirs, strict=True)]
    D_ref = float(np.average([m.D for m in meas], weights=[1 / m.D_err**2 for m in meas]))
    pts = [_box_point(m, D_ref, ds) for m in meas]
    h = hydro(sc0.dim, sc0.packing_fraction, sc0.alpha, D_ref)
    L0 = pts[0].box_length
    rows = []
    for sc, p in zip(scenes, pts, strict=True):
        kmin2 = (2 * math.pi / p.box_length) ** 2
        a_pred = kmin2 / (kmin2 - h.k_perp**2)
        rows.append(Row(
            state=state, n_particles=p.n_particles, n_replicas=sc.n_replicas,
            box_length=p.box_length, L_over_L_shear=p.L_over_L_shear, D=p.D, D_err=p.D_err,
            box_term=p.box_term, box_term_err=p.box_term_err,
            diff_measured=p.D - pts[0].D, diff_measured_err=math.hypot(p.D_err, pts[0].D_err),
            diff_predicted=box_difference(h, p.box_length, L0, win, ds),
            yh_static=yeh_hummer_shift(h, p.box_length)
            if sc.alpha == 1.0 and sc.dim == 3 else None,
            k_lambda=2 * math.pi / p.box_length * mean_free_path(sc.packing_fraction, sc.dim),
            transverse_ratio=p.transverse_ratio_mean, transverse_predicted=a_pred,
            cpu_s=p.cpu_s,
            diff_static=box_difference(h, p.box_length, L0) if sc.dim == 2 else None))
    has_limit = sc0.alpha == 1.0 and sc0.dim == 3
    series = fit_box_law(pts, has_limit=has_limit)
    hydro_pts = [p for p, r in zip(pts, rows, strict=True) if r.k_lambda < K_LAMBDA_MAX]
    restricted = fit_box_law(hydro_pts, has_limit=has_limit) if len(hydro_pts) >= 3 else None
    # one free constant, amplitude fixed at the theory's 1
    w = np.array([1 / p.D_err**2 for p in pts])
    off = np.array([p.D - p.box_term for p in pts])
    c0 = float(np.sum(w * off) / np.sum(w))
    chi2_fixed = float(np.sum(w * (off - c0) ** 2) / (len(pts) - 1))
    summary = {"state": state, "dim": sc0.dim, "window": list(win), "D_ref": D_ref,
               "L_shear": h.L_shear,
               "amplitude": series.amplitude, "amplitude_err": series.amplitude_err,
               "chi2_per_dof_free": series.chi2_per_dof, "D_inf_fit": series.D_inf,
               "D_inf_fit_err": series.D_inf_err, "offset_theory": c0,
               "offset_theory_err": float(1 / math.sqrt(np.sum(w))),
               "chi2_per_dof_theory": chi2_fixed,
               "restricted": None if restricted is None else {
                   "n_boxes": len(hydro_pts), "amplitude": restricted.amplitude,
                   "amplitude_err": restricted.amplitude_err,
                   "chi2_per_dof": restricted.chi2_per_dof, "D_inf": restricted.D_inf,
                   "D_inf_err": restricted.D_inf_err}}
    if sc0.dim == 2 and sc0.alpha == 1.0:
        summary["static_log"] = static_log_fits(rows, h, win)
    return rows, summary


def static_log_fits(rows: list[Row], h: Hydro, window: tuple[float, float]) -> list[dict]:
    """Weighted fits of D*(L) = a + c T ln(L)/(4 pi (eta + rho D)) (D* units; theory c = 1):
    over every box, and over the boxes whose slowest transverse relaxation
    L^2/(4 pi^2 (nu + D)) is below a quarter of the window's end (near the static regime)."""
    unit = h.to_star(1.0 / (4.0 * math.pi * (h.eta + h.n * h.D)))
    t_rel = [r.box_length**2 / (4 * math.pi**2 * (h.nu + h.D)) / h.s_unit for r in rows]
    fits = []
    for label, keep in (("all boxes", [True] * len(rows)),
                        ("L^2/(4 pi^2 (nu + D)) < s_hi/4",
                         [t < 0.25 * window[1] for t in t_rel])):
        sel = [r for r, k in zip(rows, keep, strict=True) if k]
        if len(sel) < 3:
            continue
        x = np.array([unit * math.log(r.box_length) for r in sel])
        y = np.array([r.D for r in sel])
        w = np.array([1 / r.D_err**2 for r in sel])
        A = np.stack([np.ones_like(x), x], axis=1)
        cov = np.linalg.inv(A.T @ (w[:, None] * A))
        a, c = cov @ (A.T @ (w * y))
        chi2 = float(np.sum(w * (y - a - c * x) ** 2) / (len(sel) - 2))
        fits.append({"boxes": label, "n_boxes": len(sel), "c": float(c),
                     "c_err": float(math.sqrt(cov[1, 1])), "a": float(a),
                     "chi2_per_dof": chi2})
    return fits


def table(rows: list[Row], summary: dict) -> str:
    last = "D* + Yeh-Hummer (static)" if rows[0].yh_static is not None else \
        "transverse ratio (pred.)"
    out = [f"### {summary['state']}", "",
           "| N | R | L/sigma | L/L_shear | k_min lambda | D* measured | D* - D*(smallest) |"
           f" predicted | box term | {last} |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        x = "-" if r.L_over_L_shear is None else f"{r.L_over_L_shear:.2f}"
        tr = "-" if r.transverse_ratio is None else \
            f"{r.transverse_ratio:.2f} ({r.transverse_predicted:.2f})"
        if r.yh_static is not None:  # elastic: the static Yeh-Hummer value instead
            tr = f"{r.D + r.yh_static:.5f}"
        out.append(f"| {r.n_particles} | {r.n_replicas} | {r.box_length:.2f} | {x} | "
                   f"{r.k_lambda:.2f} | "
                   f"{r.D:.5f} ± {r.D_err:.5f} | {r.diff_measured:+.5f} ± "
                   f"{r.diff_measured_err:.5f} | {r.diff_predicted:+.5f} | "
                   f"{r.box_term:+.5f} ± {r.box_term_err:.5f} | {tr} |")
    s = summary
    out += ["", f"amplitude of the box law (free fit) c = {_num(s['amplitude'], '.3f')} ± "
            f"{_num(s['amplitude_err'], '.3f')}, chi2/dof = "
            f"{_num(s['chi2_per_dof_free'], '.2f')}; with c = 1: D* - box term = "
            f"{_num(s['offset_theory'], '.5f')} ± {_num(s['offset_theory_err'], '.5f')}, "
            f"chi2/dof = {_num(s['chi2_per_dof_theory'], '.2f')}"]
    rs = s["restricted"]
    if rs is not None:
        out.append(f"boxes with k_min lambda < {K_LAMBDA_MAX} only ({rs['n_boxes']}): c = "
                   f"{_num(rs['amplitude'], '.3f')} ± {_num(rs['amplitude_err'], '.3f')}, "
                   f"chi2/dof = {_num(rs['chi2_per_dof'], '.2f')}"
                   + ("" if rs["D_inf"] is None else
                      f", D* without the box = {rs['D_inf']:.5f} ± {rs['D_inf_err']:.5f}"))
    if s["D_inf_fit"] is not None:
        out.append(f"D* without the box (free fit) = {s['D_inf_fit']:.5f} ± "
                   f"{s['D_inf_fit_err']:.5f}")
    return "\n".join(out)


def table_2d(rows: list[Row], summary: dict) -> str:
    """The disk series: measured two-box differences beside the windowed and the static
    prediction (no box term: d = 2 has no infinite-box limit)."""
    h = hydro(2, PHI_2D, 1.0 if summary["state"] == "disks" else
              float(summary["state"][len("disks-a"):]), summary["D_ref"])
    lo, hi = summary["window"]
    out = [f"### {summary['state']}", "",
           "| N | R | L/sigma | L/L_shear | k_min lambda | 1/Gamma(k_min) (s) | "
           "D* measured | D* - D*(smallest) | predicted (window) | ratio | no window |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for i, r in enumerate(rows):
        x = "-" if r.L_over_L_shear is None else f"{r.L_over_L_shear:.2f}"
        k2 = (2 * math.pi / r.box_length) ** 2
        t_rel = 1.0 / (h.nu * (k2 - h.k_perp**2) + h.D * k2) / h.s_unit
        ratio = "-" if i == 0 else f"{r.diff_measured / r.diff_predicted:.3f} ± " \
            f"{r.diff_measured_err / abs(r.diff_predicted):.3f}"
        out.append(f"| {r.n_particles} | {r.n_replicas} | {r.box_length:.2f} | {x} | "
                   f"{r.k_lambda:.3f} | {t_rel:.1f} | {r.D:.5f} ± {r.D_err:.5f} | "
                   f"{r.diff_measured:+.5f} ± {r.diff_measured_err:.5f} | "
                   f"{r.diff_predicted:+.5f} | {ratio} | {r.diff_static:+.5f} |")
    s = summary
    out += ["", f"window s in [{lo:g}, {hi:g}]; windowed law D* = a + c box_difference(L): "
            f"c = {s['amplitude']:.3f} ± {s['amplitude_err']:.3f}, chi2/dof = "
            f"{_num(s['chi2_per_dof_free'], '.2f')}; with c = 1: chi2/dof = "
            f"{s['chi2_per_dof_theory']:.2f}"]
    for f in s.get("static_log", []):
        out.append(f"static law D* = a + c T ln L/(4 pi (eta + rho D)), {f['boxes']} "
                   f"({f['n_boxes']}): c = {f['c']:.3f} ± {f['c_err']:.3f}, "
                   f"chi2/dof = {f['chi2_per_dof']:.2f}")
    return "\n".join(out)


def figure_disks(results: dict[str, tuple[list[Row], dict]], path: Path) -> None:
    """docs/finite-size-disks.png: elastic disks against ln L and the cooling disks
    against L/L_shear, each with the windowed prediction (fitted constant, c = 1)."""
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(results), figsize=(5.4 * len(results), 4.2),
                             squeeze=False)
    for ax, (st, (rows, summary)) in zip(axes[0], results.items(), strict=True):
        alpha = 1.0 if st == "disks" else float(st[len("disks-a"):])
        h = hydro(2, PHI_2D, alpha, summary["D_ref"])
        win = tuple(summary["window"])
        Ls = np.array([r.box_length for r in rows])
        grid = np.geomspace(Ls.min() * 0.9, Ls.max() * 1.3, 50) if alpha == 1.0 else \
            np.linspace(Ls.min() * 0.95, 0.95 * h.L_shear, 60)
        c0 = summary["offset_theory"]
        pred = c0 + np.array([box_difference(h, L, 10.0, win, DS_2D) for L in grid])
        scale = 1.0 if alpha == 1.0 else 1.0 / h.L_shear  # L, or L/L_shear
        ax.errorbar(Ls * scale, [r.D for r in rows],
                    yerr=[r.D_err for r in rows], fmt="o", capsize=3, label="measured (edmd)")
        ax.plot(grid * scale, pred, "-", label=f"windowed mode sum, s in [{win[0]:g}, "
                f"{win[1]:g}] (fitted constant)")
        if alpha == 1.0:
            L0 = Ls.min()
            p0 = c0 + box_difference(h, L0, 10.0, win, DS_2D)
            ax.plot(grid, p0 + np.array([box_difference(h, L, L0) for L in grid]), "--",
                    label="static T ln L/(4 pi (eta + rho D)), through the smallest box")
            ax.set_xscale("log")
            ax.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
            ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
            ax.set_xticks([t for t in (20, 50, 100, 200, 500, 1000) if t < grid.max()])
            ax.set_xlabel("L / sigma")
            ax.set_title(f"elastic disks, packing fraction {PHI_2D:g}")
        else:
            ax.axvline(1.0, color="k", ls=":")
            ax.set_xlabel("L / L_shear")
            ax.set_title(f"rescaled HCS of disks, packing {PHI_2D:g}, alpha = {alpha:g}")
        ax.set_ylabel("D*")
        ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _num(x: float | None, spec: str) -> str:
    """``x`` formatted, or "-" where a fit had too few boxes to give it."""
    return "-" if x is None else format(x, spec)


def figure(rows: list[Row], summary: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    st = summary["state"]
    elastic = st in ("elastic", "e0.1")
    sc = {"elastic": elastic_scene(300, 4), "e0.1": dilute_elastic_scene(0.5)}.get(
        st) or cooling_scene(float(st[1:]), 0.5)
    h = hydro(3, sc.packing_fraction, sc.alpha, summary["D_ref"])
    Ls = np.array([r.box_length for r in rows])
    grid = np.geomspace(Ls.min() * 0.9, Ls.max() * 1.3, 60) if elastic else \
        np.linspace(Ls.min() * 0.9, 0.985 * h.L_shear, 80)
    pred = np.array([box_term(h, L, WINDOW, DS) for L in grid]) + summary["offset_theory"]
    x_of = (lambda L: 1.0 / L) if elastic else (lambda L: L / h.L_shear)
    fig, ax = plt.subplots(figsize=(5.8, 4.2))
    ax.errorbar([x_of(r.box_length) for r in rows], [r.D for r in rows],
                yerr=[r.D_err for r in rows], fmt="o", capsize=3, label="measured (edmd)")
    ax.plot(x_of(grid), pred, "-",
            label="D* - box term (fitted constant) + box term(L), window [2, 20]")
    band = np.array([box_term_uncertainty(3, sc.packing_fraction, sc.alpha, summary["D_ref"],
                                          L, WINDOW, DS, rel_D=0.01)[1] for L in grid])
    ok = np.isfinite(band)
    ax.fill_between(x_of(grid[ok]), (pred - band)[ok], (pred + band)[ok], alpha=0.25,
                    label="uncertainty from eta, zeta, D")
    if elastic:
        # the static 1/L law, through the windowed prediction at the smallest box
        L0 = Ls.min()
        anchor = box_term(h, L0, WINDOW, DS) + summary["offset_theory"] + yeh_hummer_shift(h, L0)
        ax.plot(x_of(grid), anchor - np.array([yeh_hummer_shift(h, L) for L in grid]), "--",
                label="Yeh-Hummer 1/L (eta + rho D), through the smallest box")
        ax.set_xlabel("1 / L  (sigma^-1)")
        ax.set_title("elastic hard spheres, " + ("n sigma^3 = 0.5" if st == "elastic"
                                                 else "packing fraction 0.1"))
    else:
        ax.axvline(1.0, color="k", ls=":")
        ax.axhline(theory_table(3, sc.packing_fraction, sc.alpha)["D"], color="C2", ls="-.",
                   label="kinetic theory D* (first Sonine)")
        ax.set_xlabel("L / L_shear")
        ax.set_title(f"rescaled HCS, packing 0.1, alpha = {sc.alpha:g}")
    ax.set_ylabel("D*")
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--states", nargs="+", default=["elastic", "a0.9", "a0.8", "e0.1"])
    ap.add_argument("--out", default="runs/study_finite_size")
    ap.add_argument("--figures", default="docs")
    ap.add_argument("--no-figures", action="store_true")
    ap.add_argument("--quick", action="store_true", help="small series (seconds)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    t0 = time.process_time()
    result = {}
    texts = []
    disks: dict[str, tuple[list[Row], dict]] = {}
    for st in a.states:
        if st not in ("elastic", "e0.1", "disks") and not st.startswith(("a", "disks-a")):
            ap.error(f"--states: unknown state {st!r} (elastic, e0.1, a<alpha>, disks, "
                     "disks-a<alpha>)")
        rows, summary = run_state(st, Path(a.out), a.quick)
        result[st] = {"rows": [asdict(r) for r in rows], "summary": summary}
        if st.startswith("disks"):
            disks[st] = (rows, summary)
            texts.append(table_2d(rows, summary))
            continue
        texts.append(table(rows, summary))
        if not a.no_figures:
            name = {"elastic": "elastic", "e0.1": "elastic-dilute"}.get(st, f"alpha{st[1:]}")
            figure(rows, summary, Path(a.figures) / f"finite-size-{name}.png")
    if disks and not a.no_figures:
        figure_disks(disks, Path(a.figures) / "finite-size-disks.png")
    result["cpu_s_analysis"] = time.process_time() - t0
    if a.json:
        print(json.dumps(result, indent=1))
    else:
        print("\n\n".join(texts))


if __name__ == "__main__":
    main()

