"""In-process LAMMPS run of a Scene, sampled on the collision-number grid.

The SETUP part of the rendered input (:mod:`granlmp.lammps.inputs`) is executed through
the ``lammps`` Python module; then the driver advances with ``run N`` chunks (no per-step
Python callback; a chunk is cut into pieces of at most ~PIECE_WALL_S seconds, bit for bit
the same dynamics since the pieces run with ``pre no``) and, between chunks, gathers the
atom arrays by atom id (``gather_atoms``, collective, so the same code runs on one rank
or under ``mpiexec -n P``):

* s (Eq. 2.22) is the integral of v(t)/l dt with v = sqrt(2T/m) of the measured fluid
  temperature: LAMMPS keeps the running mean of sqrt(2T) sampled every ``nevery`` steps
  (fix avgv), so s(t) = <v> t/l without Python work per step. The chunk lengths are
  predicted from the current T and corrected once, so every sample lands on the s grid
  to within a few steps;
* in free cooling T decays as exp(-zeta* s) (Eq. 2.25) while t_c stays fixed, so the
  steps per unit s grow as T^(-1/2) = exp(zeta* s/2);
* in rescaled cooling all velocities are multiplied by sqrt(T0/T) every ``ds_rescale``
  (lammps.rescale_interval collisions per particle); the log of the factors is
  accumulated in lnT_cooled, which then reads as the free-cooling ln T;
* collisions are counted from contacts (compute contact/atom every ~t_c): a linear
  spring contact lasts t_c whatever the impact speed (integrated: tc_discrete, slightly
  less), so collisions = integral of contacts dt / tc_discrete.

Safety: the run stops with :class:`LammpsRunError` (carrying the partial Trajectory)
when the largest overlap estimate exceeds overlap_max times the contact distance, when T
is not finite, or when LAMMPS raises.

The run itself is a :class:`~granlmp.lammps.runner.Runner` (phases: set up, equilibrate,
sample, finish). Checkpoints (``run(..., checkpoint=PATH)``, format in
:mod:`granlmp.lammps.checkpoint`)
are written every CHECKPOINT_SAMPLE_FRACTION of the samples, every CHECKPOINT_WALL_S
seconds of wall time, at the end, and on SIGINT/SIGTERM (then the interrupt is re-raised).
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

from granlmp.io import checkpoint_path
from granlmp.scene import Scene
from granlmp.trajectory import Trajectory

from .checkpoint import Checkpoint, read_checkpoint
from .errors import LammpsRunError, LammpsUnavailable
from .inputs import Design, design, render_input
from .loader import lammps_version, load_lammps, new_lammps
from .parallel import DeferredSignals, World, world_comm
from .runner import (
    CHECKPOINT_SAMPLE_FRACTION,
    CHECKPOINT_WALL_S,
    PIECE_WALL_S,
    PlacementFailed,
    Runner,
)
from .sampler import Sampler

__all__ = ["run", "CHECKPOINT_SAMPLE_FRACTION", "CHECKPOINT_WALL_S", "PIECE_WALL_S"]


def run(scene: Scene, replica: int = 0, progress: bool = False,
        checkpoint: str | os.PathLike[str] | None = None) -> Trajectory:
    """Run ``scene`` (replica ``replica``) in-process with LAMMPS; return its Trajectory.

    Start: random non-overlapping insertion (a lattice above packing 0.25 in 3D / 0.40 in
    2D, or when insertion fails), Maxwellian velocities with zero momentum, fluid T = 1.
    After s_equilibrate collision numbers (Eq. 2.22, with the measured T) s and t are set
    to 0 and samples are taken at s = scene.s_grid (meta['t_equilibrate'] is the time
    spent before). Free cooling: T(s) = T(0) exp(-zeta* s) (Eq. 2.25) and, t_c being fixed,
    the steps per unit s grow as T^(-1/2). Rescaled cooling: T is reset to 1 every
    lammps.rescale_interval collisions per particle and lnT_cooled accumulates the factors.

    Checkpoint and resume: with ``checkpoint=PATH`` the full state (every atom's wrapped
    position, image flags, velocity, force and type; s, t, the collision and rescale
    accumulators, counters and every sample so far) is written to PATH atomically every
    CHECKPOINT_SAMPLE_FRACTION of the samples, every CHECKPOINT_WALL_S seconds, at the end
    and when SIGINT or SIGTERM arrives (while the run is in progress the Python handlers of
    both are deferred to the next piece boundary, at most ~PIECE_WALL_S s later; the
    checkpoint is written and then the original handler runs, i.e. KeyboardInterrupt is
    re-raised). A later call with the same PATH resumes from it: the samples taken before
    are kept exactly, s, t and the collision count continue from their saved values. A
    checkpoint of another Scene key, replica or code version, or an unreadable one, is
    ignored with a LammpsCheckpointWarning (and overwritten). A finished checkpoint
    returns its Trajectory without running. How close a resumed run is to an
    uninterrupted one: the state is restored bit for bit (float64 positions, velocities,
    forces - the damping depends on the half-step velocities - and image flags, the step
    number, the sums behind the s and collision integrals; same neighbour settings), so
    the continuation is the uninterrupted run up to rounding. Measured (N = 300): a
    checkpoint right after a velocity rescale, where LAMMPS re-initialises anyway, resumed
    bit-identically to the end; elsewhere the resume rebuilds the neighbour lists and
    re-wraps the atoms into the box earlier than the uninterrupted run, a ~1e-14 change
    that the chaotic dynamics amplifies (same sample steps and T to 1e-12 for the first
    samples, T differing by ~1 % after ~20 collisions per particle): statistically
    equivalent, not bit-identical. A LammpsRunError leaves the last periodic checkpoint
    in place (a rerun resumes from it and will usually stop the same way).

    MPI: under ``mpiexec -n P python ...`` (the wheel's MPICH, communicator
    MPI_COMM_WORLD through mpi4py) LAMMPS decomposes the box over the P ranks. All
    ranks must call run() with the same arguments; tracer positions, velocities and the
    monitors are gathered by atom id, so every rank returns the same, complete
    Trajectory (meta['mpi_ranks'] = P, meta['cpu_s_all_ranks'] their total CPU time;
    the timing entries of meta are per rank). Only rank 0 writes files (checkpoints,
    keep_files output): callers should save results from rank 0 only. The start is the
    serial one (create_atoms random and velocity loop geom do not depend on P) but the
    atom ids, hence which atoms are the self-diffusion tracers, do; rounding differs
    (other summation order), so T(s) and the collision count agree with the serial run
    closely for a while and statistically after. A checkpoint resumes on any number of
    ranks (atoms are restored by id; should the atom types differ - a lattice start with
    impurities numbers atoms rank by rank - it is ignored with a warning).

    Raises LammpsSettingsError for bad settings before anything runs, and LammpsRunError
    (with ``.partial``, the Trajectory sampled so far) when a safety check or LAMMPS stops
    the run. ``progress`` shows a tqdm bar over the samples (rank 0).
    """
    scene.validate(warn=False)
    path = checkpoint_path(checkpoint)
    ds = design(scene, replica)
    load_lammps()  # preloads libmpi before mpi4py attaches to it
    world = World(world_comm())
    resume: Checkpoint | None = None
    if path is not None:
        resume = world.bcast(read_checkpoint(path, scene, replica) if world.root else None)
    if resume is not None and resume.finished:
        return _finished(scene, replica, resume)
    if resume is not None and resume.placement != ds.placement:
        ds = design(scene, replica, placement=resume.placement)
        ds.notes.append("random insertion failed; lattice start used")
    try:
        return _run(ds, progress, world, path, resume)
    except PlacementFailed:
        if ds.placement != "random":
            raise LammpsRunError("placement failed on a lattice", reason="placement") from None
        ds = design(scene, replica, placement="lattice")
        ds.notes.append("random insertion failed; lattice start used")
        return _run(ds, progress, world, path, None)


def _finished(scene: Scene, replica: int, ck: Checkpoint) -> Trajectory:
    sampler = Sampler(scene, replica)
    sampler.load(ck.samples)
    meta = dict(ck.meta)
    meta["from_checkpoint"] = True
    return sampler.trajectory(meta)


def _run(ds: Design, progress: bool, world: World, path: Path | None,
         resume: Checkpoint | None) -> Trajectory:
    sc = ds.scene
    st = sc.lammps
    wall0, cpu0 = time.perf_counter(), time.process_time()
    run_dir: Path | None = None
    if st.keep_files:
        run_dir = Path("runs") / "lammps" / f"{sc.key()}_r{ds.replica}"
        if world.root:
            run_dir.mkdir(parents=True, exist_ok=True)
    text = render_input(ds)
    if run_dir is not None and world.root:
        (run_dir / "in.hcs").write_text(text)
    meta: dict[str, Any] = {"settings": st.as_dict(), **ds.as_meta()}
    try:
        meta.update(lammps_version())
    except Exception:  # noqa: BLE001 - version facts are optional
        pass
    lmp = new_lammps(omp_threads=int(st.omp_threads), comm=world.comm)
    try:
        nranks = int(lmp.extract_setting("world_size"))
        if nranks != world.size:
            raise LammpsUnavailable(
                f"LAMMPS runs on {nranks} MPI ranks but the driver sees {world.size}: "
                "running under mpiexec needs mpi4py built for the same MPI "
                "(pip install mpi4py)")
        meta["mpi_ranks"] = nranks
        if run_dir is not None:
            app = " append" if resume is not None else ""
            lmp.command(f"log {run_dir / 'log.lammps'}{app}")
        runner = Runner(lmp, ds, world, path, text, meta, wall0, cpu0, run_dir)
        runner.set_up()
        with DeferredSignals(world) as signals:
            return runner.run(signals, resume, progress)
    finally:
        lmp.close()
