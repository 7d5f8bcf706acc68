"""Run a :class:`~granlmp.scene.Scene` with the native event-driven engine.

The C++ core (:mod:`granlmp.edmd._core`) integrates smooth inelastic hard spheres (d = 3)
or disks (d = 2) exactly: free streaming between binary collisions that follow Eq. (2.1)
with restitution alpha (fluid-fluid), alpha0 (fluid-impurity) and alpha00
(impurity-impurity), so each collision loses (mu/2)(1 - alpha^2)(sigma.g)^2 of kinetic
energy (Sec. 2). Python drives it in chunks (one chunk: at most ``CHUNK_EVENTS`` events or
up to the next sample), so Ctrl-C, progress bars and checkpoints live between chunks and
the event loop itself never enters Python.

Phases of a run:

1. lattice + Maxwellian velocities at T = 1 with zero total momentum
   (:mod:`granlmp.initial`), melted elastically for ``melt_collisions`` collisions per
   particle, then rescaled to T = 1 exactly;
2. ``s_equilibrate`` units of the collision number s (Eq. 2.22, s = int v(t)/l dt with
   v = sqrt(2T) and l = 1/n) with the real restitution, not sampled;
3. samples exactly on the Scene's s grid (s = 0 at the end of phase 2).

In ``rescaled`` cooling the fluid temperature is reset to T0 = 1 every
``rescale_interval`` collisions per particle; that is a global velocity scale, which leaves
the hard-sphere event order unchanged, so the queue is not rebuilt. ``lnT_cooled`` adds the
accumulated log of the rescale factors to ln T, so that -d lnT_cooled/ds is the cooling
rate zeta* (Eqs. 2.24a-2.25) in both modes.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from granlmp._version import __version__
from granlmp.edmd import _core
from granlmp.initial import initial_configuration
from granlmp.io import atomic_write_bytes, checkpoint_path
from granlmp.progress import progress_bar
from granlmp.scene import Scene
from granlmp.theory import enskog_frequency
from granlmp.trajectory import Trajectory

CollapseError = _core.CollapseError

#: Events per call into the C++ loop (Ctrl-C is seen between calls).
CHUNK_EVENTS = 1_000_000
#: Test hook, called after every chunk with the runner (may raise KeyboardInterrupt).
_chunk_hook: Callable[[Any], None] | None = None

CHECKPOINT_VERSION = 1


def mean_free_time(scene: Scene) -> float:
    """Mean free time at T0 = 1: 1/omega_E (the unit of ``tc_model``)."""
    return 1.0 / enskog_frequency(scene.dim, scene.packing_fraction)


def tc_time(scene: Scene) -> float:
    """TC-model time (Luding & McNamara 1998): ``tc_model`` mean free times at T0."""
    return float(scene.edmd.tc_model) * mean_free_time(scene)


def build_system(scene: Scene, replica: int = 0, cell_factor: float = 1.0) -> _core.System:
    """The C++ system for a Scene: initial lattice and velocities from the seed and replica
    (numpy SeedSequence([seed, replica])), TC-model time from ``tc_model``."""
    rng = np.random.default_rng(np.random.SeedSequence([int(scene.seed), int(replica)]))
    nf, ni = scene.n_particles, scene.n_impurities
    pos, vel = initial_configuration(scene.dim, nf, ni, scene.box_length, scene.size_ratio,
                                     scene.mass_ratio, rng)
    species = np.zeros(nf + ni, dtype=np.int32)
    species[nf:] = 1
    a, a0, a00 = scene.alpha, scene.alpha0, scene.alpha00
    tc = tc_time(scene)
    return _core.System(
        scene.dim, scene.box_length, pos, vel, species, nf,
        [1.0, float(scene.mass_ratio)], [1.0, float(scene.size_ratio)],
        [[a, a0], [a0, a00]], tc=tc, number_density=scene.number_density,
        cell_factor=cell_factor)


class _Runner:
    """State of one run between chunks (what a checkpoint holds)."""

    def __init__(self, scene: Scene, replica: int, checkpoint: Path | None,
                 final_checkpoint: bool = True):
        self.scene = scene
        self.replica = replica
        self.path = checkpoint
        self.final_checkpoint = final_checkpoint
        self.n_total = scene.n_total
        self.grid = np.asarray(scene.s_grid, dtype=float)
        m = len(self.grid)
        d = scene.dim
        if scene.tracers.kind == "self":
            self.tracers = np.arange(scene.n_tracers, dtype=np.int32)
        else:
            self.tracers = np.arange(scene.n_particles, scene.n_total, dtype=np.int32)
        nt = len(self.tracers)
        self.monitor_on = scene.records("transverse_ratio")
        self.checkpoint_interval = float(scene.edmd.checkpoint_interval)
        # Only what the Scene observes (Scene.records): tracer arrays for msd / vacf,
        # monitors for homogeneity.
        shapes = {"t": (m,), "T": (m,), "lnT_cooled": (m,), "collisions_per_particle": (m,),
                  "pos": (m, nt, d), "vel": (m, nt, d), "transverse_ratio": (m,),
                  "structure_factor_kmin": (m,)}
        self.out: dict[str, np.ndarray] = {k: np.zeros(shp) for k, shp in shapes.items()
                                           if scene.records(k)}
        self.prog: dict[str, Any] = {
            "phase": "melt", "k": 0, "s_eq_start": 0.0, "s0": 0.0, "coll0": 0,
            "accum0": 0.0, "melt_target": 0, "wall_s": 0.0, "cpu_s": 0.0,
            "last_ckpt_coll": 0,
        }
        self.system: _core.System | None = None

    # ----------------------------------------------------------------- checkpoint
    def _header(self) -> dict[str, Any]:
        return {"version": CHECKPOINT_VERSION, "scene_key": self.scene.key(),
                "replica": self.replica, "code_version": __version__,
                "prog": self.prog}

    def save(self) -> None:
        if self.path is None or self.system is None:
            return
        import io

        buf = io.BytesIO()
        state = np.frombuffer(self.system.get_state(), dtype=np.uint8)
        np.savez(buf, header=np.array(json.dumps(self._header())), state=state, **self.out)
        atomic_write_bytes(self.path, buf.getvalue())
        self.prog["last_ckpt_coll"] = int(self.system.collisions)

    def try_resume(self) -> bool:
        if self.path is None or not self.path.exists():
            return False
        try:
            with np.load(self.path, allow_pickle=False) as z:
                header = json.loads(str(z["header"]))
                state = z["state"].tobytes()
                out = {k: z[k] for k in self.out}
        except Exception as exc:  # noqa: BLE001 - any unreadable file is a user error
            raise ValueError(f"checkpoint {self.path} is not a readable EDMD checkpoint: {exc}"
                             ) from None
        if header.get("version") != CHECKPOINT_VERSION:
            raise ValueError(f"checkpoint {self.path}: unsupported version {header.get('version')}")
        if header.get("scene_key") != self.scene.key() or header.get("replica") != self.replica:
            raise ValueError(f"checkpoint {self.path} belongs to another scene or replica; "
                             "delete it or pass another path")
        for k, v in out.items():
            if v.shape != self.out[k].shape:
                raise ValueError(f"checkpoint {self.path}: array {k} has the wrong shape")
            self.out[k] = v.copy()
        self.prog.update(header["prog"])
        self.system = build_system(self.scene, self.replica)
        self.system.set_state(state)
        return True

    # ----------------------------------------------------------------------- run
    def _maybe_checkpoint(self) -> None:
        if self.path is None or self.checkpoint_interval <= 0 or self.system is None:
            return
        done = 2.0 * (int(self.system.collisions) - int(self.prog["last_ckpt_coll"])) / self.n_total
        if done >= self.checkpoint_interval:
            self.save()

    def _after_chunk(self) -> None:
        self._maybe_checkpoint()
        if _chunk_hook is not None:
            _chunk_hook(self)

    def run(self, progress: bool) -> Trajectory:
        sc = self.scene
        t_wall, t_cpu = time.perf_counter(), time.process_time()
        resumed = self.try_resume()
        if not resumed:
            self.system = build_system(sc, self.replica)
            self.prog["melt_target"] = int(round(
                float(sc.edmd.melt_collisions) * self.n_total / 2.0))
        sysm = self.system
        assert sysm is not None
        bar = progress_bar(len(self.grid), initial=int(self.prog["k"]),
                           desc=f"edmd replica {self.replica}", unit="sample",
                           enabled=progress)
        try:
            if self.prog["phase"] == "melt":
                sysm.set_elastic(True)
                sysm.set_rescale(0)
                while int(sysm.collisions) < self.prog["melt_target"]:
                    left = self.prog["melt_target"] - int(sysm.collisions)
                    sysm.advance_collisions(left, CHUNK_EVENTS)
                    self._after_chunk()
                sysm.set_elastic(False)
                sysm.rescale_temperature(1.0)
                every = 0
                if sc.cooling == "rescaled":
                    every = max(1, int(round(float(sc.edmd.rescale_interval)
                                             * self.n_total / 2.0)))
                sysm.set_rescale(every, 1.0)
                self.prog["s_eq_start"] = float(sysm.s)
                self.prog["phase"] = "equil"
            if self.prog["phase"] == "equil":
                target = self.prog["s_eq_start"] + float(sc.s_equilibrate)
                while not sysm.advance_to_s(target, CHUNK_EVENTS):
                    self._after_chunk()
                self.prog.update(phase="sample", s0=target, coll0=int(sysm.collisions),
                                 accum0=float(sysm.accum_log), k=0)
            if self.prog["phase"] == "sample":
                while self.prog["k"] < len(self.grid):
                    k = int(self.prog["k"])
                    target = self.prog["s0"] + self.grid[k]
                    while not sysm.advance_to_s(target, CHUNK_EVENTS):
                        self._after_chunk()
                    self._record(k)
                    self.prog["k"] = k + 1
                    if bar is not None:
                        bar.update(1)
                    self._after_chunk()
                self.prog["phase"] = "done"
        except KeyboardInterrupt:
            self._account(t_wall, t_cpu)
            self.save()
            raise
        except CollapseError as exc:
            s_now = float(sysm.s) - float(self.prog.get("s0") or self.prog["s_eq_start"])
            raise CollapseError(
                f"EDMD run stopped during {self.prog['phase']} (s = {s_now:.4g} from the start "
                f"of that phase, {int(sysm.collisions)} collisions): {exc}") from exc
        finally:
            if bar is not None:
                bar.close()
        self._account(t_wall, t_cpu)
        if self.path is not None and self.final_checkpoint:
            self.save()
        return self._trajectory()

    def _account(self, t_wall: float, t_cpu: float) -> None:
        self.prog["wall_s"] += time.perf_counter() - t_wall
        self.prog["cpu_s"] += time.process_time() - t_cpu

    def _record(self, k: int) -> None:
        sysm = self.system
        assert sysm is not None
        o = self.out
        T = sysm.temperature()
        if not (T > 0 and math.isfinite(T)):
            raise CollapseError(f"fluid temperature {T} at sample {k}")
        o["t"][k] = sysm.sample_time
        o["T"][k] = T
        o["lnT_cooled"][k] = math.log(T) + (float(sysm.accum_log) - self.prog["accum0"])
        o["collisions_per_particle"][k] = 2.0 * (int(sysm.collisions) - self.prog["coll0"]) \
            / self.n_total
        # one call writes the tracers and monitors of sample k in place (no temporaries)
        sysm.sample_into(k, self.tracers, o.get("pos"), o.get("vel"),
                         o.get("transverse_ratio"), o.get("structure_factor_kmin"))

    def _trajectory(self) -> Trajectory:
        sc, sysm, o = self.scene, self.system, self.out
        assert sysm is not None
        monitors = {}
        if self.monitor_on:
            monitors = {"transverse_ratio": o["transverse_ratio"],
                        "structure_factor_kmin": o["structure_factor_kmin"]}
        counters = {k: int(v) for k, v in sysm.counters().items()}
        memory = int(sysm.memory_bytes())
        # Conservation record of the final state: total momentum per particle (zero up to
        # round-off; rescaling would amplify any drift) and the simulated temperature.
        vel_all = np.asarray(sysm.velocities())
        masses = np.where(np.arange(self.n_total) < sc.n_particles, 1.0, sc.mass_ratio)
        momentum = (masses[:, None] * vel_all).sum(axis=0) / self.n_total
        meta = {
            "engine": "edmd", "code_version": __version__,
            "settings": sc.edmd.as_dict(), "tc_time": tc_time(sc),
            "cells_per_side": int(sysm.cells_per_side),
            "memory_bytes": memory,
            "bytes_per_particle": memory / self.n_total,
            "wall_s": float(self.prog["wall_s"]), "cpu_s": float(self.prog["cpu_s"]),
            "counters": counters,
            "n_total": self.n_total, "replica": self.replica,
            "rng": "numpy SeedSequence([seed, replica])",
            "impurity_temperature": float(sysm.species_temperature(1))
            if sc.n_impurities else None,
            "final_momentum_per_particle": [float(x) for x in momentum],
            "final_temperature": float(sysm.temperature()),
        }
        return Trajectory(scene=sc, engine="edmd", s=self.grid.copy(), t=o["t"], T=o["T"],
                          lnT_cooled=o["lnT_cooled"],
                          collisions_per_particle=o["collisions_per_particle"],
                          pos=o.get("pos"), vel=o.get("vel"), replica=self.replica,
                          monitors=monitors, meta=meta)


def run(scene: Scene, replica: int = 0, progress: bool = False,
        checkpoint: str | os.PathLike[str] | None = None,
        final_checkpoint: bool = True) -> Trajectory:
    """Simulate one replica of ``scene`` and return its :class:`Trajectory`.

    ``replica`` selects an independent random stream (initial lattice filling and
    velocities from SeedSequence([seed, replica])). With ``checkpoint``, the full state is
    written there every ``checkpoint_interval`` collisions per particle, on Ctrl-C and at
    the end; running again with the same path resumes bit-identically (or returns the
    finished result). ``final_checkpoint=False`` skips the one at the end, for a caller
    that writes the returned Trajectory at once (``granlmp run``: the same samples, and
    the checkpoint would be deleted right after); the periodic and Ctrl-C ones stay.
    Raises :class:`CollapseError` (a RuntimeError) when the dynamics collapses (collisions
    per unit s explode or nothing advances) and ``ValueError`` / ``TypeError`` for bad
    arguments.
    """
    if not isinstance(scene, Scene):
        raise TypeError(f"scene must be a granlmp.Scene, got {type(scene).__name__}")
    scene.validate(warn=False)
    if isinstance(replica, bool) or not isinstance(replica, (int, np.integer)):
        raise TypeError(f"replica must be an integer, got {replica!r}")
    if replica < 0:
        raise ValueError(f"replica must be >= 0, got {replica}")
    if not isinstance(progress, bool):
        raise TypeError(f"progress must be True or False, got {progress!r}")
    if not isinstance(final_checkpoint, bool):
        raise TypeError(f"final_checkpoint must be True or False, got {final_checkpoint!r}")
    path = checkpoint_path(checkpoint)
    return _Runner(scene, int(replica), path, final_checkpoint).run(progress)
