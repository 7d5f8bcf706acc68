"""CPU cost of a Scene per engine, from a model calibrated by short probe runs on the machine
it runs on.

Engine CPU per replica (what ``results.json`` reports as ``cpu_s``, summed over replicas):

* event-driven: ``c0 + c_work * N_total * c_pp + c_extra * C * f + c_sample * N_total * M``,
  with ``c_pp`` the collisions per particle of the run (``melt_collisions`` elastic ones,
  then sqrt(2) pi^((d-1)/2) chi / Gamma(d/2) per unit s, the Enskog frequency times l/v,
  over ``s_equilibrate + s_max``), C = N_total c_pp / 2 the collisions, f the cell grid's
  pair-test equivalents per collision (:class:`granlmp.edmd.seam.CellWork`: R crossings
  plus the pair tests, from the engine's cell-width rule and the Enskog mean free path;
  354 at packing 0.005, 50 at 0.1 in 3D at N = 4000) and M the number of samples;
* LAMMPS: ``c0 + c_work * N_total * steps + c_sample * N_total * M``, steps = the
  equilibration and production step counts of :func:`granlmp.lammps.inputs.run_counts`.

Each engine says what its work is (:meth:`~granlmp.engines.Engine.cost_inputs`: ``work``
and ``extra_work``, one coefficient each).

Post-processing CPU of ``granlmp run`` without plots (DiffusionAnalysis, the summary with
its theory table and error budget and the trajectory files; not the start-up of Python nor
the first imports of the analysis):
``c_post0 + R * n_tracers * (c_analysis * F log2 F + c_io * M)``, with F the FFT length
(the next power of two above 2M): the origin-averaged MSD and autocorrelation are one FFT
per tracer and coordinate, and the files hold M samples per tracer.

The coefficients come from a few probe runs (non-negative least squares) and are cached
in ``$GRANLMP_CACHE_DIR`` (default ``$XDG_CACHE_HOME/granlmp`` or ``~/.cache/granlmp``),
``cost_model.json``, with the probe's date, the machine (``platform.node()``) and its CPU
model; a cache from another machine, code version or :data:`MODEL_VERSION` is
recalibrated.

Example
-------
>>> from granlmp.scene import Scene
>>> sc = Scene(dim=3, n_particles=500, alpha=0.9, packing_fraction=0.1)
>>> model = cost_model("edmd")                               # doctest: +SKIP
>>> round(model.predict(sc).engine_s, 2)                     # doctest: +SKIP
0.27
>>> round(model.predict(sc.replace(packing_fraction=0.005)).engine_s, 2)  # doctest: +SKIP
0.7
"""

from __future__ import annotations

import datetime
import json
import math
import platform
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from granlmp._version import __version__
from granlmp.edmd.seam import collisions_per_unit_s  # noqa: F401 - re-exported
from granlmp.engines import CostProbe, get_engine
from granlmp.io import atomic_write_text, cache_dir  # cache_dir: re-exported for the planner
from granlmp.scene import Scene

CACHE_FILE = "cost_model.json"
#: the layout and meaning of the cached coefficients: 2 = the event-driven cell-grid term
#: and post-processing without plots (a cache of another version is recalibrated)
MODEL_VERSION = 2


def cpu_model() -> str:
    """The CPU model string (Linux /proc/cpuinfo, else platform.processor())."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _fft_work(scene: Scene) -> float:
    m = scene.n_samples
    f = 1 << int(math.ceil(math.log2(2 * m)))
    return scene.n_tracers * f * math.log2(f)


def engine_work(scene: Scene, engine: str) -> float:
    """Per replica: the engine's work units (particle-collisions event-driven, atom-steps
    LAMMPS), from its :meth:`~granlmp.engines.Engine.cost_inputs`."""
    return get_engine(engine).cost_inputs(scene).work


def work_terms(scene: Scene, engine: str) -> tuple[float, ...]:
    """Per replica: ``work`` then every ``extra_work`` term of the engine's cost inputs."""
    inp = get_engine(engine).cost_inputs(scene)
    return (float(inp.work), *(float(x) for x in inp.extra_work))


@dataclass(frozen=True)
class CostPrediction:
    """Predicted CPU seconds of a whole Scene (all replicas) with one engine."""

    engine: str
    engine_s: float
    #: analysis, summary and trajectory files
    analysis_s: float

    @property
    def total_s(self) -> float:
        return self.engine_s + self.analysis_s


@dataclass(frozen=True)
class CostModel:
    """Calibrated CPU cost coefficients of one engine in one dimension on one machine."""

    engine: str
    dim: int
    c0: float           # s per replica
    c_work: float       # s per unit of the engine's work (CostInputs.work)
    c_extra: tuple[float, ...]  # s per unit of each CostInputs.extra_work term
    c_sample: float     # s per particle and sample
    c_analysis: float   # s per tracer-replica and F log2 F of the FFT length F
    c_io: float         # s per tracer-replica and sample (trajectory files)
    c_post0: float      # s per run (theory table, summary)
    calibrated: str     # ISO date and time of the probe (UTC)
    machine: str
    cpu: str
    code_version: str
    model_version: int

    def replica_s(self, scene: Scene) -> float:
        """Engine CPU seconds of one replica."""
        work = work_terms(scene, self.engine)
        coef = (self.c_work, *self.c_extra)
        if len(work) != len(coef):
            raise ValueError(f"engine {self.engine}: {len(work) - 1} extra work terms, the "
                             f"model has {len(self.c_extra)} coefficients")
        return (self.c0 + sum(c * w for c, w in zip(coef, work, strict=True))
                + self.c_sample * scene.n_total * scene.n_samples)

    def predict(self, scene: Scene) -> CostPrediction:
        eng = scene.n_replicas * self.replica_s(scene)
        per = self.c_analysis * _fft_work(scene) + self.c_io * scene.n_tracers * scene.n_samples
        return CostPrediction(self.engine, eng, self.c_post0 + scene.n_replicas * per)

    def matches_here(self) -> bool:
        return (self.machine == platform.node() and self.cpu == cpu_model()
                and self.code_version == __version__ and self.model_version == MODEL_VERSION)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> CostModel:
        """From :func:`dataclasses.asdict` as cached (JSON lists back to tuples)."""
        return cls(**{**d, "c_extra": tuple(float(c) for c in d["c_extra"])})


#: post-processing (analysis, summary, files) does not depend on the engine: its
#: coefficients are measured on this engine's probes (seconds) and shared by the others
POST_PROCESSING_ENGINE = "edmd"


#: replicas of each post-processing probe in 3D (twice as many in 2D, whose probes are
#: half the size): the analysis of a planned run covers thousands of tracer-replicas, so
#: the probes' analysis must too for its per-tracer terms to show
POST_PROBE_REPLICAS = 4


def _probe_scene(probe: CostProbe, dim: int, replicas: int = 1) -> Scene:
    n = probe.n_particles if dim == 3 else probe.n_particles // 2
    return Scene.from_dict({"dim": dim, "n_particles": n,
                            "packing_fraction": probe.packing_fraction, "alpha": 0.9,
                            "s_equilibrate": probe.s_equilibrate, "s_max": probe.s_max,
                            "sample_interval": probe.sample_interval, "seed": 97,
                            "n_replicas": replicas}, warn=False)


def _post_row(scene: Scene) -> list[float]:
    r = scene.n_replicas
    return [1.0, r * _fft_work(scene), r * scene.n_tracers * scene.n_samples]


def _probe_post(scenes: list[Scene], engine: str, tmp: Path) -> tuple[list[float], list[float]]:
    """Engine CPU per replica and post-processing CPU of each probe through ``granlmp run``
    without plots (what the run does by default). An untimed first run loads the analysis
    modules, whose import is start-up, not per-run work; the theory table is computed
    afresh for each probe, as once in every run."""
    from granlmp.theory.table_cache import computed
    from granlmp.workflow.run import run_scene

    run_scene(scenes[0].replace(s_max=2.0, n_replicas=1), engine, tmp / "warm-up",
              force=True, progress=False, plots=False)
    cpu, post = [], []
    for k, sc in enumerate(scenes):
        c = time.process_time()
        with computed():  # not from the theory cache: a planned state's first run
            res = run_scene(sc, engine, tmp / str(k), force=True, progress=False,
                            plots=False)
        total = time.process_time() - c
        cpu.append(float(res.cpu_s) / sc.n_replicas)
        post.append(max(0.0, total - float(res.cpu_s)))
    return cpu, post


def calibrate(engine: str, dim: int = 3) -> CostModel:
    """Run the probe Scenes of ``engine`` (through ``granlmp run`` without plots, in a
    temporary folder, for the post-processing engine; the engine alone otherwise) and fit
    the cost coefficients by non-negative least squares (a few seconds)."""
    import tempfile

    from scipy.optimize import nnls

    eng = get_engine(engine)
    reps = POST_PROBE_REPLICAS * (1 if dim == 3 else 2) \
        if engine == POST_PROCESSING_ENGINE else 1
    scenes = [_probe_scene(p, dim, reps) for p in eng.cost_probes]
    rows = [[1.0, *work_terms(sc, engine), sc.n_total * sc.n_samples] for sc in scenes]
    if engine == POST_PROCESSING_ENGINE:
        with tempfile.TemporaryDirectory() as tmp:
            cpu, post = _probe_post(scenes, engine, Path(tmp))
        pc = _nnls(np.asarray([_post_row(sc) for sc in scenes]), np.asarray(post), nnls)
    else:  # the engine alone; post-processing is measured once
        cpu = [float(eng.run(sc).meta["cpu_s"]) for sc in scenes]
        m = cost_model(POST_PROCESSING_ENGINE, dim)
        pc = np.array([m.c_post0, m.c_analysis, m.c_io])
    coef = _nnls(np.asarray(rows), np.asarray(cpu), nnls)
    return CostModel(engine=engine, dim=dim, c0=float(coef[0]), c_work=float(coef[1]),
                     c_extra=tuple(float(c) for c in coef[2:-1]),
                     c_sample=float(coef[-1]), c_analysis=float(pc[1]), c_io=float(pc[2]),
                     c_post0=float(pc[0]),
                     calibrated=datetime.datetime.now(datetime.timezone.utc)
                     .isoformat(timespec="seconds"),
                     machine=platform.node(), cpu=cpu_model(), code_version=__version__,
                     model_version=MODEL_VERSION)


def _nnls(a: np.ndarray, y: np.ndarray, nnls: Any) -> np.ndarray:
    scale = a.max(axis=0)  # column scaling keeps nnls well conditioned
    return nnls(a / scale, y)[0] / scale


def cost_model(engine: str, dim: int = 3, recalibrate: bool = False) -> CostModel:
    """The cached cost model of ``engine`` in ``dim`` dimensions, calibrated if absent,
    from another machine or code version, or when ``recalibrate``."""
    path = cache_dir() / CACHE_FILE
    data: dict[str, dict] = {}
    try:
        data = json.loads(path.read_text())
        if not isinstance(data, dict):
            data = {}
    except (OSError, ValueError):
        data = {}
    key = f"{engine}-{dim}d"
    if not recalibrate and key in data:
        try:
            model = CostModel.from_dict(data[key])
            if model.matches_here():
                return model
        except (TypeError, KeyError, ValueError):  # an older layout: recalibrate
            pass
    model = calibrate(engine, dim)
    data[key] = asdict(model)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(data, indent=1, sort_keys=True))
    return model
