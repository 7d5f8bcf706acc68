"""Accuracy vs cost of the LAMMPS soft-sphere engine on a reference HCS.

Reference scene: 3D, N = 2000 (default), packing fraction 0.1, alpha = 0.9, rescaled
cooling (constant cost per unit s). For each (tc_over_tau, dt_over_tc) of a grid:

* the binary-collision restitution measured in LAMMPS (granlmp.lammps.calibrate, 64
  stratified phases) and the bias the same step would have without the damping fit;
* the cooling rate zeta* = -d lnT_cooled/ds (Eq. 2.25) with its standard error over
  blocks of s, against zeta* (Enskog, CS chi, first Sonine correction);
* collisions per unit s against Enskog, the largest overlap, wall and CPU time,
  steps/s and CPU seconds per unit s.

Usage::

    python benchmarks/bench_lammps.py [--n 2000] [--s-max 2.0] [--json]
        [--tc 1e-3,3e-3,1e-2] [--dt 0.02,0.05,0.1] [--plot runs/bench_lammps.png]
        [--save FILE.json]

Parallel option (``--parallel``): the reference HCS (3D, packing 0.1, alpha 0.9, rescaled
cooling, default N = 10000 and a short s_max) run three times in fresh processes -
serial, 2 OpenMP threads (lammps.omp_threads = 2, i.e. ``-pk omp 2 -sf omp``, gran/hooke/omp)
and ``mpiexec -n 2`` (domain decomposition) - printing steps/s, wall and CPU time (all
threads/ranks) of each and the load average before and after::

    python benchmarks/bench_lammps.py --parallel [--n 10000] [--s-max 0.06]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import shutil
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from granlmp import Scene
from granlmp.lammps import calibrate, run
from granlmp.theory import zeta_star_a2

N_BLOCKS = 10


def zeta_theory(dim: int, phi: float, alpha: float) -> float:
    """Enskog cooling rate with its a2 correction (Eq. 3.17 times 1 + 3 a2/16)."""
    return float(zeta_star_a2(dim, phi, alpha))


def bench_point(n: int, tc: float, dt: float, s_max: float, alpha: float, phi: float,
                seed: int) -> dict:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sc = Scene.from_dict(dict(
            dim=3, n_particles=n, alpha=alpha, packing_fraction=phi, s_equilibrate=0.5,
            s_max=s_max, sample_interval=s_max / 40, cooling="rescaled", seed=seed,
            tracers=dict(count=1), lammps=dict(tc_over_tau=tc, dt_over_tc=dt)), warn=False)
    cal = calibrate(sc)["pairs"][0]
    c0 = time.process_time()
    w0 = time.perf_counter()
    tr = run(sc)
    wall = time.perf_counter() - w0
    cpu = time.process_time() - c0
    idx = np.linspace(0, tr.n_samples - 1, N_BLOCKS + 1).astype(int)
    z = -np.diff(tr.lnT_cooled[idx]) / np.diff(tr.s[idx])
    c = np.diff(tr.collisions_per_particle[idx]) / np.diff(tr.s[idx])
    zt = zeta_theory(3, phi, alpha)
    steps = tr.meta["counters"]["steps"]
    s_total = sc.s_equilibrate + tr.s[-1]
    n_coll = tr.collisions_per_particle[-1] * (n / 2.0)
    return {
        "tc_over_tau": tc, "dt_over_tc": dt, "n": n, "steps": steps,
        "wall_s": wall, "cpu_s": cpu, "steps_per_s": steps / wall,
        "atom_steps_per_s": steps * n / wall, "cpu_s_per_s": cpu / s_total,
        "us_per_collision": 1e6 * wall * (tr.s[-1] / s_total) / max(n_coll, 1.0),
        "alpha_measured": cal["measured"], "alpha_sem": cal["sem"],
        "alpha_error": cal["measured"] - alpha, "alpha_bias_uncorrected": cal["uncorrected_bias"],
        "zeta": float(z.mean()), "zeta_sem": float(z.std(ddof=1) / math.sqrt(len(z))),
        "zeta_theory": zt, "zeta_ratio": float(z.mean() / zt),
        "zeta_ratio_sem": float(z.std(ddof=1) / math.sqrt(len(z)) / zt),
        "coll_ratio": float(c.mean() / tr.meta["collisions_per_s_enskog"]),
        "max_overlap_fraction": tr.meta["max_overlap_fraction"],
    }


def _combine(reps: list[dict]) -> dict:
    """Average replicas of one grid point; timings are summed, errors from the spread."""
    if len(reps) == 1:
        return reps[0]
    out = dict(reps[0])
    for key in ("wall_s", "cpu_s", "steps"):
        out[key] = sum(r[key] for r in reps)
    for key in ("steps_per_s", "atom_steps_per_s", "cpu_s_per_s", "us_per_collision",
                "zeta", "zeta_ratio", "coll_ratio", "max_overlap_fraction"):
        out[key] = float(np.mean([r[key] for r in reps]))
    out["max_overlap_fraction"] = max(r["max_overlap_fraction"] for r in reps)
    zr = np.array([r["zeta_ratio"] for r in reps])
    block = math.sqrt(sum(r["zeta_ratio_sem"] ** 2 for r in reps)) / len(reps)
    out["zeta_ratio_sem"] = float(max(zr.std(ddof=1) / math.sqrt(len(zr)), block))
    out["zeta_sem"] = out["zeta_ratio_sem"] * out["zeta_theory"]
    out["replicas"] = len(reps)
    return out


PARALLEL_MODES = ("serial", "omp2", "mpi2")


def _parallel_scene(n: int, s_max: float, omp: int) -> Scene:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return Scene.from_dict(dict(
            dim=3, n_particles=n, alpha=0.9, packing_fraction=0.1, s_equilibrate=s_max / 3,
            s_max=s_max, sample_interval=s_max / 3, cooling="rescaled", seed=11,
            tracers=dict(count=10), lammps=dict(omp_threads=omp)), warn=False)


def parallel_child(mode: str, n: int, s_max: float) -> int:
    """One timed run (inside the child process); rank 0 prints a 'BENCH {json}' line."""
    sc = _parallel_scene(n, s_max, 2 if mode == "omp2" else 1)
    w0 = time.perf_counter()
    tr = run(sc)
    wall = time.perf_counter() - w0
    m = tr.meta
    if m.get("mpi_ranks", 1) > 1:
        from mpi4py import MPI

        if MPI.COMM_WORLD.rank != 0:
            return 0
    print("BENCH " + json.dumps({
        "mode": mode, "n": n, "steps": m["counters"]["steps"], "run_wall_s": wall,
        "loop_wall_s": m["loop_wall_s"], "steps_per_s": m["loop_steps_per_s"],
        "loop_cpu_s": m.get("loop_cpu_s_all_ranks", m["loop_cpu_s"]),
        "cpu_s": m.get("cpu_s_all_ranks", m["cpu_s"]),
        "mpi_ranks": m.get("mpi_ranks", 1), "T_last": float(tr.T[-1]),
        "coll_per_s": float(tr.collisions_per_particle[-1] / tr.s[-1])}), flush=True)
    return 0


def parallel_bench(n: int, s_max: float, timeout: float) -> list[dict]:
    """Serial, 2 OpenMP threads, 2 MPI ranks: each in a fresh process."""
    script = str(Path(__file__).resolve())
    mpiexec = shutil.which("mpiexec", path=str(Path(sys.executable).parent)) or shutil.which(
        "mpiexec")
    rows = []
    for mode in PARALLEL_MODES:
        env = dict(os.environ, OMP_NUM_THREADS="2" if mode == "omp2" else "1")
        cmd = [sys.executable, script, "--parallel-child", mode, "--n", str(n),
               "--s-max", str(s_max)]
        if mode == "mpi2":
            if mpiexec is None:
                rows.append({"mode": mode, "error": "mpiexec not found"})
                continue
            cmd = [mpiexec, "-n", "2"] + cmd
        load0 = os.getloadavg()
        ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        w0 = time.perf_counter()
        try:
            r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)
        except subprocess.TimeoutExpired:
            rows.append({"mode": mode, "error": f"timed out after {timeout:g} s"})
            continue
        wall = time.perf_counter() - w0
        ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        lines = [ln for ln in r.stdout.splitlines() if ln.startswith("BENCH ")]
        if r.returncode != 0 or not lines:
            rows.append({"mode": mode, "error": (r.stderr or r.stdout)[-500:]})
            continue
        row = json.loads(lines[-1][6:])
        row.update(process_wall_s=wall, load_before=load0[0], load_after=os.getloadavg()[0],
                   process_cpu_s=(ru1.ru_utime + ru1.ru_stime) - (ru0.ru_utime + ru0.ru_stime))
        rows.append(row)
        print(f"done {mode}: {row['steps_per_s']:.0f} steps/s", file=sys.stderr)
    return rows


def _print_parallel(rows: list[dict]) -> None:
    base = next((r["steps_per_s"] for r in rows if r.get("mode") == "serial"
                 and "error" not in r), None)
    print("steps/s and loop_cpu_s: inside LAMMPS 'run' commands (CPU of all threads/ranks); "
          "run_wall_s, cpu_s: the whole run() call; proc_cpu_s: the child process(es)")
    print(f"{'mode':>7} {'steps':>7} {'loop_wall_s':>11} {'steps/s':>8} {'speedup':>7} "
          f"{'loop_cpu_s':>10} {'run_wall_s':>10} {'cpu_s':>7} {'proc_cpu_s':>10} "
          f"{'load1 before/after':>19}")
    for r in rows:
        if "error" in r:
            print(f"{r['mode']:>7} error: {r['error']}")
            continue
        sp = r["steps_per_s"] / base if base else float("nan")
        print(f"{r['mode']:>7} {r['steps']:7d} {r['loop_wall_s']:11.2f} {r['steps_per_s']:8.0f} "
              f"{sp:7.2f} {r['loop_cpu_s']:10.2f} {r['run_wall_s']:10.2f} {r['cpu_s']:7.2f} "
              f"{r['process_cpu_s']:10.2f} "
              f"{r['load_before']:9.2f}/{r['load_after']:<9.2f}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--s-max", type=float, default=2.0)
    ap.add_argument("--alpha", type=float, default=0.9)
    ap.add_argument("--phi", type=float, default=0.1)
    ap.add_argument("--tc", default="1e-3,3e-3,1e-2")
    ap.add_argument("--dt", default="0.02,0.05,0.1")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--replicas", type=int, default=1,
                    help="seeds per grid point; the error is then the run-to-run spread "
                         "(block errors of one run are about 2x too small)")
    ap.add_argument("--json", action="store_true", help="print JSON instead of a table")
    ap.add_argument("--save", default="", help="also write the rows as JSON to this file")
    ap.add_argument("--plot", default="runs/bench_lammps.png",
                    help="error-vs-cost figure ('' for none)")
    ap.add_argument("--parallel", action="store_true",
                    help="time serial / 2 OpenMP threads / mpiexec -n 2 (N = --n, default "
                         "10000 here) and print the table")
    ap.add_argument("--parallel-child", choices=PARALLEL_MODES, help=argparse.SUPPRESS)
    ap.add_argument("--timeout", type=float, default=1800.0,
                    help="seconds per parallel run before it is abandoned")
    a = ap.parse_args(argv)
    if a.parallel or a.parallel_child:
        n = a.n if "--n" in (argv if argv is not None else sys.argv) else 10000
        s_max = a.s_max if "--s-max" in (argv if argv is not None else sys.argv) else 0.06
        if a.parallel_child:
            return parallel_child(a.parallel_child, n, s_max)
        up = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
        print(f"uptime before: {up}; {os.cpu_count()} CPUs")
        rows = parallel_bench(n, s_max, a.timeout)
        up = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
        _print_parallel(rows)
        print(f"uptime after: {up}")
        if a.save:
            Path(a.save).parent.mkdir(parents=True, exist_ok=True)
            Path(a.save).write_text(json.dumps(rows, indent=2))
        if a.json:
            print(json.dumps(rows, indent=2))
        return 0
    rows = []
    for tc in [float(x) for x in a.tc.split(",")]:
        for dt in [float(x) for x in a.dt.split(",")]:
            reps = [bench_point(a.n, tc, dt, a.s_max, a.alpha, a.phi, a.seed + k)
                    for k in range(a.replicas)]
            r = _combine(reps)
            rows.append(r)
            if not a.json:
                print(f"done tc/tau={tc:g} dt/tc={dt:g} wall={r['wall_s']:.1f}s",
                      file=sys.stderr)
    if a.save:
        Path(a.save).parent.mkdir(parents=True, exist_ok=True)
        Path(a.save).write_text(json.dumps(rows, indent=2))
    if a.json:
        print(json.dumps(rows, indent=2))
    else:
        hdr = (f"{'tc/tau':>7} {'dt/tc':>6} {'steps':>8} {'wall_s':>7} {'cpu_s':>7} "
               f"{'steps/s':>8} {'Matom-st/s':>10} {'alpha-a0':>9} {'(no fit)':>9} "
               f"{'zeta/zth':>8} {'+-':>6} {'coll/Ensk':>9} {'max_ov':>8} {'us/coll':>8}")
        print(hdr)
        for r in rows:
            print(f"{r['tc_over_tau']:7.0e} {r['dt_over_tc']:6.3f} {r['steps']:8d} "
                  f"{r['wall_s']:7.2f} {r['cpu_s']:7.2f} {r['steps_per_s']:8.0f} "
                  f"{r['atom_steps_per_s'] / 1e6:10.1f} {r['alpha_error']:+9.1e} "
                  f"{r['alpha_bias_uncorrected']:+9.1e} {r['zeta_ratio']:8.4f} "
                  f"{r['zeta_ratio_sem']:6.4f} {r['coll_ratio']:9.4f} "
                  f"{r['max_overlap_fraction']:8.1e} {r['us_per_collision']:8.1f}")
    if a.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6, 4))
        for tc in sorted({r["tc_over_tau"] for r in rows}):
            sel = [r for r in rows if r["tc_over_tau"] == tc]
            ax.errorbar([r["cpu_s_per_s"] for r in sel],
                        [r["zeta_ratio"] - 1 for r in sel],
                        yerr=[r["zeta_ratio_sem"] for r in sel], marker="o", ls="-",
                        label=f"t_c/tau = {tc:g}")
            for r in sel:
                ax.annotate(f"dt/t_c={r['dt_over_tc']:g}", (r["cpu_s_per_s"],
                            r["zeta_ratio"] - 1), fontsize=7)
        ax.axhline(0, color="k", lw=0.5)
        ax.set_xscale("log")
        ax.set_xlabel(f"CPU seconds per unit s (N = {a.n})")
        ax.set_ylabel("zeta*/zeta*_theory - 1")
        ax.legend(fontsize=8)
        fig.tight_layout()
        out = Path(a.plot)
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=120)
        if not a.json:
            print(f"plot: {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
