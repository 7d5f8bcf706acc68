"""Headline benchmark: CPU time each engine needs for a 1% and a 0.5% error on D*.

For each reference scene, every engine runs once at a measured cost C (CPU seconds)
and gives D* with statistical error e. The statistical error of a time average
falls as 1/sqrt(cost) once the run is long compared with the correlation time, so
the cost to reach a target relative error r is C (e/(r D*))^2; the script checks
that scaling by running the event-driven engine at two lengths. For LAMMPS, every
(tc_over_tau, dt_over_tc) setting of the grid also gives the systematic difference
from the event-driven (exact hard-sphere) value, in units of the combined error.

    python benchmarks/bench_time_vs_error.py            # both scenes, default grid
    python benchmarks/bench_time_vs_error.py --quick    # small, a few minutes
    python benchmarks/bench_time_vs_error.py --json
    python benchmarks/bench_time_vs_error.py --defaults-only --json   # each engine's default
    python benchmarks/bench_time_vs_error.py --packing 0.05,0.1,0.25 --repeat 3   # the scan

Every row has ``default``: true when the engine ran at its default settings (the event-
driven rows always: they differ only in length). ``--defaults-only`` runs only the
reference scene at each engine's default, with --replicas replicas (default 8) so that
the error bars come from the spread between replicas, and beside them the LAMMPS setting
COMPARED_LAMMPS (``compared``: true) with the same replicas, for a like-for-like cost.

``--packing P1,P2,..`` measures the LAMMPS cost per 1 % on the corrected D* against the
event-driven engine at each packing (3D, N = 500, alpha = 0.9, rescaled cooling, s_max = 10;
PACKING_SCENE), LAMMPS at the settings of --scan (multiples of ``lammps.tc``'s default,
dt_over_tc), both engines on the same Scene one after the other; ``--repeat R`` repeats
the whole set with seeds seed, seed + 1, .. (new initial states, so the error bars and
costs are independent) and the table gives medians over the repeats.
``--impurity M0,SIGMA0,ALPHA0,COUNT`` runs the same with impurity tracers; ``--scan
1:0.1,2:0.2`` chooses the settings (K:DT, K times the default t_c at dt_over_tc DT). Beside
each LAMMPS run the plain LAMMPS time loop of its Scene is timed (``atom_step_cpu``) for the
floor: the steps per mean free time times the CPU per atom-step. The rows go to
OUT/packing_<kind>_r<replicas>_seed<seed>x<repeat>_<scan>_rows.json; the tables are in
docs/performance.md ("LAMMPS against event-driven by packing").

Results are cached under --out (default runs/bench_time_vs_error), so a rerun only
fills in what is missing.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from granlmp.scene import Scene
from granlmp.workflow.run import run_scene

#: LAMMPS setting (tc_over_tau, dt_over_tc) measured beside the default with --defaults-only:
#: 6.7x the steps of the default, for the cost ratio per 1% on D* (docs/softness.md).
COMPARED_LAMMPS = (3e-3, 0.05)

REFERENCE = {"dim": 3, "n_particles": 500, "packing_fraction": 0.1, "alpha": 0.9,
             "s_equilibrate": 3.0, "s_max": 10.0, "sample_interval": 0.05, "seed": 7}
# Dense and strongly inelastic, in a box at 0.8 of the shear-instability length
# (L_shear = 6.8 sigma at packing 0.3, alpha 0.7): a larger box grows vortices and D*
# then measures them, not diffusion (see benchmarks/study_box_size.py).
DENSE = {"dim": 3, "n_particles": 94, "packing_fraction": 0.3, "alpha": 0.7,
         "s_equilibrate": 3.0, "s_max": 20.0, "sample_interval": 0.02, "seed": 7}


def cost_for(res: dict, target: float) -> float:
    """CPU seconds to reach a relative error ``target`` on the Einstein D*."""
    e = res["D_einstein_err"]
    if not e or not res["D_einstein"]:
        return math.nan
    return res["cpu_s"] * (e / (target * res["D_einstein"])) ** 2


def bench_scene(name: str, base: dict, out: Path, lammps_grid: list[tuple[float, float]],
                edmd_lengths: list[float]) -> list[dict]:
    rows = []
    edmd_ref = None
    for s_max in edmd_lengths:
        sc = Scene.from_dict({**base, "s_max": s_max}, warn=False)
        res = run_scene(sc, "edmd", out / name / f"edmd_s{s_max:g}", progress=False, plots=False)
        rows.append(_row(name, "edmd", {"s_max": s_max}, res, None))
        edmd_ref = res
    for tc, dt in lammps_grid:
        sc = Scene.from_dict({**base, "lammps": {"tc_over_tau": tc, "dt_over_tc": dt}},
                             warn=False)
        try:
            res = run_scene(sc, "lammps", out / name / f"lammps_tc{tc:g}_dt{dt:g}",
                            progress=False, plots=False)
        except Exception as exc:  # noqa: BLE001 - a refused setting is a row, not a crash
            rows.append({"scene": name, "engine": "lammps", "settings": {"tc_over_tau": tc,
                         "dt_over_tc": dt}, "error": str(exc)})
            continue
        rows.append(_row(name, "lammps", {"tc_over_tau": tc, "dt_over_tc": dt}, res, edmd_ref))
    return rows


def lammps_default(base: dict) -> tuple[float, float]:
    """The (tc_over_tau, dt_over_tc) a Scene without a [lammps] table runs with (its
    contact time in mean free times at the Scene's density)."""
    from granlmp.lammps.run_design import contact_over_tau

    sc = Scene.from_dict(base, warn=False)
    return contact_over_tau(sc), float(sc.lammps.dt_over_tc)


def bench_defaults(base: dict, out: Path, replicas: int) -> list[dict]:
    """Each engine at its default on ``base`` with ``replicas`` replicas (replica-based
    error bars), and LAMMPS at COMPARED_LAMMPS beside it."""
    base = {**base, "n_replicas": replicas}
    sc = Scene.from_dict(base, warn=False)
    ref = run_scene(sc, "edmd", out / "defaults" / f"edmd_r{replicas}", progress=False,
                    plots=False)
    rows = [_row("reference", "edmd", {"s_max": sc.s_max}, ref, None)]
    default = lammps_default(base)
    settings = [default] + ([COMPARED_LAMMPS] if COMPARED_LAMMPS != default else [])
    for tc, dt in settings:
        sl = Scene.from_dict({**base, "lammps": {"tc_over_tau": tc, "dt_over_tc": dt}},
                             warn=False)
        res = run_scene(sl, "lammps", out / "defaults" / f"lammps_tc{tc:g}_dt{dt:g}_r{replicas}",
                        progress=False, plots=False)
        row = _row("reference", "lammps", {"tc_over_tau": tc, "dt_over_tc": dt}, res, ref)
        row["compared"] = (tc, dt) == COMPARED_LAMMPS
        _add_corrected(row, sl, res, ref)
        rows.append(row)
    return rows


def _add_corrected(row: dict, scene: Scene, res: dict, ref: dict) -> None:
    """The LAMMPS D* and zeta* after the leading-order softness correction, against EDMD."""
    from granlmp.workflow.hard_sphere_limit import hard_sphere_limit

    h = hard_sphere_limit(scene, res)
    for key in ("D_einstein", "zeta_measured"):
        est = h.limit[key]
        if est.value is None or ref.get(key) is None:
            continue
        comb = math.hypot(est.err or 0.0, ref.get(f"{key}_err") or 0.0)
        row[f"{key}_corrected"] = est.value
        row[f"{key}_corrected_err"] = est.err
        row[f"{key}_corrected_vs_edmd"] = est.value / ref[key] - 1.0
        row[f"{key}_corrected_sigma"] = (est.value - ref[key]) / comb if comb else math.nan


def _row(name: str, engine: str, settings: dict, res: dict, ref: dict | None) -> dict:
    row = {"scene": name, "engine": engine, "settings": settings,
           "D_einstein": res["D_einstein"], "D_einstein_err": res["D_einstein_err"],
           "D_theory": res["D_theory"], "cpu_s": res["cpu_s"], "wall_s": res["wall_s"],
           "cpu_s_for_1pct": cost_for(res, 0.01), "cpu_s_for_0.5pct": cost_for(res, 0.005),
           "zeta_measured": res["zeta_measured"], "zeta_theory": res["zeta_theory"],
           "zeta_measured_err": res.get("zeta_measured_err"),
           "n_replicas": res.get("n_replicas"), "block_kind": res.get("block_kind"),
           "default": engine == "edmd" or _is_default(settings)}
    if ref is not None:
        comb = math.hypot(res["D_einstein_err"] or 0, ref["D_einstein_err"] or 0)
        diff = res["D_einstein"] - ref["D_einstein"]
        row["systematic_vs_edmd"] = diff / ref["D_einstein"]
        row["systematic_sigma"] = diff / comb if comb else math.nan
    return row


def _is_default(settings: dict) -> bool:
    d = lammps_default(REFERENCE)
    return (settings.get("tc_over_tau"), settings.get("dt_over_tc")) == d


def table(rows: list[dict]) -> str:
    lines = ["| scene | engine | settings | D* (Einstein) | cpu s | cpu s for 1% | "
             "cpu s for 0.5% | LAMMPS - EDMD |", "|---" * 8 + "|"]
    for r in rows:
        st = ", ".join(f"{k}={v:g}" for k, v in r["settings"].items())
        if "error" in r:
            lines.append(f"| {r['scene']} | {r['engine']} | {st} | refused: {r['error'][:60]} "
                         "|||||")
            continue
        sysd = ("-" if "systematic_vs_edmd" not in r else
                f"{100 * r['systematic_vs_edmd']:+.2f}% ({r['systematic_sigma']:+.1f} sigma)")
        lines.append(
            f"| {r['scene']} | {r['engine']} | {st} | {r['D_einstein']:.4f} ± "
            f"{r['D_einstein_err']:.4f} | {r['cpu_s']:.3g} | {r['cpu_s_for_1pct']:.3g} | "
            f"{r['cpu_s_for_0.5pct']:.3g} | {sysd} |")
    return "\n".join(lines)


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.2))
    for r in rows:
        if "error" in r:
            continue
        rel = r["D_einstein_err"] / r["D_einstein"]
        sysd = abs(r.get("systematic_vs_edmd", 0.0))
        marker = "o" if r["engine"] == "edmd" else "s"
        color = "C0" if r["scene"] == "reference" else "C1"
        ax.loglog(r["cpu_s"], max(rel, sysd), marker, color=color, mfc="none"
                  if r["engine"] == "lammps" else color)
    ax.set_xlabel("CPU seconds")
    ax.set_ylabel("error on D* (max of statistical, systematic)")
    ax.set_title("filled: event-driven, open: LAMMPS; blue reference, orange dense")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


#: --packing: LAMMPS settings scanned, (multiple of lammps.tc's default, dt_over_tc).
SCAN = [(1.0, 0.1), (2.0, 0.1), (4.0, 0.1), (1.0, 0.2), (2.0, 0.2)]
#: --packing: the Scene at each packing; samples every 0.1 in s (0.2 from packing 0.2 on,
#: where a step advances s further), so that every SCAN setting keeps its samples 120
#: steps apart (lammps.run_design.largest_dt_over_tc) and both engines sample alike.
PACKING_SCENE = {"dim": 3, "n_particles": 500, "alpha": 0.9, "cooling": "rescaled",
                 "s_equilibrate": 3.0, "s_max": 10.0}


def packing_base(phi: float, seed: int, replicas: int,
                 impurity: tuple[float, ...] | None) -> dict:
    """The Scene dict of --packing at packing ``phi`` (no [lammps] table)."""
    d = {**PACKING_SCENE, "packing_fraction": phi, "seed": seed, "n_replicas": replicas,
         "sample_interval": 0.1 if phi < 0.2 else 0.2}
    if impurity is not None:
        m0, s0, a0, count = impurity
        d["tracers"] = {"kind": "impurity", "mass_ratio": m0, "size_ratio": s0,
                        "alpha0": a0, "count": int(count)}
    return d


def _lammps_cost(res: dict, n: int, tc_over_tau: float, dt: float) -> dict:
    """Steps per mean free time (at T0), and CPU per atom-step: of the whole run (all
    replicas, replica 0's step count) and of the driver's time loop (replica 0: LAMMPS
    'run' commands only); replica 0's CPU outside the time loop (set-up, sampling)."""
    meta = res.get("engine_meta") or {}
    steps = (meta.get("counters") or {}).get("steps") or 0
    loop = meta.get("loop_cpu_s") or math.nan
    reps = res.get("n_replicas") or 1
    return {"steps_per_mft": 1.0 / (dt * tc_over_tau), "steps": steps,
            "us_per_atom_step_run": 1e6 * res["cpu_s"] / (reps * steps * n) if steps
            else math.nan,
            "us_per_atom_step": 1e6 * loop / (steps * n) if steps else math.nan,
            "setup_cpu_s": (meta.get("cpu_s") or math.nan) - loop}


def atom_step_cpu(scene: Scene, steps: int = 20_000) -> float:
    """CPU microseconds per atom-step of the plain LAMMPS time loop of ``scene``: the SETUP
    part of its input (contact, integrator and the driver's monitors), then ``run`` in
    chunks of about a quarter mean free time (``pre no``: no set-up between chunks) with
    the temperature reset to T0 between them; no sampling.

    >>> sc = Scene.from_dict({**packing_base(0.1, 7, 1, None)}, warn=False)
    >>> 0 < atom_step_cpu(sc, steps=500) < 10                  # doctest: +SKIP
    True
    """
    import tempfile
    import time

    from granlmp.lammps.inputs import SETUP_END_MARKER, write_input
    from granlmp.lammps.loader import new_lammps
    from granlmp.lammps.run_design import contact_over_tau

    with tempfile.TemporaryDirectory() as tmp:
        text = write_input(scene, Path(tmp) / "in.lmp").read_text()
    chunk = max(50, round(0.25 / (float(scene.lammps.dt_over_tc) * contact_over_tau(scene))))
    lmp = new_lammps()
    try:
        lmp.commands_string(text.split(SETUP_END_MARKER)[0])
        lmp.command("run 0")
        n_chunks = max(1, steps // chunk)
        c = time.process_time()
        for _ in range(n_chunks):
            lmp.command(f"run {chunk} pre no post no")
            lmp.command("velocity all scale 1.0")
        cpu = time.process_time() - c
    finally:
        lmp.close()
    return 1e6 * cpu / (n_chunks * chunk * scene.n_particles)


def bench_packing(phi: float, scan: list[tuple[float, float]], replicas: int, seed: int,
                  impurity: tuple[float, ...] | None, out: Path) -> list[dict]:
    """One repeat at packing ``phi``: the event-driven engine, then LAMMPS at each
    (multiple of lammps.tc's default, dt_over_tc) of ``scan``, on the same Scene."""
    from granlmp.lammps.run_design import contact_over_tau
    from granlmp.settings import TC_REFERENCE

    base = packing_base(phi, seed, replicas, impurity)
    kind = "self" if impurity is None else "impurity"
    where = out / "packing" / f"{kind}_phi{phi:g}_seed{seed}"
    sc = Scene.from_dict(base, warn=False)
    ref = run_scene(sc, "edmd", where / "edmd", progress=False, plots=False)
    n = sc.n_particles
    erow = _row(f"{phi:g}", "edmd", {}, ref, None)
    # particle-collisions of the whole run (two per collision; replica 0's count)
    coll = 2.0 * ((ref.get("engine_meta") or {}).get("counters") or {}).get("collisions", 0)
    erow.update(packing=phi, kind=kind, seed=seed, us_per_particle_collision=1e6 *
                ref["cpu_s"] / (coll * replicas) if coll else math.nan)
    rows = [erow]
    for k, dt in scan:
        tc = k * TC_REFERENCE
        sl = Scene.from_dict({**base, "lammps": {"tc": tc, "dt_over_tc": dt}}, warn=False)
        x = contact_over_tau(sl)
        st = {"tc_x": k, "tc": tc, "tc_over_tau": x, "dt_over_tc": dt}
        try:
            res = run_scene(sl, "lammps", where / f"lammps_k{k:g}_dt{dt:g}",
                            progress=False, plots=False)
        except Exception as exc:  # noqa: BLE001 - a refused setting is a row, not a crash
            rows.append({"scene": f"{phi:g}", "engine": "lammps", "settings": st,
                         "packing": phi, "kind": kind, "seed": seed, "error": str(exc)})
            continue
        row = _row(f"{phi:g}", "lammps", st, res, ref)
        row.update(packing=phi, kind=kind, seed=seed, n_particles=n,
                   **_lammps_cost(res, n, x, dt),
                   us_per_atom_step_plain=atom_step_cpu(sl))
        _add_corrected(row, sl, res, ref)
        _add_predicted(row, sl)
        b = row.get("bias_predicted")
        if b is not None and "D_einstein_corrected" in row:
            row["corrected_stat_err"] = math.hypot(
                res["D_einstein_err"] / (1.0 + b), ref["D_einstein_err"]) / ref["D_einstein"]
        rows.append(row)
    return rows


def _add_predicted(row: dict, scene: Scene) -> None:
    """The predicted raw bias b of D* and the correction's stated error on it."""
    from granlmp.workflow.hard_sphere_limit import REL_UNCERTAINTY, scene_bias

    b = scene_bias(scene)
    if b is not None:
        row["bias_predicted"] = float(b.D_einstein)
        row["correction_err"] = abs(float(b.D_einstein)) * REL_UNCERTAINTY["D_einstein"]


def _median(xs: list[float]) -> float:
    xs = sorted(x for x in xs if x is not None and math.isfinite(x))
    if not xs:
        return math.nan
    m = len(xs) // 2
    return xs[m] if len(xs) % 2 else 0.5 * (xs[m - 1] + xs[m])


def _pooled(rows: list[dict]) -> tuple[float, float]:
    """Inverse-variance mean of the corrected D* - event-driven (relative) over repeats,
    and its statistical error."""
    pairs = [(r["D_einstein_corrected_vs_edmd"], r["corrected_stat_err"]) for r in rows
             if r.get("corrected_stat_err")]
    if not pairs:
        return math.nan, math.nan
    w = [1.0 / e ** 2 for _, e in pairs]
    mean = sum(wi * v for wi, (v, _) in zip(w, pairs, strict=True)) / sum(w)
    return mean, 1.0 / math.sqrt(sum(w))


def _pooled_rel2(rows: list[dict]) -> float:
    """Mean squared relative error of D* over runs of one design (same N, replicas, s_max):
    the physics sets it, both engines alike, so pooling removes the scatter of each run's
    own error estimate (about 25 % on the error, 50 % on the cost, for 8 replicas)."""
    xs = [(r["D_einstein_err"] / r["D_einstein"]) ** 2 for r in rows
          if "error" not in r and r.get("D_einstein_err") and r.get("D_einstein")]
    return sum(xs) / len(xs) if xs else math.nan


def summarize_repeats(rows: list[dict]) -> list[dict]:
    """Medians over repeats of each (packing, kind, LAMMPS setting): CPU s per 1 % on D*
    of both engines, their ratio within each repeat, the CPU ratio at equal statistics
    (same replicas, same s_max), the floor and the pooled corrected bias."""
    edmd = {(r["packing"], r["kind"], r["seed"]): r for r in rows if r["engine"] == "edmd"}
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        if r["engine"] == "lammps" and "error" not in r:
            st = r["settings"]
            groups.setdefault((r["packing"], r["kind"], st["tc_x"], st["dt_over_tc"]),
                              []).append(r)
    out = []
    for (phi, kind, k, dt), rs in sorted(groups.items()):
        es = [edmd[(phi, kind, r["seed"])] for r in rs]
        n = rs[0]["n_particles"]
        rel2 = _pooled_rel2([r for r in rows if r["packing"] == phi and r["kind"] == kind])
        bias, bias_err = _pooled(rs)
        ed_pc = _median([e["us_per_particle_collision"] for e in es])
        plain = _median([r.get("us_per_atom_step_plain", math.nan) for r in rs])
        out.append({
            "packing": phi, "kind": kind, "tc_x": k, "dt_over_tc": dt, "repeats": len(rs),
            "tc_over_tau": rs[0]["settings"]["tc_over_tau"],
            "lammps_cpu_1pct": _median([r["cpu_s_for_1pct"] for r in rs]),
            "edmd_cpu_1pct": _median([e["cpu_s_for_1pct"] for e in es]),
            "ratio_1pct": _median([r["cpu_s_for_1pct"] / e["cpu_s_for_1pct"]
                                   for r, e in zip(rs, es, strict=True)]),
            "ratio_cpu": _median([r["cpu_s"] / e["cpu_s"]
                                  for r, e in zip(rs, es, strict=True)]),
            "lammps_cpu_1pct_pooled": _median([r["cpu_s"] for r in rs]) * rel2 / 1e-4,
            "edmd_cpu_1pct_pooled": _median([e["cpu_s"] for e in es]) * rel2 / 1e-4,
            "pooled_rel_err": math.sqrt(rel2),
            "us_per_atom_step": _median([r["us_per_atom_step"] for r in rs]),
            "us_per_atom_step_run": _median([r.get("us_per_atom_step_run", math.nan)
                                             for r in rs]),
            "us_per_atom_step_plain": plain, "steps_per_mft": rs[0]["steps_per_mft"],
            "edmd_us_per_collision": ed_pc,
            # the plain loop's CPU for the LAMMPS run's steps, over the event-driven CPU
            "floor_ratio": _median([r["steps"] * n * r["n_replicas"] * 1e-6
                                    * r.get("us_per_atom_step_plain", math.nan) / e["cpu_s"]
                                    for r, e in zip(rs, es, strict=True)]),
            "setup_cpu_s": _median([r["setup_cpu_s"] for r in rs]),
            "bias_predicted": rs[0].get("bias_predicted"),
            "correction_err": rs[0].get("correction_err"),
            "corrected_bias": bias, "corrected_bias_err": bias_err})
    return out


def packing_table(summary: list[dict]) -> str:
    """The docs/performance.md table of --packing (medians over repeats)."""
    lines = ["| packing | kind | setting: t_c (x default), t_c/tau, dt/t_c | CPU s per 1 %, "
             "own errors: LAMMPS | event-driven | ratio | pooled error: LAMMPS | "
             "event-driven | ratio (= CPU ratio) | floor | raw bias predicted | "
             "corrected - event-driven (pooled) | correction's error |",
             "|---" * 13 + "|"]
    for s in summary:
        pred = "-" if s["bias_predicted"] is None else f"{100 * s['bias_predicted']:+.2f} %"
        cerr = "-" if s["correction_err"] is None else f"± {100 * s['correction_err']:.2f} %"
        lines.append(
            f"| {s['packing']:g} | {s['kind']} | {s['tc_x']:g}x, {s['tc_over_tau']:.3g}, "
            f"{s['dt_over_tc']:g} | {s['lammps_cpu_1pct']:.3g} | {s['edmd_cpu_1pct']:.3g} | "
            f"{s['ratio_1pct']:.3g} | {s['lammps_cpu_1pct_pooled']:.3g} | "
            f"{s['edmd_cpu_1pct_pooled']:.3g} | {s['ratio_cpu']:.3g} | "
            f"{s['floor_ratio']:.3g} | {pred} | "
            f"{100 * s['corrected_bias']:+.2f} ± {100 * s['corrected_bias_err']:.2f} % | "
            f"{cerr} |")
    return "\n".join(lines)


def floor_table(summary: list[dict]) -> str:
    """Steps per mean free time x CPU per atom-step against the event-driven CPU per
    particle-collision (medians over repeats)."""
    lines = ["| packing | kind | setting | steps per mean free time | us per atom-step: "
             "plain loop | driver's loop | whole run | LAMMPS us per particle and mean free "
             "time (plain loop) | event-driven us per particle-collision | floor ratio | "
             "CPU s per replica outside the loop |", "|---" * 11 + "|"]
    for s in summary:
        lp = s["steps_per_mft"] * s["us_per_atom_step_plain"]
        lines.append(
            f"| {s['packing']:g} | {s['kind']} | {s['tc_x']:g}x, dt/t_c {s['dt_over_tc']:g} | "
            f"{s['steps_per_mft']:.0f} | {s['us_per_atom_step_plain']:.3g} | "
            f"{s['us_per_atom_step']:.3g} | {s['us_per_atom_step_run']:.3g} | {lp:.3g} | "
            f"{s['edmd_us_per_collision']:.3g} | {s['floor_ratio']:.3g} | "
            f"{s['setup_cpu_s']:.2g} |")
    return "\n".join(lines)


def run_packings(packings: list[float], scan: list[tuple[float, float]], replicas: int,
                 repeat: int, seed: int, impurity: tuple[float, ...] | None, out: Path,
                 as_json: bool) -> None:
    """--packing: every repeat runs every packing (engines side by side), then medians."""
    import os

    rows = []
    for i in range(repeat):
        for phi in packings:
            rows += bench_packing(phi, scan, replicas, seed + i, impurity, out)
            print(f"# repeat {i + 1}/{repeat}, packing {phi:g} done; load average "
                  f"{os.getloadavg()[0]:.1f}", flush=True)
    summary = summarize_repeats(rows)
    out.mkdir(parents=True, exist_ok=True)
    kind = "self" if impurity is None else "impurity"
    tag = "-".join(f"{k:g}x{dt:g}" for k, dt in scan)
    name = f"packing_{kind}_r{replicas}_seed{seed}x{repeat}_{tag}_rows.json"
    (out / name).write_text(json.dumps(rows, indent=1, default=str))
    if as_json:
        print(json.dumps(summary, indent=2))
    else:
        print(packing_table(summary) + "\n\n" + floor_table(summary))
        for r in rows:
            if "error" in r:
                print(f"refused: packing {r['packing']:g} {r['settings']}: {r['error'][:120]}")


def _scan(text: str) -> list[tuple[float, float]]:
    """'1:0.1,2:0.1' -> [(1.0, 0.1), (2.0, 0.1)] (tc multiple, dt_over_tc)."""
    out = []
    for item in text.split(","):
        k, _, dt = item.partition(":")
        out.append((float(k), float(dt) if dt else 0.1))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="runs/bench_time_vs_error")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--defaults-only", action="store_true",
                    help="only each engine's default (and COMPARED_LAMMPS) on the reference")
    ap.add_argument("--replicas", type=int, default=8, help="with --defaults-only and --packing")
    ap.add_argument("--packing", default=None, metavar="P1,P2,..",
                    help="LAMMPS cost per 1%% on the corrected D* at these packings")
    ap.add_argument("--scan", default=None, metavar="K:DT,..",
                    help="with --packing: LAMMPS settings, K times lammps.tc's default at "
                    "dt_over_tc DT (default: SCAN)")
    ap.add_argument("--repeat", type=int, default=3, help="with --packing: repeats (seeds)")
    ap.add_argument("--seed", type=int, default=7, help="with --packing: first seed")
    ap.add_argument("--impurity", default=None, metavar="M0,SIGMA0,ALPHA0,COUNT",
                    help="with --packing: impurity tracers")
    a = ap.parse_args()
    out = Path(a.out)
    if a.packing is not None:
        imp = None if a.impurity is None else tuple(float(x) for x in a.impurity.split(","))
        run_packings([float(p) for p in a.packing.split(",")],
                     SCAN if a.scan is None else _scan(a.scan), a.replicas, a.repeat,
                     a.seed, imp, out, a.json)
        return
    if a.defaults_only:
        if a.replicas < 4:
            ap.error("--replicas: must be >= 4 for replica-based error bars")
        rows = bench_defaults(REFERENCE, out, a.replicas)
        print(json.dumps(rows, indent=2) if a.json else table(rows))
        return
    if a.quick:
        grid = [(3e-3, 0.05)]
        lengths = [5.0, 10.0]
        scenes = {"reference": REFERENCE}
    else:
        grid = [(1e-3, 0.05), (3e-3, 0.05), (1e-2, 0.05), (3e-3, 0.02)]
        lengths = [10.0, 40.0]
        scenes = {"reference": REFERENCE, "dense": DENSE}
    rows = []
    for name, base in scenes.items():
        rows += bench_scene(name, base, out, grid, lengths)
    out.mkdir(parents=True, exist_ok=True)
    plot(rows, out / "time_vs_error.png")
    if a.json:
        print(json.dumps(rows, indent=2))
    else:
        print(table(rows))
        print(f"\nplot: {out / 'time_vs_error.png'}")


if __name__ == "__main__":
    main()
