"""Samples of a LAMMPS run, kept as lists until they become a (partial) Trajectory."""

from __future__ import annotations

from typing import Any

import numpy as np

from granlmp.scene import Scene
from granlmp.trajectory import Trajectory


class Sampler:
    """Collects samples and builds (partial) Trajectories."""

    KEYS = ("s", "t", "T", "lnT_cooled", "coll", "pos", "vel", "transverse_ratio",
            "structure_factor_kmin")
    TRACER_KEYS = ("pos", "vel")  # shape (samples, tracers, d); the others (samples,)
    MONITOR_KEYS = ("transverse_ratio", "structure_factor_kmin")

    @classmethod
    def keys_for(cls, scene: Scene) -> tuple[str, ...]:
        """The keys a run of ``scene`` records (Scene.records)."""
        return tuple(k for k in cls.KEYS if scene.records(k))

    def __init__(self, scene: Scene, replica: int):
        self.scene = scene
        self.replica = replica
        self.keys = self.keys_for(scene)
        self.rows: dict[str, list[Any]] = {k: [] for k in self.keys}

    def records(self, key: str) -> bool:
        return key in self.rows

    def add(self, **kw: Any) -> None:
        for k, v in kw.items():
            self.rows[k].append(v)

    @property
    def n(self) -> int:
        return len(self.rows["s"])

    def arrays(self) -> dict[str, np.ndarray]:
        d, nt = self.scene.dim, self.scene.n_tracers
        out = {k: np.asarray(self.rows[k], dtype=float) for k in self.keys
               if k not in self.TRACER_KEYS}
        for k in self.TRACER_KEYS:
            if k in self.rows:
                out[k] = np.asarray(self.rows[k], dtype=float).reshape(-1, nt, d)
        return out

    def load(self, arrays: dict[str, np.ndarray]) -> None:
        for k in self.keys:
            self.rows[k] = [np.array(a) if np.ndim(a) else float(a) for a in arrays[k]]

    def trajectory(self, meta: dict[str, Any]) -> Trajectory:
        a = self.arrays()
        mon = {k: a[k] for k in self.MONITOR_KEYS if k in a}
        return Trajectory(scene=self.scene, engine="lammps", s=a["s"], t=a["t"], T=a["T"],
                          lnT_cooled=a["lnT_cooled"], collisions_per_particle=a["coll"],
                          pos=a.get("pos"), vel=a.get("vel"), replica=self.replica,
                          monitors=mon,
                          meta=meta)
