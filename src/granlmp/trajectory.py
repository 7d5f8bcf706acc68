"""The engine-neutral trajectory: what every engine returns and the analysis reads.

Per sample k (taken on the Scene's s grid after equilibration):

* ``s[k]``      collision number from the integral of v(t)/l dt (Eqs. 2.22-2.23),
                with v(t) = sqrt(2 T(t)/m) the fluid thermal speed and l = 1/(n sigma^(d-1));
                s = 0 at the end of equilibration;
* ``t[k]``      time of the simulated system (reduced units, sigma = m = T0 = 1);
* ``T[k]``      fluid kinetic temperature of the simulated velocities (Eq. 2.17);
* ``lnT_cooled[k]`` ln of the temperature the *freely cooling* system would have:
                ln T itself in ``free`` cooling, ln T plus the accumulated log of the
                rescale factors in ``rescaled`` cooling, so that the cooling rate
                zeta* = -d lnT_cooled/ds (Eq. 2.25) is read the same way for both modes;
* ``collisions_per_particle[k]`` measured collisions per particle since s = 0
                (each binary collision counts for both partners, divided by N total);
* ``pos[k]``    unwrapped tracer positions, shape (n_tracers, d), units of sigma
                (None when the Scene's observables leave out "msd");
* ``vel[k]``    tracer velocities, shape (n_tracers, d), same units as ``T``
                (None when they leave out "vacf");
* ``monitors``  optional per-sample homogeneity measures (name -> array of shape (M,)).

A trajectory kept *without its samples* (``pos`` and ``vel`` None) carries ``curves``
instead: the tracer-averaged MSD*, <v*(s).v*(0)> and <v*^2> of the replica
(:class:`TracerCurves`, made by :func:`granlmp.analysis.curves.without_samples`), which is
all the analysis reads of a replica when replicas are its blocks. ``granlmp run`` keeps
replicas that way unless asked for the samples (docs/analysis.md, "Results on disk").

The reduced variables of the paper follow without knowing the engine:
q* = q/l and v* = v/v(t) = v/sqrt(2T) (Eq. 2.26).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from granlmp.io import atomic_write, json_default
from granlmp.scene import Scene

FORMAT_VERSION = 1


@dataclass(frozen=True)
class TracerCurves:
    """One replica's tracer averages over every time origin, at lags 0, ds, ... (M of them).

    ``msd``: MSD*(lag), the mean over tracers of |q*(s + lag) - q*(s)|^2 (None without
    "msd"); ``acf``: the mean over tracers of v*(s + lag).v*(s) and ``v2`` the mean of
    |v*|^2 over tracers and samples (None without "vacf"); ``n_tracers`` the tracers
    averaged over.
    """

    n_tracers: int
    msd: np.ndarray | None
    acf: np.ndarray | None
    v2: float | None

    @property
    def n_lags(self) -> int:
        return int((self.msd if self.msd is not None else self.acf).shape[0])


@dataclass
class Trajectory:
    """Samples of one replica of one Scene, from either engine."""

    scene: Scene
    engine: str
    s: np.ndarray
    t: np.ndarray
    T: np.ndarray
    lnT_cooled: np.ndarray
    collisions_per_particle: np.ndarray
    pos: np.ndarray | None
    vel: np.ndarray | None
    replica: int = 0
    monitors: dict[str, np.ndarray] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)
    #: the tracer averages kept instead of ``pos`` and ``vel`` (None when they are kept)
    curves: TracerCurves | None = None

    def __post_init__(self) -> None:
        self.s = np.asarray(self.s, dtype=float)
        m = self.s.shape[0]
        for name in ("t", "T", "lnT_cooled", "collisions_per_particle"):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.shape != (m,):
                raise ValueError(f"Trajectory.{name} must have shape ({m},), got {arr.shape}")
            setattr(self, name, arr)
        if self.pos is None and self.vel is None:
            if self.curves is None:
                raise ValueError("Trajectory: needs tracer positions or velocities (or both), "
                                 "or the tracer curves kept instead of them")
        if self.curves is not None:
            self._check_curves(m)
        for name in ("pos", "vel"):
            if getattr(self, name) is None:
                continue
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.ndim != 3 or arr.shape[0] != m or arr.shape[2] != self.scene.dim:
                raise ValueError(
                    f"Trajectory.{name} must have shape ({m}, n_tracers, {self.scene.dim}), "
                    f"got {arr.shape}")
            setattr(self, name, arr)
        if self.pos is not None and self.vel is not None and self.pos.shape != self.vel.shape:
            raise ValueError("Trajectory.pos and .vel must have the same shape")
        self.monitors = {k: np.asarray(v, dtype=float) for k, v in self.monitors.items()}

    def _check_curves(self, m: int) -> None:
        c = self.curves
        if c is None or (c.msd is None and c.acf is None) or (c.acf is None) != (c.v2 is None):
            raise ValueError("Trajectory.curves: needs msd, acf with v2, or both")
        for name in ("msd", "acf"):
            arr = getattr(c, name)
            if arr is not None and np.shape(arr) != (m,):
                raise ValueError(f"Trajectory.curves.{name} must have shape ({m},), "
                                 f"got {np.shape(arr)}")

    # ------------------------------------------------------------------ views
    @property
    def n_samples(self) -> int:
        return int(self.s.shape[0])

    @property
    def has_samples(self) -> bool:
        """False for a replica kept as its tracer curves only (:class:`TracerCurves`)."""
        return self.pos is not None or self.vel is not None

    @property
    def n_tracers(self) -> int:
        if not self.has_samples:
            return int(self.curves.n_tracers)
        return int((self.pos if self.pos is not None else self.vel).shape[1])

    @property
    def complete(self) -> bool:
        """True when every sample of the Scene's s grid was taken."""
        return self.n_samples == self.scene.n_samples

    def reduced_positions(self) -> np.ndarray:
        """q* = q/l (Eq. 2.26), with l = 1/(n sigma^(d-1))."""
        if self.pos is None:
            raise ValueError("this trajectory has no positions (the Scene's observables "
                             "leave out 'msd', or it was kept without its samples: "
                             "granlmp run --keep-trajectories keeps them)")
        return self.pos / self.scene.mean_free_path_unit

    def reduced_velocities(self) -> np.ndarray:
        """v* = v/v(t), v(t) = sqrt(2T/m) the fluid thermal speed (Eq. 2.17)."""
        if self.vel is None:
            raise ValueError("this trajectory has no velocities (the Scene's observables "
                             "leave out 'vacf', or it was kept without its samples: "
                             "granlmp run --keep-trajectories keeps them)")
        return self.vel / np.sqrt(2.0 * self.T)[:, None, None]

    # -------------------------------------------------------------------- I/O
    def save(self, path: str | Path, compress: bool = False) -> None:
        """Write an .npz (exact, self-describing), atomically.

        The arrays are stored as they are (``np.savez``): float64 tracer samples compress
        by about 3% with zlib at several times the engine's CPU (docs/performance.md), so
        ``compress`` (``np.savez_compressed``) is only for archiving. :meth:`load` reads
        both.

        >>> tr.save("trajectory_edmd_r0.npz")  # doctest: +SKIP
        """
        arrays = {
            "s": self.s, "t": self.t, "T": self.T, "lnT_cooled": self.lnT_cooled,
            "collisions_per_particle": self.collisions_per_particle,
        }
        for name in ("pos", "vel"):
            if getattr(self, name) is not None:
                arrays[name] = getattr(self, name)
        for k, v in self.monitors.items():
            arrays[f"monitor__{k}"] = v
        header = {
            "format_version": FORMAT_VERSION, "engine": self.engine, "replica": self.replica,
            "scene": self.scene.to_dict(), "meta": self.meta,
        }
        if self.curves is not None:
            c = self.curves
            header["curves"] = {"n_tracers": c.n_tracers, "v2": c.v2}
            for name in ("msd", "acf"):
                if getattr(c, name) is not None:
                    arrays[f"curve__{name}"] = getattr(c, name)
        savez = np.savez_compressed if compress else np.savez

        def _w(tmp: str) -> None:
            with open(tmp, "wb") as fh:
                savez(fh, header=np.array(json.dumps(header, default=json_default)), **arrays)

        atomic_write(Path(path), _w)

    @classmethod
    def load(cls, path: str | Path) -> Trajectory:
        """Read a file written by :meth:`save`, compressed or not.

        >>> tr = Trajectory.load("runs/demo/trajectory_edmd_r0.npz")  # doctest: +SKIP
        """
        with np.load(Path(path), allow_pickle=False) as z:
            header = json.loads(str(z["header"]))
            if header.get("format_version") != FORMAT_VERSION:
                raise ValueError(f"{path}: unsupported trajectory format "
                                 f"{header.get('format_version')}")
            monitors = {k[len("monitor__"):]: z[k] for k in z.files if k.startswith("monitor__")}
            curves = None
            if "curves" in header:
                ch = header["curves"]
                curves = TracerCurves(
                    n_tracers=int(ch["n_tracers"]), v2=ch["v2"],
                    msd=z["curve__msd"] if "curve__msd" in z.files else None,
                    acf=z["curve__acf"] if "curve__acf" in z.files else None)
            return cls(
                scene=Scene.from_dict(header["scene"], warn=False), engine=header["engine"],
                s=z["s"], t=z["t"], T=z["T"], lnT_cooled=z["lnT_cooled"],
                collisions_per_particle=z["collisions_per_particle"],
                pos=z["pos"] if "pos" in z.files else None,
                vel=z["vel"] if "vel" in z.files else None,
                replica=int(header.get("replica", 0)), monitors=monitors, meta=header["meta"],
                curves=curves)

    def write_lammps_dump(self, path: str | Path) -> None:
        """Write the tracers as a LAMMPS text dump (id type xu yu zu vx vy vz; the columns
        of what was not sampled are left out).

        MDAnalysis reads it with ``mda.Universe(path, format="LAMMPSDUMP",
        lammps_coordinate_convention="unwrapped", dt=scene.sample_interval)``: the TIMESTEP
        field is the sample index, so with that ``dt`` the frame time is s. In 2D,
        zu = vz = 0.
        """
        if not self.has_samples:
            raise ValueError("write_lammps_dump: this trajectory was kept without its samples")
        L = self.scene.box_length
        d = self.scene.dim
        n = self.n_tracers
        ids = np.arange(1, n + 1)
        typ = 1 if self.scene.tracers.kind == "self" else 2

        columns = " ".join((["xu yu zu"] if self.pos is not None else [])
                           + (["vx vy vz"] if self.vel is not None else []))

        def _w(tmp: str) -> None:
            with open(tmp, "w") as fh:
                for k in range(self.n_samples):
                    fh.write(f"ITEM: TIMESTEP\n{k}\nITEM: NUMBER OF ATOMS\n{n}\n")
                    fh.write("ITEM: BOX BOUNDS pp pp pp\n")
                    zhi = L if d == 3 else 0.5
                    zlo = 0.0 if d == 3 else -0.5
                    fh.write(f"0 {L:.16g}\n0 {L:.16g}\n{zlo:.16g} {zhi:.16g}\n")
                    fh.write(f"ITEM: ATOMS id type {columns}\n")
                    cols = [ids, np.full(n, typ)]
                    for arr in (self.pos, self.vel):
                        if arr is not None:
                            a3 = np.zeros((n, 3))
                            a3[:, :d] = arr[k]
                            cols.append(a3)
                    block = np.column_stack(cols)
                    np.savetxt(fh, block, fmt=["%d", "%d"] + ["%.12g"] * (block.shape[1] - 2))

        atomic_write(Path(path), _w)
