"""CPU per 1% on an impurity's D0*, and the concentration correction against a series.

Each case runs B replicas of a Scene with the event-driven engine, analyses them as
``granlmp run`` does (``granlmp.workflow.summary.summarize``, no pure-fluid reference) and
prints the raw Einstein D0*, its statistical error, the tracer-limit value
(``granlmp.theory.tracer_limit``), the CPU seconds of the process (engine and analysis)
and the CPU per 1% = CPU x (error/1%)^2.

    python benchmarks/bench_tracer_limit.py typical --count 2 --replicas 200
    python benchmarks/bench_tracer_limit.py typical --count 28 --replicas 40
    python benchmarks/bench_tracer_limit.py hard --count 2 --replicas 100 --n 1000
"""

from __future__ import annotations

import argparse
import json
import math
import time

from granlmp.engines import simulate
from granlmp.scene import Scene
from granlmp.theory import D_star
from granlmp.theory.tracer_limit import tracer_correction
from granlmp.workflow.summary import summarize

#: the two named states: (alpha, alpha0, m0/m, sigma0/sigma, s_max, sample_interval)
STATES = {"typical": (0.9, 0.9, 2.0, 1.0, 18.5, 0.025),
          "hard": (0.8, 0.9, 5.0, 2.0, 18.5, 0.025),
          "sized": (0.9, 0.9, 1.0, 1.5, 18.5, 0.025)}


def case(state: str, n: int, count: int, replicas: int, seed: int,
         s_max: float | None) -> dict[str, float]:
    """Run one case and return its numbers."""
    a, a0, m, s, smax, dt = STATES[state]
    scene = Scene.from_dict({
        "dim": 3, "n_particles": n, "packing_fraction": 0.1, "alpha": a,
        "s_max": smax if s_max is None else s_max, "sample_interval": dt,
        "n_replicas": replicas, "seed": seed,
        "observables": ["msd", "vacf", "cooling"],
        "tracers": {"kind": "impurity", "count": count, "mass_ratio": m,
                    "size_ratio": s, "alpha0": a0} if count else {"kind": "self", "count": 8}})
    t0 = time.process_time()
    res = summarize(simulate(scene, "edmd"), "edmd")
    cpu = time.process_time() - t0
    D, err = float(res.D_einstein), float(res.D_einstein_err)
    if not count:  # the pure fluid: its cooling rate only
        return {"n": n, "count": 0, "replicas": replicas, "zeta": res.zeta_measured,
                "zeta_err": res.zeta_measured_err, "cpu_s": cpu}
    # the run's own tracer-limit record (f from the box-free D0*), and f from the raw D0*
    tl = res.tracer_limit or {}
    raw = tracer_correction(3, 0.1, a, n, count, m, s, a0, D_measured=D)
    rel = err / D
    return {"n": n, "count": count, "replicas": replicas, "D": D, "err": err,
            "rel": rel, "D_tracer": tl.get("D_einstein"), "err_tracer": tl.get("D_einstein_err"),
            "factor": tl.get("D_factor"), "fraction": tl.get("fraction"),
            "u_corr": tl.get("uncertainty"), "fraction_raw_D": raw.fraction,
            "u_corr_raw_D": raw.uncertainty, "theory": D_star(3, 0.1, a, a0, m, s),
            "phi": res.phi_measured, "zeta": res.zeta_measured,
            "zeta_err": res.zeta_measured_err, "bath_shift_model": raw.bath_shift,
            "cpu_s": cpu, "cpu_per_1pct": cpu * (rel / 0.01) ** 2,
            "budget_concentration": (res.error_budget or {}).get("concentration"),
            "flags": ",".join(res.flags)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("state", choices=sorted(STATES))
    p.add_argument("--n", type=int, default=281)
    p.add_argument("--count", type=int, nargs="+", default=[2])
    p.add_argument("--replicas", type=int, nargs="+", default=[100])
    p.add_argument("--seed", type=int, default=11)
    p.add_argument("--s-max", type=float, default=None)
    args = p.parse_args()
    reps = args.replicas * len(args.count) if len(args.replicas) == 1 else args.replicas
    for count, b in zip(args.count, reps, strict=True):
        r = case(args.state, args.n, count, b, args.seed, args.s_max)
        print(json.dumps({k: (round(v, 6) if isinstance(v, float) and math.isfinite(v)
                              else v) for k, v in r.items()}), flush=True)


if __name__ == "__main__":
    main()
