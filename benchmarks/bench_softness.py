"""Softness bias of the LAMMPS route: LAMMPS against the event-driven engine, matched scenes.

For each point (tc_over_tau, dt_over_tc, packing_fraction, alpha) one Scene (same N, box,
window, seed) runs with both engines; the quantities are the cooling rate zeta* (Eq. 2.25),
the collisions per unit s (Eq. 2.22), the Einstein D* (Eq. 3.13, over the window the
analysis states in ``fit_range``), the initial decay rate of C_vv* omega1* (Eq. 4.3, fitted)
and, for impurity scenes (``--impurity M0,SIGMA0,ALPHA0,COUNT``), the temperature ratio phi
(Eq. 3.15). bias = lammps/edmd - 1 with its error from both statistical errors. The
event-driven side may use more replicas of the same Scene (``--edmd-replicas``; replicas
0..n-1 of LAMMPS are a subset): it is cheap and its error then hardly enters the bias.
``predicted`` is the leading-order soft-sphere bias of granlmp.theory.softness (with the
restitution scatter at the point's dt/t_c).

    python benchmarks/bench_softness.py --json --tc 3e-2,1e-2 --dt 0.05
    python benchmarks/bench_softness.py --json --tc 1e-2 --dt 0.1,0.2 --replicas 4

Parallel replicas (``--speedup``): one LAMMPS Scene with --replicas replicas run with
workers = 1 and workers = 2 (granlmp.workflow.run.replica_workers) in fresh folders; wall
and CPU seconds of each, whether the trajectories are identical, and the load average
before and after (the speed-up is only meaningful with the load stated)::

    python benchmarks/bench_softness.py --speedup --n 1000 --replicas 4 --s-max 2

Results are cached under --out, so a rerun only fills in what is missing; one JSON object
per line (per point and quantity) with tc_over_tau, dt_over_tc, packing_fraction, alpha,
quantity, lammps, lammps_err, edmd, edmd_err, bias, bias_err, predicted, cpu_s (LAMMPS CPU
seconds of the point, all replicas).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from pathlib import Path
from typing import Any

from granlmp.scene import Scene, SceneError
from granlmp.workflow.hard_sphere_limit import scene_bias
from granlmp.workflow.run import run_scene

QUANTITIES = (("zeta", "zeta_measured"), ("collisions_per_s", None),
              ("D_einstein", "D_einstein"), ("phi", "phi_measured"), ("omega1", "omega1_fit"))


def scene_for(n: int, phi: float, alpha: float, replicas: int, s_max: float, seed: int,
              tc: float | None = None, dt: float | None = None,
              impurity: tuple[float, float, float, int] | None = None) -> Scene:
    """The matched Scene; the LAMMPS settings only when given (the event-driven Scene has
    none, so its cached runs serve every LAMMPS point). ``impurity``: (m0/m, sigma0/sigma,
    alpha0, count); the comparison is of the same mixture in both engines, so the count
    need not be dilute."""
    d: dict[str, Any] = {"dim": 3, "n_particles": n, "packing_fraction": phi, "alpha": alpha,
                         "cooling": "rescaled", "s_equilibrate": 3.0, "s_max": s_max,
                         "sample_interval": 0.05, "seed": seed, "n_replicas": replicas}
    if impurity is not None:
        m0, s0, a0, count = impurity
        d["tracers"] = {"kind": "impurity", "mass_ratio": m0, "size_ratio": s0,
                        "alpha0": a0, "count": int(count)}
    if tc is not None and dt is not None:
        d["lammps"] = {"tc_over_tau": tc, "dt_over_tc": dt}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return Scene.from_dict(d, warn=False)


def _value(res: dict[str, Any], name: str, key: str | None,
           scene: Scene) -> tuple[float | None, float | None]:
    if name == "collisions_per_s":
        per = res.get("collisions_per_replica")
        mean = res["collisions_per_particle"] / scene.s_max
        if per and len(per) >= 2:
            m = sum(per) / len(per)
            var = sum((p - m) ** 2 for p in per) / (len(per) - 1)
            return mean, math.sqrt(var / len(per)) / scene.s_max
        return mean, None
    assert key is not None
    return res.get(key), res.get(f"{key}_err")


def _with_replicas(res: dict[str, Any], out: Path, scene: Scene, engine: str) -> dict[str, Any]:
    """Add the per-replica collision counts (from the saved trajectories)."""
    import numpy as np

    from granlmp.workflow.run import trajectory_path

    per = []
    for k in range(scene.n_replicas):
        p = trajectory_path(out, engine, k)
        if p.exists():  # one array of the archive, not the whole trajectory
            with np.load(p, allow_pickle=False) as z:
                per.append(float(z["collisions_per_particle"][-1]))
    res["collisions_per_replica"] = per
    return res


def predicted(bias: Any, name: str) -> float | None:
    """The leading-order prediction of ``name``; omega1* = 1/(2 D*) to this order (Eq. 4.6)."""
    if bias is None:
        return None
    if name == "omega1":
        return 1.0 / (1.0 + bias.D_einstein) - 1.0
    return getattr(bias, name, None)


def bench_point(args: argparse.Namespace, tc: float, dt: float) -> list[dict[str, Any]]:
    imp = args.impurity
    sc = scene_for(args.n, args.phi, args.alpha, args.replicas, args.s_max, args.seed, tc, dt,
                   imp)
    sc_e = scene_for(args.n, args.phi, args.alpha, max(args.replicas, args.edmd_replicas),
                     args.s_max, args.seed, impurity=imp)
    tag = "" if imp is None else "_imp" + "_".join(f"{v:g}" for v in imp)
    base = Path(args.out) / f"n{args.n}_phi{args.phi:g}_a{args.alpha:g}_s{args.s_max:g}{tag}"
    out_l = base / f"lammps_tc{tc:g}_dt{dt:g}_r{args.replicas}"
    out_e = base / f"edmd_r{sc_e.n_replicas}"
    res_e = _with_replicas(run_scene(sc_e, "edmd", out_e, progress=False, plots=False),
                           out_e, sc_e, "edmd")
    res_l = _with_replicas(run_scene(sc, "lammps", out_l, progress=False, plots=False),
                           out_l, sc, "lammps")
    pred = scene_bias(sc)
    rows = []
    for name, key in QUANTITIES:
        lv, le = _value(res_l, name, key, sc)
        ev, ee = _value(res_e, name, key, sc_e)
        if lv is None or ev is None or not ev or (name == "phi" and sc.tracers.kind == "self"):
            continue  # phi = 1 by construction for self-diffusion
        bias = lv / ev - 1.0
        berr = None
        if le is not None and ee is not None:
            berr = (lv / ev) * math.hypot(le / lv, ee / ev)
        rows.append({
            "tc_over_tau": tc, "dt_over_tc": dt, "packing_fraction": args.phi,
            "alpha": args.alpha, "quantity": name, "lammps": lv, "lammps_err": le,
            "edmd": ev, "edmd_err": ee, "bias": bias, "bias_err": berr,
            "predicted": predicted(pred, name), "cpu_s": res_l["cpu_s"],
            "tracers": sc.tracers.kind, "mass_ratio": sc.mass_ratio,
            "size_ratio": sc.size_ratio, "alpha0": sc.alpha0, "n_tracers": sc.n_tracers,
            "edmd_cpu_s": res_e["cpu_s"], "n": args.n, "replicas": args.replicas,
            "edmd_replicas": sc_e.n_replicas, "s_max": args.s_max,
            "fit_range": res_l.get("fit_range")})
    return rows


def speedup(args: argparse.Namespace) -> dict[str, Any]:
    """Serial against parallel replicas on one Scene (see module docstring)."""
    import os
    import shutil
    import time

    import numpy as np

    from granlmp.trajectory import Trajectory
    from granlmp.workflow.run import trajectory_path

    tc = _floats(args.tc, "--tc")[0]
    dt = _floats(args.dt, "--dt")[0]
    sc = scene_for(args.n, args.phi, args.alpha, args.replicas, args.s_max, args.seed, tc, dt)
    out: dict[str, Any] = {"n": args.n, "replicas": args.replicas, "tc_over_tau": tc,
                           "dt_over_tc": dt, "s_max": args.s_max,
                           "load_before": os.getloadavg()}
    for w in (1, 2):
        d = Path(args.out) / f"speedup_w{w}"
        shutil.rmtree(d, ignore_errors=True)
        w0 = time.perf_counter()
        res = run_scene(sc, "lammps", d, progress=False, plots=False, workers=w)
        out[f"wall_s_workers{w}"] = time.perf_counter() - w0
        out[f"cpu_s_workers{w}"] = res["cpu_s"]
    out["load_after"] = os.getloadavg()
    out["speedup_wall"] = out["wall_s_workers1"] / out["wall_s_workers2"]
    same = True
    for k in range(args.replicas):
        a = Trajectory.load(trajectory_path(Path(args.out) / "speedup_w1", "lammps", k))
        b = Trajectory.load(trajectory_path(Path(args.out) / "speedup_w2", "lammps", k))
        same &= all(np.array_equal(getattr(a, f), getattr(b, f))
                    for f in ("s", "t", "T", "lnT_cooled", "pos", "vel"))
    out["identical"] = bool(same)
    return out


def plot_rows(rows: list[dict[str, Any]], path: Path) -> None:
    """bias against t_c/tau, one panel per quantity, one series per (state, dt/t_c), with
    the leading-order prediction of each state as a line."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from granlmp.theory.softness import predicted_bias

    names = [q for q, _ in QUANTITIES if any(r["quantity"] == q for r in rows)]
    fig, axes = plt.subplots(1, len(names), figsize=(3.6 * len(names), 3.4), squeeze=False)
    key = lambda r: (r["packing_fraction"], r["alpha"], r.get("tracers", "self"),  # noqa: E731
                     r["dt_over_tc"])
    series = sorted({key(r) for r in rows})
    for ax, q in zip(axes[0], names, strict=True):
        for j, k in enumerate(series):
            pts = sorted((r for r in rows if r["quantity"] == q and key(r) == k),
                         key=lambda r: r["tc_over_tau"])
            if not pts:
                continue
            x = [r["tc_over_tau"] * (1 + 0.04 * j) for r in pts]  # offset to separate bars
            ax.errorbar(x, [100 * r["bias"] for r in pts],
                        [100 * (r["bias_err"] or 0.0) for r in pts], fmt="o", ms=3,
                        capsize=2, color=f"C{j}",
                        label=f"{k[0]:g}, {k[1]:g}{' imp.' if k[2] != 'self' else ''}, "
                              f"dt/t_c {k[3]:g}")
            if k[2] == "self" and q != "phi":
                xs = [1e-3 * 10 ** (i / 20) for i in range(31)]
                ys = [100 * (predicted(predicted_bias(3, k[0], k[1], v), q) or math.nan)
                      for v in xs]
                ax.plot(xs, ys, "-", color=f"C{j}", lw=0.8)
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_xscale("log")
        ax.set_xlabel("t_c / tau")
        ax.set_title(q)
    axes[0][0].set_ylabel("LAMMPS / event-driven - 1 (%)")
    axes[0][0].legend(fontsize=6, title="packing, alpha", title_fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def repredict(row: dict[str, Any]) -> dict[str, Any]:
    """``row`` with ``predicted`` from the current theory (rows are cached measurements)."""
    imp = None if row.get("tracers", "self") == "self" else (
        row["mass_ratio"], row["size_ratio"], row["alpha0"], row["n_tracers"])
    sc = scene_for(row["n"], row["packing_fraction"], row["alpha"], row["replicas"],
                   row["s_max"], 0, row["tc_over_tau"], row["dt_over_tc"], imp)
    return {**row, "predicted": predicted(scene_bias(sc), row["quantity"])}


def table_rows(rows: list[dict[str, Any]]) -> str:
    """The rows as the markdown table of docs/softness.md."""
    def pct(v: float | None, sign: bool = True) -> str:
        return "-" if v is None else (f"{100 * v:+.2f}" if sign else f"{100 * v:.2f}")

    out = ["| packing, alpha, tracers | N | t_c/tau | dt/t_c | replicas (LAMMPS, EDMD) | "
           "quantity | LAMMPS | event-driven | bias (%) | predicted (%) | "
           "measured - predicted (%) | LAMMPS CPU s |", "|" + "---|" * 12]
    for r in rows:
        pr = r.get("predicted")
        diff = None if pr is None else r["bias"] - pr
        tr = "self" if r.get("tracers", "self") == "self" else \
            f"impurity m0 {r['mass_ratio']:g}, sigma0 {r['size_ratio']:g}"
        le = "" if r["lammps_err"] is None else f" ± {r['lammps_err']:.2g}"
        ee = "" if r["edmd_err"] is None else f" ± {r['edmd_err']:.2g}"
        be = "" if r["bias_err"] is None else f" ± {pct(r['bias_err'], False)}"
        out.append(f"| {r['packing_fraction']:g}, {r['alpha']:g}, {tr} | {r['n']} | "
                   f"{r['tc_over_tau']:g} | {r['dt_over_tc']:g} | {r['replicas']}, "
                   f"{r['edmd_replicas']} | {r['quantity']} | {r['lammps']:.5g}{le} | "
                   f"{r['edmd']:.5g}{ee} | {pct(r['bias'])}{be} | {pct(pr)} | "
                   f"{pct(diff)}{be if diff is not None else ''} | {r['cpu_s']:.0f} |")
    return "\n".join(out)


def _floats(text: str, name: str) -> list[float]:
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        print(f"bench_softness: {name} must be a comma-separated list of numbers, got "
              f"{text!r}", file=sys.stderr)
        raise SystemExit(2) from None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="runs/bench_softness")
    ap.add_argument("--n", type=int, default=2048)
    ap.add_argument("--phi", type=float, default=0.1)
    ap.add_argument("--alpha", type=float, default=0.9)
    ap.add_argument("--tc", default="3e-2,1e-2,3e-3", help="tc_over_tau values")
    ap.add_argument("--dt", default="0.05", help="dt_over_tc values")
    ap.add_argument("--replicas", type=int, default=4)
    ap.add_argument("--edmd-replicas", type=int, default=16)
    ap.add_argument("--s-max", type=float, default=15.0)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--impurity", default=None, metavar="M0,SIGMA0,ALPHA0,COUNT",
                    help="impurity tracers (mass ratio, size ratio, restitution, count) "
                         "instead of self-diffusion")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--speedup", action="store_true",
                    help="serial against parallel replicas (first --tc, --dt)")
    ap.add_argument("--plot", default=None, metavar="PNG",
                    help="plot the rows of --rows (JSON lines of earlier --json runs) instead "
                         "of running")
    ap.add_argument("--rows", default=None, metavar="JSONL")
    ap.add_argument("--table", action="store_true",
                    help="print the rows of --rows as a markdown table instead of running")
    a = ap.parse_args()
    if a.plot is not None or a.table:
        if a.rows is None:
            print("bench_softness: --plot and --table need --rows JSONL", file=sys.stderr)
            raise SystemExit(2)
        rows = [r for r in (json.loads(x) for x in Path(a.rows).read_text().splitlines()
                            if x.strip())
                if not (r["quantity"] == "phi" and r.get("tracers", "self") == "self")]
        rows = sorted((repredict(r) for r in rows), key=lambda r: (
            r.get("tracers", "self") != "self", r["packing_fraction"], -r["alpha"], r["n"],
            -r["tc_over_tau"], r["dt_over_tc"]))
        if a.table:
            print(table_rows(rows))
        if a.plot is not None:
            plot_rows(rows, Path(a.plot))
        return
    if a.impurity is not None:
        v = _floats(a.impurity, "--impurity")
        if len(v) != 4:
            print("bench_softness: --impurity takes four numbers M0,SIGMA0,ALPHA0,COUNT",
                  file=sys.stderr)
            raise SystemExit(2)
        a.impurity = (v[0], v[1], v[2], int(v[3]))
    if a.speedup:
        print(json.dumps(speedup(a)))
        return
    tcs, dts = _floats(a.tc, "--tc"), _floats(a.dt, "--dt")
    for tc in tcs:
        for dt in dts:
            try:
                rows = bench_point(a, tc, dt)
            except SceneError as exc:
                print(f"bench_softness: {exc}", file=sys.stderr)
                raise SystemExit(2) from None
            for r in rows:
                if a.json:
                    print(json.dumps(r), flush=True)
                else:
                    be = "-" if r["bias_err"] is None else f"{100 * r['bias_err']:.2f}"
                    pr = "-" if r["predicted"] is None else f"{100 * r['predicted']:+.2f}"
                    print(f"tc/tau={tc:g} dt/tc={dt:g} {r['quantity']:>16}: lammps "
                          f"{r['lammps']:.5g} edmd {r['edmd']:.5g} bias "
                          f"{100 * r['bias']:+.2f} ± {be} % (predicted {pr} %) "
                          f"cpu {r['cpu_s']:.3g} s", flush=True)


if __name__ == "__main__":
    main()
