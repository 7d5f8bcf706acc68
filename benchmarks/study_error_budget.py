"""Measurements behind docs/error-budget.md: bar coverage, fit-window drift, dilution.

* ``coverage``: many seeds of one event-driven scene, each analysed with B replicas
  (or with tracer groups of one replica); the fraction of seeds whose one-sigma bar
  covers the grand mean, and the spread of the bar itself against 1/sqrt(2(B-1)).
* ``dilute``: the fluid's cooling rate with impurities against the pure fluid's
  (theory, a measured pure run, and the mixture estimate granlmp.theory.mixture).
* ``pure``: the pure fluid's cooling rate against the a2 theory (why not_dilute needs a
  measured reference).
* ``window``: the fit-window budget of one scene.

    python benchmarks/study_error_budget.py coverage [--seeds 100] [--replicas 4 8] [--json]
    python benchmarks/study_error_budget.py dilute [--n 4000] [--replicas 4] [--json]
    python benchmarks/study_error_budget.py pure [--dim 3] [--n 2000] [--eta 0.1] [--alpha 0.9]
    python benchmarks/study_error_budget.py window [--n 864] [--eta 0.1] [--alpha 0.8]
"""

from __future__ import annotations

import argparse
import json
import math
import time
from typing import Any

import numpy as np

from granlmp.analysis import DiffusionAnalysis
from granlmp.analysis.budget import concentration_check, error_budget
from granlmp.edmd import run
from granlmp.scene import Scene
from granlmp.theory.mixture import cooling_shift


def _scene(**kw: Any) -> Scene:
    return Scene.from_dict(kw, warn=False)


def coverage(a: argparse.Namespace) -> list[dict[str, Any]]:
    """Coverage of the one-sigma bars of D* (Einstein, Green-Kubo) over seeds."""
    rows = []
    for nrep in a.replicas:
        sc = _scene(dim=3, n_particles=a.n, packing_fraction=a.eta, alpha=a.alpha,
                    s_equilibrate=2.0, s_max=a.s_max, sample_interval=0.1,
                    tracers={"kind": "self"}, observables=["msd", "vacf"], n_replicas=nrep)
        t0 = time.process_time()
        est: dict[str, list[tuple[float, float]]] = {"einstein": [], "green_kubo": []}
        for seed in range(a.seeds):
            s = sc.replace(seed=1000 + seed)
            trs = [run(s, replica=k) for k in range(nrep)]
            r = DiffusionAnalysis(trs).run().results
            est["einstein"].append((r.D_einstein, r.D_einstein_err))
            est["green_kubo"].append((r.D_green_kubo, r.D_green_kubo_err))
            kind, nb = r.block_kind, r.n_blocks
        for name, vals in est.items():
            d, e = np.array(vals).T
            mean = d.mean()
            cov = float(np.mean(np.abs(d - mean) < e * math.sqrt(1 - 1 / len(d))))
            rows.append({
                "study": "coverage", "estimator": name, "n": a.n, "eta": a.eta,
                "alpha": a.alpha, "replicas": nrep, "block_kind": kind, "blocks": nb,
                "seeds": a.seeds, "coverage": cov,
                "coverage_binomial_sd": math.sqrt(0.6827 * 0.3173 / len(d)),
                "spread_over_bar": float(d.std(ddof=1) / e.mean()),
                "bar_rel_sd": float(e.std(ddof=1) / e.mean()),
                "bar_rel_sd_claimed": 1 / math.sqrt(2 * (nb - 1)),
                "D_mean": float(mean), "cpu_s": time.process_time() - t0})
    return rows


def dilute(a: argparse.Namespace) -> list[dict[str, Any]]:
    """Fluid cooling rate with impurities (packing 0.01, alpha 0.8) against the pure fluid."""
    cases = [("pure", None),
             ("identical x40", dict(count=40, mass_ratio=1.0, size_ratio=1.0, alpha0=0.8)),
             ("S=2 M=5 a0=0.9 x40", dict(count=40, mass_ratio=5.0, size_ratio=2.0, alpha0=0.9)),
             ("S=2 M=1 a0=0.8 x40", dict(count=40, mass_ratio=1.0, size_ratio=2.0, alpha0=0.8)),
             ("S=2 M=5 a0=0.9 x4", dict(count=4, mass_ratio=5.0, size_ratio=2.0, alpha0=0.9))]
    rows, ref = [], None
    for name, tr in cases:
        tracers = {"kind": "self", "count": 10} if tr is None else {"kind": "impurity", **tr}
        sc = _scene(dim=3, n_particles=a.n, packing_fraction=0.01, alpha=0.8,
                    s_equilibrate=5.0, s_max=20.0, sample_interval=0.1, seed=7,
                    tracers=tracers, observables=["msd", "cooling"], n_replicas=a.replicas)
        t0 = time.process_time()
        r = DiffusionAnalysis([run(sc, replica=k) for k in range(a.replicas)]).run().results
        row: dict[str, Any] = {"study": "dilute", "case": name, "n": a.n,
                               "replicas": a.replicas, "zeta": r.zeta_measured,
                               "zeta_err": r.zeta_measured_err,
                               "cpu_s": time.process_time() - t0}
        if tr is None:
            ref = (r.zeta_measured, r.zeta_measured_err)
        else:
            th = concentration_check(sc, r.zeta_measured, r.zeta_measured_err)
            rr = concentration_check(sc, r.zeta_measured, r.zeta_measured_err, reference=ref)
            est = cooling_shift(3, 0.01, 0.8, a.n, tr["count"], tr["mass_ratio"],
                                tr["size_ratio"], tr["alpha0"])
            row.update(shift_vs_theory=th.shift, shift_vs_theory_err=th.shift_err,
                       not_dilute_vs_theory=th.not_dilute, shift_vs_pure_run=rr.shift,
                       shift_vs_pure_run_err=rr.shift_err, not_dilute_vs_pure_run=rr.not_dilute,
                       shift_estimate=est.shift, D_shift=rr.D_shift,
                       D_shift_estimate=est.D_shift)
        rows.append(row)
    return rows


def pure(a: argparse.Namespace) -> list[dict[str, Any]]:
    """The pure fluid's measured cooling rate against zeta*(1 + 3 a2/16) (Eq. 3.17)."""
    from granlmp.theory import zeta_star_a2

    sc = _scene(dim=a.dim, n_particles=a.n, packing_fraction=a.eta, alpha=a.alpha,
                s_equilibrate=5.0, s_max=30.0, sample_interval=0.1, seed=3,
                tracers={"kind": "self", "count": 20}, observables=["msd", "cooling"],
                n_replicas=a.replicas)
    t0 = time.process_time()
    trs = [run(sc, replica=k) for k in range(a.replicas)]
    r = DiffusionAnalysis(trs).run().results
    th = zeta_star_a2(a.dim, a.eta, a.alpha)
    return [{"study": "pure", "dim": a.dim, "n": a.n, "eta": a.eta, "alpha": a.alpha,
             "replicas": a.replicas, "zeta": r.zeta_measured, "zeta_err": r.zeta_measured_err,
             "zeta_theory_a2": th, "rel": r.zeta_measured / th - 1,
             "rel_err": r.zeta_measured_err / th, "cpu_s": time.process_time() - t0}]


def window(a: argparse.Namespace) -> list[dict[str, Any]]:
    """The fit-window drift of one self-diffusion scene, replicas as blocks."""
    sc = _scene(dim=3, n_particles=a.n, packing_fraction=a.eta, alpha=a.alpha,
                s_equilibrate=5.0, s_max=a.s_max, sample_interval=0.05,
                tracers={"kind": "self"}, observables=["msd", "vacf"], seed=a.seed,
                n_replicas=a.replicas)
    t0 = time.process_time()
    an = DiffusionAnalysis([run(sc, replica=k) for k in range(a.replicas)]).run()
    rows = []
    for est in ("einstein", "green_kubo"):
        b = error_budget(an, estimator=est)
        rows.append({"study": "window", "estimator": est, "n": a.n, "eta": a.eta,
                     "alpha": a.alpha, "replicas": a.replicas, "s_max": a.s_max,
                     "D": an.results.D_einstein if est == "einstein"
                     else an.results.D_green_kubo, **b.to_dict(),
                     "cpu_s": time.process_time() - t0})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="study", required=True)
    c = sub.add_parser("coverage")
    c.add_argument("--n", type=int, default=250)
    c.add_argument("--eta", type=float, default=0.1)
    c.add_argument("--alpha", type=float, default=0.9)
    c.add_argument("--s-max", type=float, default=24.0)
    c.add_argument("--seeds", type=int, default=100)
    c.add_argument("--replicas", type=int, nargs="+", default=[4, 8])
    d = sub.add_parser("dilute")
    d.add_argument("--n", type=int, default=4000)
    d.add_argument("--replicas", type=int, default=4)
    p = sub.add_parser("pure")
    p.add_argument("--dim", type=int, default=3)
    p.add_argument("--n", type=int, default=2000)
    p.add_argument("--eta", type=float, default=0.1)
    p.add_argument("--alpha", type=float, default=0.9)
    p.add_argument("--replicas", type=int, default=8)
    w = sub.add_parser("window")
    w.add_argument("--n", type=int, default=864)
    w.add_argument("--eta", type=float, default=0.1)
    w.add_argument("--alpha", type=float, default=0.8)
    w.add_argument("--s-max", type=float, default=90.0)
    w.add_argument("--replicas", type=int, default=4)
    w.add_argument("--seed", type=int, default=1)
    for sp in (c, d, p, w):
        sp.add_argument("--json", action="store_true", help="one JSON object per line")
    a = ap.parse_args()
    rows = {"coverage": coverage, "dilute": dilute, "pure": pure, "window": window}[a.study](a)
    for r in rows:
        if a.json:
            print(json.dumps(r))
        else:
            print("  ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                            for k, v in r.items() if k != "notes"))


if __name__ == "__main__":
    main()
