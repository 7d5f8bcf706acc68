"""Run one Scene with one engine, once: results are cached by Scene and code version.

Layout of an output folder::

    OUT/scene.toml                      the Scene that was run
    OUT/trajectory_<engine>_r<k>.npz    one per replica (exact, reloadable): its time series,
                                        monitors and tracer curves, and with
                                        ``keep_trajectories`` (or fewer than 4 replicas)
                                        the tracer samples instead of the curves
    OUT/trajectory_<engine>_r0.lammpstrj the first replica as a LAMMPS dump (MDAnalysis)
    OUT/results_<engine>.json           analysis + theory (written last, atomically)
    OUT/*.png                           MSD*(s), C_vv*(s), D*(s) with the theory curves
                                        (when asked: ``plots=True``, ``granlmp run --plots``)
    OUT/pure_reference/                 impurity Scenes: the pure fluid, the not_dilute reference

A results file is reused only when it parses, has every key of ``RESULT_KEYS``, is
complete, and names the same Scene hash, engine and code version. Anything else
(a partial or corrupted file, another Scene) is recomputed, never silently used.
Finished replica trajectories are reused the same way, so an interrupted multi-
replica run resumes at the first missing replica.

A replica is kept as its tracer curves (:func:`granlmp.analysis.curves.without_samples`)
unless the samples are asked for (``keep_trajectories``, ``granlmp run
--keep-trajectories``) or the Scene has fewer than
:data:`~granlmp.analysis.diffusion.MIN_REPLICA_BLOCKS` replicas (its blocks are then
groups of tracers or of time, which need the samples). The analysis, re-analysis with
another window and the figures read either the same way, with the same numbers.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from granlmp._version import __version__
from granlmp.analysis import DiffusionAnalysis, Results
from granlmp.analysis.curves import without_samples
from granlmp.analysis.diffusion import MIN_REPLICA_BLOCKS
from granlmp.engines import get_engine, run_engine
from granlmp.engines import run_engine as _registered_run_engine
from granlmp.io import atomic_write_text, strict_json
from granlmp.progress import progress_bar, seconds
from granlmp.scene import Scene
from granlmp.trajectory import Trajectory
from granlmp.workflow.parallel_replicas import replica_checkpoint_path
from granlmp.workflow.summary import ANALYSIS_VERSION, RESULT_KEYS, RunSummary, summarize


def results_path(out_dir: Path, engine: str) -> Path:
    return Path(out_dir) / f"results_{engine}.json"


def trajectory_path(out_dir: Path, engine: str, replica: int) -> Path:
    return Path(out_dir) / f"trajectory_{engine}_r{replica}.npz"


def load_cached(out_dir: Path, scene: Scene, engine: str) -> RunSummary | None:
    """The cached result for (scene, engine, code version), or None if absent or unusable."""
    p = results_path(out_dir, engine)
    if not p.exists():
        return None
    try:
        res = json.loads(p.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        print(f"granlmp: {p} is unreadable or corrupted; recomputing", file=sys.stderr)
        return None
    if not isinstance(res, dict):
        return None
    ok = (res.get("scene_key") == scene.key() and res.get("engine") == engine
          and res.get("code_version") == __version__ and res.get("complete") is True
          and res.get("analysis_version") == ANALYSIS_VERSION
          and all(k in res for k in RESULT_KEYS))
    return RunSummary.from_dict(res) if ok else None


def _load_replica(path: Path, scene: Scene, engine: str,
                  need_samples: bool = False) -> Trajectory | None:
    if not path.exists():
        return None
    try:
        tr = Trajectory.load(path)
    except Exception:  # noqa: BLE001 - any unreadable file is simply recomputed
        return None
    if tr.engine != engine or tr.scene.key() != scene.key() or not tr.complete:
        return None
    if need_samples and not tr.has_samples:
        return None
    if tr.meta.get("code_version") not in (None, __version__):
        return None
    return tr


def _launcher_int(names: tuple[str, ...], default: int) -> int:
    """The first of the MPI launchers' environment variables ``names`` that is set, as an
    integer (``default`` when none is set or it is not a number)."""
    for var in names:
        if var in os.environ:
            try:
                return int(os.environ[var])
            except ValueError:
                return default
    return default


def mpi_rank() -> int:
    """This process's rank when started by mpiexec/mpirun (0 otherwise).

    Under ``mpirun -np K granlmp run ... --engine lammps`` every rank runs the same driver
    and gets the same Trajectory; only rank 0 writes files.
    """
    return _launcher_int(("PMI_RANK", "OMPI_COMM_WORLD_RANK", "PMIX_RANK",
                          "MV2_COMM_WORLD_RANK"), 0)


def replica_workers(engine: str, n_missing: int, workers: int | None = None) -> int:
    """Processes for ``n_missing`` replicas: ``workers`` if given, else the engine's
    :meth:`~granlmp.engines.Engine.default_workers` (every core for LAMMPS, serial per
    process; 1 for the event-driven engine, seconds per replica). Always 1
    under mpirun (the ranks share one domain-decomposed run) and inside a worker process
    (a sweep already spreads its points over the cores)."""
    import multiprocessing as mp

    if n_missing <= 1 or mpi_world_size() > 1 or mp.parent_process() is not None:
        return 1
    if workers is None:
        workers = get_engine(engine).default_workers()
    return max(1, min(int(workers), n_missing))


def mpi_world_size() -> int:
    """Ranks of an mpirun/mpiexec launch (1 otherwise), from the launcher's environment."""
    return _launcher_int(("PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "PMIX_SIZE",
                          "MV2_COMM_WORLD_SIZE"), 1)


def run_scene(scene: Scene, engine: str, out_dir: str | Path, force: bool = False,
              progress: bool = True, plots: bool = False, dump: bool = False,
              writer: bool | None = None, workers: int | None = None,
              keep_trajectories: bool = False) -> RunSummary:
    """Run (or reuse) every replica of ``scene`` with ``engine`` and analyse them.

    ``keep_trajectories``: keep every replica's tracer samples (positions and velocities
    at every sample) instead of its tracer curves; replicas kept without them are run
    again, and the analysis is redone rather than read from the results file.

    ``writer``: whether this process writes the files; by default rank 0 of an mpirun
    (every rank of a domain-decomposed LAMMPS run gets the same result). A sweep worker
    runs its own scene and always writes. ``workers``: processes for the missing replicas
    (:func:`replica_workers`; default: all cores for LAMMPS, one for the event-driven
    engine); the results are those of the serial loop.
    """
    return analyse_scene(scene, engine, out_dir, force, progress, plots, dump, writer,
                         workers, keep_trajectories)[0]


def pure_reference(scene: Scene, engine: str, out: Path, force: bool = False,
                   progress: bool = False, writer: bool = True) -> tuple[float, float] | None:
    """The pure fluid's measured (zeta*, error) at the Scene's settings, for an impurity
    Scene that observes the cooling (None otherwise): run (or reused) in OUT/pure_reference
    with the same engine, so that theory errors and the engine's own biases cancel in the
    not_dilute test (docs/error-budget.md)."""
    from granlmp.analysis.budget import reference_scene

    ref = reference_scene(scene)
    if ref is None:
        return None
    res, _ = analyse_scene(ref, engine, out / "pure_reference", force=force,
                           progress=progress, plots=False, writer=writer)
    z, dz = res.zeta_measured, res.zeta_measured_err
    return None if z is None or dz is None else (float(z), float(dz))


def keeps_samples(scene: Scene, keep_trajectories: bool = False) -> bool:
    """Whether a run keeps its replicas' tracer samples: when asked, or when the Scene has
    fewer replicas than the analysis needs to use them as blocks."""
    return keep_trajectories or scene.n_replicas < MIN_REPLICA_BLOCKS


def replica_trajectories(scene: Scene, engine: str, out: Path, force: bool = False,
                         progress: bool = False, root: bool = True, dump: bool = False,
                         workers: int | None = None,
                         keep_trajectories: bool = False) -> list[Trajectory]:
    """Every replica of ``scene``: loaded from ``out`` where a valid trajectory is kept,
    otherwise run (in parallel processes where the engine allows, resuming from a
    checkpoint) and saved by the writing rank ``root``, as its tracer curves unless
    :func:`keeps_samples`."""
    if root:
        scene.save(out / "scene.toml")
    samples = keeps_samples(scene, keep_trajectories)
    slots: list[Trajectory | None] = []
    for k in range(scene.n_replicas):  # replicas are independent streams (seed, replica)
        slots.append(None if force else _load_replica(trajectory_path(out, engine, k),
                                                      scene, engine, samples))
    missing = [k for k, tr in enumerate(slots) if tr is None]
    if missing:  # SceneError naming the engine's setting before any replica starts
        get_engine(engine).check_scene(scene)

    def keep(k: int, tr: Trajectory) -> None:
        kept = tr if samples else without_samples(tr)
        slots[k] = kept
        if root:
            kept.save(trajectory_path(out, engine, k))
            ck = replica_checkpoint_path(out, engine, k)
            if ck.exists():
                ck.unlink()
            if dump and k == 0:
                tr.write_lammps_dump(out / f"trajectory_{engine}_r0.lammpstrj")

    n_workers = replica_workers(engine, len(missing), workers)
    # worker processes import the registered engines; a substituted run_engine runs here
    if n_workers > 1 and run_engine is _registered_run_engine:
        from granlmp.workflow.parallel_replicas import run_replicas

        with progress_bar(len(missing), desc=f"{engine} replicas", unit="replica",
                          enabled=progress and root) as bar:
            def kept(k: int, tr: Trajectory) -> None:
                keep(k, tr)
                bar.update(1, note=f"replica {k}: {len(tr.s)} samples, "
                                   f"{seconds(float(tr.meta.get('wall_s', 0.0)))} wall")

            run_replicas(engine, scene, missing, out, n_workers, kept)
    for k in missing:
        if slots[k] is None:
            # an interrupted replica resumes from here (deleted once saved)
            ck = replica_checkpoint_path(out, engine, k)
            keep(k, run_engine(engine, scene, replica=k, progress=progress and root,
                               checkpoint=ck, **_final_checkpoint_kw(engine, root)))
    return [tr for tr in slots if tr is not None]


def _final_checkpoint_kw(engine: str, root: bool) -> dict[str, bool]:
    """``final_checkpoint=False`` for an engine that takes it (edmd) when this process
    writes the trajectory right after the engine returns: that checkpoint would hold the
    same samples and be deleted at once. A kill before the trajectory is written loses
    what one after the last periodic checkpoint loses (at most ``checkpoint_interval``)."""
    import inspect

    if not root or run_engine is not _registered_run_engine:  # a substituted engine call
        return {}
    params = inspect.signature(get_engine(engine).run).parameters
    return {"final_checkpoint": False} if "final_checkpoint" in params else {}


def analyse_scene(scene: Scene, engine: str, out_dir: str | Path, force: bool = False,
                  progress: bool = True, plots: bool = False, dump: bool = False,
                  writer: bool | None = None, workers: int | None = None,
                  keep_trajectories: bool = False) -> tuple[RunSummary, Results | None]:
    """:func:`run_scene`, also returning the analysis results it computed (None when the
    summary came from the cache), so that a caller needing the curves does not analyse
    the trajectories again."""
    out = Path(out_dir)
    root = (mpi_rank() == 0) if writer is None else writer
    out.mkdir(parents=True, exist_ok=True)
    if not force and not keep_trajectories:
        cached = load_cached(out, scene, engine)
        if cached is not None:
            cached.cached = True
            if plots and root:  # asked for after the run: drawn from the kept trajectories
                from granlmp.workflow.plots import plot_saved

                paths = [trajectory_path(out, engine, k) for k in range(scene.n_replicas)]
                cached.plots = plot_saved(paths, scene, engine, cached.theory, out)
            return cached, None
    trajs = replica_trajectories(scene, engine, out, force=force, progress=progress, root=root,
                                 dump=dump, workers=workers,
                                 keep_trajectories=keep_trajectories)
    analysis = DiffusionAnalysis(trajs).run()
    # impurities: the pure fluid's measured cooling rate is the not_dilute reference
    zeta_ref = pure_reference(scene, engine, out, force, progress, root)
    res = summarize(trajs, engine, analysis, zeta_reference=zeta_ref)
    if plots and root:
        from granlmp.workflow.plots import plot_observables

        res.plots = plot_observables({engine: analysis.results}, res.theory, out,
                                     dim=scene.dim, prefix=f"{engine}_")
    res.cached = False
    if root:
        text = strict_json(res.to_dict())
        atomic_write_text(results_path(out, engine), text)
    return res, analysis.results
