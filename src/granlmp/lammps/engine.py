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

Checkpoints (``run(..., checkpoint=PATH)``, format in :mod:`granlmp.lammps.checkpoint`)
are written every CHECKPOINT_SAMPLE_FRACTION of the samples, every CHECKPOINT_WALL_S
seconds of wall time, at the end, and on SIGINT/SIGTERM (then the interrupt is re-raised).
"""

from __future__ import annotations

import math
import os
import re
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from granlmp.analysis.homogeneity import homogeneity_monitors
from granlmp.io import checkpoint_path
from granlmp.scene import Scene
from granlmp.trajectory import Trajectory

from .atoms import Atoms
from .checkpoint import LammpsCheckpointWarning, read_checkpoint, write_checkpoint
from .errors import LammpsRunError, LammpsUnavailable
from .inputs import Design, design, render_input, setup_part
from .loader import lammps_version, load_lammps, new_lammps
from .meta import finish_meta
from .parallel import DeferredSignals, World, world_comm
from .sampler import Sampler as _Sampler

__all__ = ["run", "CHECKPOINT_SAMPLE_FRACTION", "CHECKPOINT_WALL_S", "PIECE_WALL_S"]

#: Periodic checkpoints: after every this fraction of the samples ...
CHECKPOINT_SAMPLE_FRACTION = 0.1
#: ... and at least every this many seconds of wall time (checked between pieces).
CHECKPOINT_WALL_S = 300.0
#: Longest single ``run`` command, in seconds of wall time: the latency of Ctrl-C/SIGTERM.
PIECE_WALL_S = 1.0
PIECE_FIRST_STEPS = 500
PIECE_MIN_STEPS = 50
_MONITOR_FIXES = ("avgv", "avgc", "fext")
#: Test hook, called on every rank after each checkpoint with its reason and the deferred
#: signals (a test child blocks here until its interrupt has arrived).
_checkpoint_hook: Callable[[str, DeferredSignals], None] | None = None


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
    resume = None
    if path is not None:
        resume = world.bcast(read_checkpoint(path, scene, replica) if world.root else None)
    if resume is not None and resume["header"]["state"]["ev"] >= resume["header"]["n_events"]:
        return _finished(scene, replica, resume)
    if resume is not None and resume["header"]["placement"] != ds.placement:
        ds = design(scene, replica, placement=resume["header"]["placement"])
        ds.notes.append("random insertion failed; lattice start used")
    try:
        return _run(ds, progress, world, path, resume)
    except _PlacementFailed:
        if ds.placement != "random":
            raise LammpsRunError("placement failed on a lattice", reason="placement") from None
        ds = design(scene, replica, placement="lattice")
        ds.notes.append("random insertion failed; lattice start used")
        return _run(ds, progress, world, path, None)


class _PlacementFailed(Exception):
    pass


def _finished(scene: Scene, replica: int, ck: dict[str, Any]) -> Trajectory:
    sampler = _Sampler(scene, replica)
    sampler.load(ck["samples"])
    meta = dict(ck["header"]["meta"])
    meta["from_checkpoint"] = True
    return sampler.trajectory(meta)


def _run(ds: Design, progress: bool, world: World, path: Path | None,
         resume: dict[str, Any] | None) -> Trajectory:
    sc = ds.scene
    st = sc.lammps_settings
    wall0, cpu0 = time.perf_counter(), time.process_time()
    keep = bool(st["keep_files"])
    run_dir: Path | None = None
    if keep:
        run_dir = Path("runs") / "lammps" / f"{sc.key()}_r{ds.replica}"
        if world.root:
            run_dir.mkdir(parents=True, exist_ok=True)
    text = render_input(ds)
    if run_dir is not None and world.root:
        (run_dir / "in.hcs").write_text(text)
    sampler = _Sampler(sc, ds.replica)
    meta: dict[str, Any] = {"settings": dict(st), **ds.as_meta()}
    try:
        meta.update(lammps_version())
    except Exception:  # noqa: BLE001 - version facts are optional
        pass
    lmp = new_lammps(omp_threads=int(st["omp_threads"]), comm=world.comm)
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
        counters = {"runs": 0, "steps": 0, "rescales": 0}
        state: dict[str, Any] = {}

        def fail(msg: str, reason: str) -> LammpsRunError:
            meta.update(finish_meta(counters, state, wall0, cpu0, ds, None))
            meta["stopped"] = {"reason": reason, "message": msg}
            return LammpsRunError(msg, partial=sampler.trajectory(meta), reason=reason)

        try:
            lmp.commands_string(setup_part(text))
        except Exception as exc:  # noqa: BLE001 - LAMMPS raises plain Exception
            raise fail(f"LAMMPS setup failed: {exc}", "lammps") from None
        natoms = int(lmp.get_natoms())
        if natoms != ds.n_total:
            raise _PlacementFailed()
        with DeferredSignals(world) as signals:
            return _drive(lmp, ds, sampler, meta, counters, state, fail, progress, wall0,
                          cpu0, world, signals, path, resume, text)
    finally:
        lmp.close()


def _drive(lmp: Any, ds: Design, sampler: _Sampler, meta: dict[str, Any],
           counters: dict[str, int], state: dict[str, Any], fail: Any, progress: bool,
           wall0: float, cpu0: float, world: World, signals: DeferredSignals,
           path: Path | None, resume: dict[str, Any] | None, text: str) -> Trajectory:
    sc = ds.scene
    d = ds.dim
    L = ds.box_length
    overlap_max = float(sc.lammps_setting("overlap_max"))
    atoms = Atoms(lmp)
    typ = atoms.gather("type", 0, 1).copy()
    m = atoms.gather("rmass", 1, 1).copy()
    ids = np.arange(1, atoms.n + 1)
    fluid = typ == 1
    if sc.tracers.kind == "self":
        tracer_ids = ids[fluid][: sc.n_tracers]
    else:
        tracer_ids = ids[typ == 2]
    tracer_rows = tracer_ids - 1
    n_f = int(fluid.sum())
    # A discrete contact spans tc_discrete (phase average of the Verlet contact), slightly
    # less than t_c; the fluid-fluid value is used for every contact.
    tc_count = ds.pairs[0].tc_discrete

    def temperature(v: np.ndarray) -> float:
        vv = v[:, :d]
        return float(np.sum(m[fluid] * np.sum(vv[fluid] ** 2, axis=1)) / (d * n_f))

    s_eq = float(sc.s_equilibrate)
    grid = [s_eq + s for s in sc.s_grid]
    rescale_at: list[float] = []
    if sc.cooling == "rescaled":
        k = 1
        while k * ds.ds_rescale < grid[-1]:
            rescale_at.append(k * ds.ds_rescale)
            k += 1
    events = sorted([(s, 1) for s in grid] + [(s, 0) for s in rescale_at])
    n_every_ckpt = max(1, math.ceil(CHECKPOINT_SAMPLE_FRACTION * len(grid)))

    # s = <v> step dt/l and the contact integral <c> step dt, with <.> the running means of
    # fix avgv / avgc over the whole run. A resume defines new fixes at step0; the sums and
    # counts of the earlier samples (sv, nv; sc, nc) are carried, minus the one sample the
    # new fix repeats at step0 (dv, dc), so the means equal the uninterrupted ones.
    seg: dict[str, Any] = {"step0": 0, "sv": 0.0, "nv": 0, "dv": 0.0, "ndv": 0,
                           "sc": 0.0, "nc": 0, "dc": 0.0, "ndc": 0}
    resumed = False
    if resume is not None:
        h = resume["header"]
        ck_atoms = resume["atoms"]
        if (np.array_equal(ck_atoms["type"], typ)
                and h.get("tracer_ids") == tracer_ids.tolist()):
            resumed = True
        elif world.root:
            warnings.warn(f"checkpoint {path} ignored: its atom types or tracers differ "
                          "from this setup; the run starts afresh and will overwrite it",
                          LammpsCheckpointWarning, stacklevel=3)
    if resumed:
        assert resume is not None
        h = resume["header"]
        state.update(h["state"])
        counters.update(h["counters"])
        sampler.load(resume["samples"])
        fix_lines = [ln for ln in setup_part(text).splitlines()
                     if re.match(rf"fix\s+({'|'.join(_MONITOR_FIXES)})\s", ln)]
        if len(fix_lines) != len(_MONITOR_FIXES):
            raise RuntimeError("template: the monitor fixes avgv, avgc, fext are not found")
        try:
            for name in _MONITOR_FIXES:
                lmp.command(f"unfix {name}")
            lmp.command(f"reset_timestep {int(state['step'])}")
            lmp.commands_list(fix_lines)
            atoms.restore(ck_atoms["x"], ck_atoms["v"], ck_atoms["image"])
            if not state["dirty"]:
                # The saved forces were computed with the half-step velocities (the
                # damping is velocity dependent): set up once, then put them back, and
                # continue with 'pre no' exactly as the uninterrupted run would.
                lmp.command("run 0 pre yes post no")
                atoms.scatter("f", ck_atoms["f"])
        except Exception as exc:  # noqa: BLE001
            raise fail(f"LAMMPS could not restore checkpoint {path}: {exc}", "lammps") from None
        step0 = int(state["step"])
        seg.update(step0=step0, sv=float(state["sv"]), nv=int(state["nv"]),
                   sc=float(state["sc"]), nc=int(state["nc"]))
        if step0 % ds.nevery == 0 and seg["nv"] > 0:  # the new avgv repeats this sample
            seg.update(dv=math.sqrt(2.0 * temperature(atoms.v())), ndv=1)
        if step0 % ds.ncontact == 0 and seg["nc"] > 0:
            seg.update(dc=float(state["c_last"]), ndc=1)
        meta["resumed"] = list(h["meta"].get("resumed", [])) + [{
            "step": int(state["step"]), "samples": sampler.n, "ev": int(state["ev"]),
            "mpi_ranks_before": h.get("mpi_ranks"), "mpi_ranks": world.size}]
    else:
        # Exact T = 1 at t = 0 (velocity create used the all-atom dof count).
        atoms.scale_velocities(math.sqrt(1.0 / temperature(atoms.v())))
        state.update(ln_scale=0.0, dirty=True, step=0, s_zero=None, c_zero=None,
                     t_zero=None, step_zero=None, max_fext=0.0, T=1.0, ev=0, pending=0,
                     sv=0.0, nv=0, sc=0.0, nc=0, c_last=0.0,
                     wall_prev=0.0, cpu_prev=0.0, cpu_all_prev=0.0, checkpoints=0)
    ckpt = {"wall": time.perf_counter(), "samples": sampler.n}
    piece = {"steps": PIECE_FIRST_STEPS}

    def n_fix_samples(every: int) -> int:
        """Samples of a running fix with period ``every`` since the segment start."""
        if state["step"] == seg["step0"]:
            return 0
        return state["step"] // every - (seg["step0"] - 1) // every

    def running(fix: str, every: int, k: str) -> tuple[float, int]:
        """Running mean and count of fix ``fix`` over the whole run (0, 0 if none)."""
        cnt = n_fix_samples(every)
        tot, n = seg["s" + k], seg["n" + k]
        if cnt == 0:
            return (tot / n if n else 0.0), n
        mean = float(lmp.extract_fix(fix, 0, 0))
        if n == 0:  # first segment: the fix's own mean
            return mean, cnt
        n_all = n - seg["nd" + k] + cnt
        return (tot - seg["d" + k] + mean * cnt) / n_all, n_all

    def s_now() -> float:
        mean, n = running("avgv", ds.nevery, "v")
        if n == 0:  # no sample yet (only at step 0)
            mean = math.sqrt(2.0 * state["T"])
        return mean * state["step"] * ds.dt / ds.ell

    def contacts_integral() -> float:
        mean, _ = running("avgc", ds.ncontact, "c")
        return mean * state["step"] * ds.dt

    def do_run(n: int) -> None:
        pre = "yes" if state["dirty"] else "no"
        w, c = time.perf_counter(), time.process_time()
        try:
            lmp.command(f"run {n} pre {pre} post no")
        except Exception as exc:  # noqa: BLE001
            raise fail(f"LAMMPS run failed at step {state['step']}: {exc}", "lammps") from None
        state["loop_wall"] = state.get("loop_wall", 0.0) + time.perf_counter() - w
        state["loop_cpu"] = state.get("loop_cpu", 0.0) + time.process_time() - c
        counters["runs"] += 1
        counters["steps"] += n
        state["step"] += n
        state["dirty"] = False
        # compute Tf (fluid, sum m v^2/(d N_f)): one reduction, not a gather of every atom
        Tn = float(lmp.extract_compute("Tf", 0, 0))
        if not math.isfinite(Tn) or Tn <= 0.0:
            raise fail(f"fluid temperature became {Tn!r} at step {state['step']}", "temperature")
        fext = max(abs(float(lmp.extract_fix("fext", 0, 1, 2))),
                   abs(float(lmp.extract_fix("fext", 0, 1, 3))))
        state["max_fext"] = max(state["max_fext"], fext)
        ov = fext / ds.kn_min / ds.sigma_min
        if ov > overlap_max:
            raise fail(f"largest overlap estimate {ov:.3g} contact distances exceeds "
                       f"lammps.overlap_max = {overlap_max:g} at step {state['step']} "
                       f"(T = {Tn:.4g}); lower lammps.tc_over_tau", "overlap")
        state["T"] = Tn

    def save(reason: str) -> None:
        """Collective: gather the atoms; rank 0 writes the checkpoint."""
        if path is None:
            return
        x, v, img, f = atoms.x(), atoms.v(), atoms.image(), atoms.gather("f", 1, 3)
        for k, fix, every in (("v", "avgv", ds.nevery), ("c", "avgc", ds.ncontact)):
            mean, n = running(fix, every, k)
            if n_fix_samples(every) > 0:  # else the base of this segment is kept as is
                state["s" + k], state["n" + k] = mean * n, n
            elif k == "v":
                state["sv"], state["nv"] = seg["sv"], seg["nv"]
            else:
                state["sc"], state["nc"] = seg["sc"], seg["nc"]
        if n_fix_samples(ds.ncontact) > 0 and state["step"] % ds.ncontact == 0:
            state["c_last"] = float(lmp.extract_compute("ncons", 0, 0))
        state["checkpoints"] = int(state.get("checkpoints", 0)) + 1
        fm = finish_meta(counters, state, wall0, cpu0, ds, None)
        st = dict(state)
        st["wall_prev"], st["cpu_prev"] = fm["wall_s"], fm["cpu_s"]
        st["cpu_all_prev"] = (float(state.get("cpu_all_prev", 0.0))
                              + world.sum(time.process_time() - cpu0))
        if world.root:
            header = {"engine": "lammps", "scene_key": ds.scene.key(), "replica": ds.replica,
                      "placement": ds.placement, "n_total": ds.n_total, "dim": d,
                      "n_samples": sampler.n, "n_events": len(events), "state": st,
                      "counters": dict(counters), "tracer_ids": tracer_ids.tolist(),
                      "mpi_ranks": world.size, "reason": reason, "written": time.time(),
                      "meta": {**meta, **fm}}
            write_checkpoint(path, header, {"x": x, "v": v, "f": f, "image": img, "type": typ},
                             sampler.arrays())
        ckpt["wall"] = time.perf_counter()
        ckpt["samples"] = sampler.n
        if _checkpoint_hook is not None:
            _checkpoint_hook(reason, signals)

    def interrupted() -> None:
        save("interrupt")
        signals.deliver()  # normally raises KeyboardInterrupt

    def run_pending() -> None:
        """Run state['pending'] steps in pieces of at most ~PIECE_WALL_S seconds."""
        while state["pending"] > 0:
            k = min(state["pending"], piece["steps"])
            w = time.perf_counter()
            do_run(k)
            state["pending"] -= k
            w = time.perf_counter() - w
            # rank 0's timing decides the next piece and a wall-time checkpoint
            rate = k / max(w, 1e-9)
            nxt = max(PIECE_MIN_STEPS, min(int(rate * PIECE_WALL_S), 4 * piece["steps"]))
            due = path is not None and time.perf_counter() - ckpt["wall"] > CHECKPOINT_WALL_S
            piece["steps"], due = world.bcast((nxt, due))
            if signals.poll():
                interrupted()
            elif due:
                save("wall")

    def advance_to(target: float) -> None:
        run_pending()  # a chunk interrupted before the checkpoint
        for _ in range(8):
            rate = math.sqrt(2.0 * state["T"]) * ds.dt / ds.ell  # ds per step
            rem = target - s_now()
            n = int(round(rem / rate))
            if n <= 0:
                return
            state["pending"] = n
            run_pending()

    def rescale() -> None:
        lam2 = 1.0 / state["T"]
        atoms.scale_velocities(math.sqrt(lam2))
        state["ln_scale"] += -math.log(lam2)  # lnT_cooled = ln T + sum ln(T_before/T0)
        state["T"] = 1.0
        state["dirty"] = True
        counters["rescales"] += 1

    monitor_on = sampler.records("transverse_ratio")

    need_x = monitor_on or sampler.records("pos")

    def sample() -> None:
        # positions of all atoms are gathered only for the MSD or the monitors
        v = atoms.v()[:, :d]
        x = atoms.x()[:, :d] if need_x else None
        # the Fourier modes of all atoms are only paid for when the Scene asks for them
        mon = homogeneity_monitors(x, v, m, L) if monitor_on else {}
        T_ = temperature(v)
        s_ = s_now() - state["s_zero"]
        coll = (contacts_integral() - state["c_zero"]) / (tc_count * ds.n_total)
        t_ = state["step"] * ds.dt - state["t_zero"]
        tracer: dict[str, np.ndarray] = {}
        if sampler.records("pos"):
            tracer["pos"] = x[tracer_rows] + atoms.image()[tracer_rows, :d] * L
        if sampler.records("vel"):
            tracer["vel"] = v[tracer_rows].copy()
        sampler.add(s=s_, t=t_, T=T_, lnT_cooled=math.log(T_) + state["ln_scale"], coll=coll,
                    **tracer, **mon)

    bar = None
    if progress and world.root:
        try:
            from tqdm import tqdm

            bar = tqdm(total=len(grid), initial=sampler.n, desc="lammps", unit="sample")
        except ImportError:  # pragma: no cover
            bar = None
    try:
        if signals.poll():
            interrupted()
        while state["ev"] < len(events):
            s_target, is_sample = events[state["ev"]]
            advance_to(s_target)
            if is_sample:
                if state["s_zero"] is None:
                    state["s_zero"] = s_now()
                    state["c_zero"] = contacts_integral()
                    state["t_zero"] = state["step"] * ds.dt
                    state["step_zero"] = state["step"]
                sample()
                if bar is not None:
                    bar.update(1)
            else:
                rescale()
            state["ev"] += 1
            if signals.poll():
                interrupted()
            elif (is_sample and sampler.n - ckpt["samples"] >= n_every_ckpt
                  and state["ev"] < len(events)):
                save("periodic")
    finally:
        if bar is not None:
            bar.close()
    if sc.lammps_setting("keep_files"):
        out = Path("runs") / "lammps" / f"{sc.key()}_r{ds.replica}" / "final.data"
        lmp.command(f"write_data {out}")
    save("complete")
    meta.update(finish_meta(counters, state, wall0, cpu0, ds, world))
    return sampler.trajectory(meta)
