"""End-to-end CPU and disk of ``granlmp run`` against the engine's own CPU.

Each Scene is run by ``python -m granlmp run SCENE --out TMP --quiet --json`` in a child
process (a fresh interpreter, so imports count), once per source tree given with ``--src``
(side by side, alternating, ``--repeat`` times). The run's CPU is the child's user + system
time (``resource.getrusage(RUSAGE_CHILDREN)``), the engine's is the ``cpu_s`` of its
results file (summed over replicas), disk is every file the run wrote.

``--cold-cache`` gives every run an empty ``GRANLMP_CACHE_DIR``, so that the theory table
is computed as in the first run of a state (by default the user's cache serves it from the
second run on, :mod:`granlmp.theory.table_cache`).

In an environment with ``PYTHONDONTWRITEBYTECODE`` set (and a source tree without
``__pycache__``) every run compiles granlmp's modules again (about 0.08 CPU s);
``--pyc`` keeps the compiled modules in a temporary folder, as an installed package has
them.

``--phases`` splits one run of each Scene (per source tree) into its parts instead, in one
child process timed with ``time.process_time``: the imports of a run, the engine (with
the checkpoint writes ``granlmp run`` asks for) and its own ``cpu_s``, the trajectory
files, the analysis, the summary (theory table, error budget, homogeneity) and the plots.

``--in-process`` times ``granlmp.workflow.run.run_scene`` inside one child per Scene and
tree instead, after an untimed run of the same Scene (imports, compiled modules and the
theory table then paid once, as in ``granlmp demo`` or a sweep worker): the median of
``--repeat`` runs, each in a fresh output folder.

Scenes: ``--scene FILE`` (repeatable), ``--demo`` (the eight planned states of ``granlmp
demo``), default the planned 2% Scene at packing 0.1, alpha 0.8 (``granlmp plan --dim 3
--packing-fraction 0.1 --alpha 0.8 --target-error 0.02 --engine edmd``).

Example (the current tree against an older commit's)::

    git archive OLD src | tar -x -C /tmp/old && cp -P src/granlmp/edmd/_core*.so \\
        /tmp/old/src/granlmp/edmd/
    python benchmarks/bench_run_cost.py --src /tmp/old/src --src src --repeat 2
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path
from statistics import median

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Cost:
    scene: str
    src: str
    run_cpu_s: float
    engine_cpu_s: float
    disk_mb: float

    @property
    def ratio(self) -> float:
        return self.run_cpu_s / self.engine_cpu_s


def _children_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


#: with ``--pyc``: the children's bytecode folder (PYTHONPYCACHEPREFIX), kept for the run
PYCACHE: str | None = None


def _env(src: Path, tmp: str, cold: bool) -> dict[str, str]:
    """The child's environment: ``src`` first on the path; with ``cold`` an empty cache
    folder (no theory table of an earlier run, :mod:`granlmp.theory.table_cache`); with
    ``--pyc`` compiled modules kept in :data:`PYCACHE`, as an installed package has them."""
    env = {**os.environ, "PYTHONPATH": str(src)}
    if cold:
        env["GRANLMP_CACHE_DIR"] = str(Path(tmp) / "cache")
    if PYCACHE is not None:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env["PYTHONPYCACHEPREFIX"] = PYCACHE
    return env


def run_once(scene: Path, src: Path, extra: list[str], cold: bool = False) -> Cost:
    """One ``granlmp run`` of ``scene`` with the package under ``src``, in a fresh folder."""
    with tempfile.TemporaryDirectory() as tmp:
        env = _env(src, tmp, cold)
        out = Path(tmp) / "out"
        before = _children_cpu()
        r = subprocess.run([sys.executable, "-m", "granlmp", "run", str(scene), "--out",
                            str(out), "--quiet", "--json", "--allow-inhomogeneous",
                            "--allow-not-dilute", *extra],
                           env=env, capture_output=True, text=True)
        cpu = _children_cpu() - before
        if r.returncode not in (0, 1):
            raise SystemExit(f"granlmp run {scene} with {src} failed:\n{r.stderr}")
        res = json.loads((out / "results_edmd.json").read_text())
        disk = sum(p.stat().st_size for p in out.rglob("*") if p.is_file())
    return Cost(scene.name, str(src), cpu, float(res["cpu_s"]), disk / 1e6)


#: the child of ``--phases``: argv = scene file, output folder; prints one JSON object
PHASES = r"""
import json, sys, time
from pathlib import Path
clock = time.process_time
c0 = clock()
import numpy, scipy.special
from granlmp.scene import Scene
from granlmp.workflow import run as wr
import granlmp.edmd.engine
t = {"imports": clock() - c0}
import granlmp.cli as cli
getattr(cli, "keep_freed_memory", lambda: None)()  # what granlmp run does, where it does
from granlmp.analysis import DiffusionAnalysis
from granlmp.engines import run_engine
from granlmp.workflow.summary import summarize
sc, out = Scene.load(sys.argv[1], warn=False), Path(sys.argv[2])
out.mkdir(parents=True, exist_ok=True)
c = clock()
# what granlmp run passes (no checkpoint of a finished replica), where the tree has it
kw = getattr(wr, "_final_checkpoint_kw", lambda engine, root: {})("edmd", True)
trs = [run_engine("edmd", sc, replica=k, progress=False, checkpoint=out / f"ck{k}.npz", **kw)
       for k in range(sc.n_replicas)]
t["engine_with_checkpoints"] = clock() - c
t["engine_cpu_s"] = sum(tr.meta["cpu_s"] for tr in trs)
c = clock()
try:  # the replicas as granlmp run keeps them, where the tree has tracer curves
    from granlmp.analysis.curves import without_samples
    if not wr.keeps_samples(sc):
        trs = [without_samples(tr) for tr in trs]
except ImportError:
    pass
t["tracer_curves"] = clock() - c
c = clock()
for k, tr in enumerate(trs):
    tr.save(wr.trajectory_path(out, "edmd", k))
t["trajectory_files"] = clock() - c
c = clock()
an = DiffusionAnalysis(trs).run()
t["analysis"] = clock() - c
c = clock()
res = summarize(trs, "edmd", an)
t["summary"] = clock() - c
c = clock()
from granlmp.workflow.plots import plot_observables
plot_observables({"edmd": an.results}, res["theory"], out, dim=sc.dim, prefix="edmd_")
t["plots"] = clock() - c
print(json.dumps(t))
"""


#: the child of ``--in-process``: argv = scene file, output folder, repeats; prints the
#: median run CPU, its engine CPU and disk MB as one JSON object
IN_PROCESS = r"""
import json, statistics, sys, time
from pathlib import Path
from granlmp.scene import Scene
from granlmp.workflow.run import run_scene
sc, out, k = Scene.load(sys.argv[1], warn=False), Path(sys.argv[2]), int(sys.argv[3])
run_scene(sc, "edmd", out / "warm", progress=False)
rows = []
for r in range(k):
    c = time.process_time()
    res = run_scene(sc, "edmd", out / f"r{r}", progress=False)
    disk = sum(p.stat().st_size for p in (out / f"r{r}").rglob("*") if p.is_file())
    rows.append((time.process_time() - c, float(res.cpu_s), disk / 1e6))
print(json.dumps([statistics.median(x) for x in zip(*rows)]))
"""


def in_process(scene: Path, src: Path, repeat: int, cold: bool = False) -> Cost:
    """Median CPU of ``run_scene`` on ``scene`` in one warmed-up process (``IN_PROCESS``)."""
    with tempfile.TemporaryDirectory() as tmp:
        env = _env(src, tmp, cold)
        r = subprocess.run([sys.executable, "-c", IN_PROCESS, str(scene), tmp, str(repeat)],
                           env=env, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"in-process runs of {scene} with {src} failed:\n{r.stderr}")
    cpu, engine, disk = json.loads(r.stdout.splitlines()[-1])
    return Cost(scene.name, str(src), cpu, engine, disk)


def phases(scene: Path, src: Path, cold: bool = False) -> dict[str, float]:
    """CPU seconds of each part of one run of ``scene`` (see ``PHASES``)."""
    with tempfile.TemporaryDirectory() as tmp:
        env = _env(src, tmp, cold)
        r = subprocess.run([sys.executable, "-c", PHASES, str(scene), tmp], env=env,
                           capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"phases of {scene} with {src} failed:\n{r.stderr}")
    return json.loads(r.stdout.splitlines()[-1])


def scenes(a: argparse.Namespace, tmp: Path) -> list[Path]:
    """The Scene files to run: given, the demo's planned states, or the planned 2% one."""
    if a.scene:
        return [Path(s) for s in a.scene]
    if a.demo:
        from granlmp.workflow.demo import plan_demo

        _, plans = plan_demo(False, ["edmd"])
        pl = [p.scene for p in plans]
    else:
        from granlmp.workflow.plan import plan

        pl = [plan(3, 0.1, 0.8, target_error=0.02).scene]
    paths = []
    for sc in pl:
        p = tmp / f"eta{sc.packing_fraction:g}_alpha{sc.alpha:g}.toml"
        sc.save(p)
        paths.append(p)
    return paths


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", action="append", help="a Scene file (repeatable)")
    ap.add_argument("--demo", action="store_true", help="the planned states of granlmp demo")
    ap.add_argument("--src", action="append", help="a source tree to import granlmp from "
                    "(repeatable; default the repository's src)")
    ap.add_argument("--repeat", type=int, default=1, help="runs per Scene and tree (median)")
    ap.add_argument("--plots", action="store_true", help="pass --plots to granlmp run")
    ap.add_argument("--phases", action="store_true", help="CPU of each part of one run")
    ap.add_argument("--in-process", action="store_true", help="time run_scene in one "
                    "warmed-up process per Scene and tree (imports paid once)")
    ap.add_argument("--json", action="store_true", help="one JSON object per row")
    ap.add_argument("--cold-cache", action="store_true", help="every run with an empty "
                    "GRANLMP_CACHE_DIR (the theory table computed, as in a first run)")
    ap.add_argument("--pyc", action="store_true", help="keep the children's compiled "
                    "modules (PYTHONPYCACHEPREFIX in a temporary folder; one untimed run "
                    "per Scene and tree first), as an installed package has them")
    a = ap.parse_args(argv)
    if a.repeat < 1:
        print("--repeat must be at least 1", file=sys.stderr)
        return 2
    srcs = [Path(s).resolve() for s in (a.src or [ROOT / "src"])]
    extra = ["--plots"] if a.plots else []
    with tempfile.TemporaryDirectory() as tmp:
        if a.pyc:
            global PYCACHE
            PYCACHE = str(Path(tmp) / "pycache")
        if a.phases:
            for scene in scenes(a, Path(tmp)):
                for s in srcs:
                    if a.pyc:  # compiles what the run imports
                        phases(scene, s, a.cold_cache)
                    cpu = phases(scene, s, a.cold_cache)
                    print(json.dumps({"scene": scene.name, "src": str(s), **cpu}))
            return 0
        rows = []
        for scene in scenes(a, Path(tmp)):
            if a.in_process:
                rows += [in_process(scene, s, a.repeat, a.cold_cache) for s in srcs]
                continue
            runs: dict[Path, list[Cost]] = {s: [] for s in srcs}
            for s in srcs if a.pyc else []:  # compiles what the run imports
                run_once(scene, s, extra, a.cold_cache)
            for _ in range(a.repeat):
                for s in srcs:  # alternating, side by side
                    runs[s].append(run_once(scene, s, extra, a.cold_cache))
            for s, cs in runs.items():
                rows.append(Cost(scene.name, str(s), median(c.run_cpu_s for c in cs),
                                 median(c.engine_cpu_s for c in cs),
                                 median(c.disk_mb for c in cs)))
    if a.json:
        for c in rows:
            print(json.dumps({**asdict(c), "ratio": c.ratio}))
        return 0
    print("| scene | source | granlmp run CPU s | engine CPU s | ratio | disk MB |")
    print("|---|---|---|---|---|---|")
    for c in rows:
        print(f"| {c.scene} | {c.src} | {c.run_cpu_s:.2f} | {c.engine_cpu_s:.2f} | "
              f"{c.ratio:.1f} | {c.disk_mb:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
