"""The planner's cost model against the runs it predicts: event-driven engine CPU and
post-processing CPU at dilute and dense states, and the whole ``granlmp run``.

For each state a Scene (``--n`` particles, ``--replicas``, ``--s-max``, alpha ``--alpha``,
rescaled cooling, default sampling) is predicted by
:func:`granlmp.workflow.cost_model.cost_model` (calibrated once per dimension in
``--cache``, default a fresh folder, so the probes run here) and then run twice:

* in this process by ``run_scene`` (no plots), timed with ``time.process_time`` after an
  untimed warm-up run and with the theory table computed afresh: the engine's ``cpu_s``
  and the rest (post-processing), what the model predicts;
* as ``python -m granlmp run SCENE --quiet --json`` in a fresh interpreter: its user +
  system CPU (``resource.getrusage(RUSAGE_CHILDREN)``), which adds Python's start-up and
  the imports of the run to the model's engine + post-processing.

``--plans`` instead plans and runs the states of tests/test_plan.py's slow check (3D,
target 0.2, 32 probe and at least 32 planned replicas, boxes of at most 250 particles:
packing 0.1, alpha 0.9 and packing 0.25, alpha 0.7 with the box rule, and the latter with
``box_rule = "cap"``) and prints the predicted and achieved errors and CPU.

Example::

    python benchmarks/bench_cost_model.py --n 2000 --replicas 8
    python benchmarks/bench_cost_model.py --plans
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

#: (dimension, packing fraction) of the default table
STATES = ((3, 0.005), (3, 0.01), (3, 0.1), (3, 0.25), (2, 0.01), (2, 0.2))


@dataclass(frozen=True)
class Row:
    dim: int
    packing_fraction: float
    n_particles: int
    n_replicas: int
    engine_predicted_s: float
    engine_s: float
    post_predicted_s: float
    post_s: float
    run_s: float


def _children_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def fresh_run(scene_file: Path, out: Path) -> float:
    """User + system CPU of ``granlmp run`` of ``scene_file`` in a child interpreter."""
    before = _children_cpu()
    r = subprocess.run([sys.executable, "-m", "granlmp", "run", str(scene_file), "--out",
                        str(out), "--quiet", "--json", "--allow-inhomogeneous"],
                       env=os.environ.copy(), capture_output=True, text=True)
    if r.returncode not in (0, 1):
        raise SystemExit(f"granlmp run {scene_file} failed:\n{r.stderr}")
    return _children_cpu() - before


def measure(dim: int, eta: float, a: argparse.Namespace, tmp: Path) -> Row:
    """Predicted and achieved CPU of one state (see the module docstring)."""
    from granlmp.scene import Scene
    from granlmp.theory.table_cache import computed
    from granlmp.workflow.cost_model import cost_model
    from granlmp.workflow.run import run_scene

    sc = Scene.from_dict({"dim": dim, "n_particles": a.n, "packing_fraction": eta,
                          "alpha": a.alpha, "s_max": a.s_max, "n_replicas": a.replicas,
                          "seed": 23}, warn=False)
    pred = cost_model("edmd", dim).predict(sc)
    tag = f"d{dim}_eta{eta:g}"
    run_scene(sc.replace(n_replicas=1, s_max=2.0), "edmd", tmp / f"{tag}_warm", force=True,
              progress=False)
    c = time.process_time()
    with computed():  # the theory table of a first run, as the model predicts
        res = run_scene(sc, "edmd", tmp / tag, force=True, progress=False, plots=False)
    total = time.process_time() - c
    scene_file = tmp / f"{tag}.toml"
    sc.save(scene_file)
    run_s = fresh_run(scene_file, tmp / f"{tag}_fresh")
    return Row(dim, eta, sc.n_particles, sc.n_replicas, pred.engine_s, float(res.cpu_s),
               pred.analysis_s, total - float(res.cpu_s), run_s)


def plans(tmp: Path) -> None:
    """Predicted against achieved error and CPU of the slow plan check's states."""
    from granlmp.theory.table_cache import computed
    from granlmp.workflow.plan import PlanRules, plan
    from granlmp.workflow.run import run_scene

    print("| packing, alpha | box rule | N, replicas | statistical predicted / achieved | "
          "total predicted / achieved | engine CPU s predicted / achieved | "
          "run CPU s predicted / achieved |")
    print("|---|---|---|---|---|---|---|")
    for eta, alpha, rule in ((0.1, 0.9, "term"), (0.25, 0.7, "cap"), (0.25, 0.7, "term")):
        rules = PlanRules(n_max=250, min_replicas=32, probe_replicas=32, box_rule=rule)
        p = plan(3, eta, alpha, target_error=0.2, rules=rules)
        c = time.process_time()
        with computed():
            res = run_scene(p.scene, p.engine, tmp / f"plan{eta}{rule}", progress=False)
        run_s = time.process_time() - c
        got, pc = res["error_budget"], p.cost[p.engine]
        print(f"| {eta:g}, {alpha:g} | {rule} | {p.scene.n_particles}, {p.scene.n_replicas} | "
              f"{p.error_budget.statistical:.2%} / {got['statistical']:.2%} | "
              f"{p.predicted_rel_error:.2%} / {got['total']:.2%} | "
              f"{pc.engine_s:.3g} / {float(res['cpu_s']):.3g} | {pc.total_s:.3g} / {run_s:.3g} |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000, help="particles per box")
    ap.add_argument("--replicas", type=int, default=8)
    ap.add_argument("--s-max", type=float, default=10.0)
    ap.add_argument("--alpha", type=float, default=0.9)
    ap.add_argument("--cache", help="cost-model cache folder (default: a fresh one)")
    ap.add_argument("--state", action="append", metavar="D:ETA",
                    help="a state, e.g. 3:0.005 (repeatable; default the six of STATES)")
    ap.add_argument("--json", action="store_true", help="one JSON object per row")
    ap.add_argument("--plans", action="store_true", help="the slow plan check's states")
    a = ap.parse_args(argv)
    try:
        states = ([(int(s.split(":")[0]), float(s.split(":")[1])) for s in a.state]
                  if a.state else list(STATES))
    except (ValueError, IndexError):
        print("--state: expected D:ETA, e.g. 3:0.005", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["GRANLMP_CACHE_DIR"] = a.cache or str(Path(tmp) / "cache")
        if a.plans:
            plans(Path(tmp))
            return 0
        rows = [measure(d, eta, a, Path(tmp)) for d, eta in states]
    if a.json:
        for r in rows:
            print(json.dumps(asdict(r)))
        return 0
    print("| d | packing | N, replicas | engine CPU s predicted / achieved | "
          "post-processing CPU s predicted / achieved | granlmp run CPU s "
          "(engine + post) predicted / achieved, fresh process |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r.dim} | {r.packing_fraction:g} | {r.n_particles}, {r.n_replicas} | "
              f"{r.engine_predicted_s:.3g} / {r.engine_s:.3g} | "
              f"{r.post_predicted_s:.3g} / {r.post_s:.3g} | "
              f"{r.engine_predicted_s + r.post_predicted_s:.3g} / {r.run_s:.3g} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
