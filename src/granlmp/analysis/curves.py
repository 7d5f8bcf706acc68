"""A replica's tracer curves: the per-tracer transforms and their means over tracers.

Every block of :class:`~granlmp.analysis.DiffusionAnalysis` is a mean over tracer columns
of the origin-averaged MSD*(s) and <v*(s).v*(0)> of each tracer (:mod:`correlate`) and of
|v*|^2. When replicas are the blocks, a replica enters the analysis only through those
three means, so a replica can be kept as them (:class:`~granlmp.trajectory.TracerCurves`)
instead of its samples: the analysis of such trajectories is the analysis of the samples
bit for bit, since both go through :func:`tracer_curves`.

Example
-------
>>> from granlmp.analysis.synthetic import ornstein_uhlenbeck_trajectory
>>> from granlmp.scene import Scene
>>> sc = Scene.from_dict({"dim": 3, "n_particles": 50, "packing_fraction": 0.1,
...                       "alpha": 0.9, "s_max": 10.0, "sample_interval": 0.05})
>>> lean = without_samples(ornstein_uhlenbeck_trajectory(sc, omega=2.0, seed=1))
>>> lean.has_samples, lean.n_tracers, lean.curves.n_lags == sc.n_samples
(False, 50, True)
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from granlmp.analysis.correlate import autocorrelation, msd
from granlmp.trajectory import TracerCurves, Trajectory

__all__ = ["block_means", "per_tracer", "tracer_curves", "without_samples"]


def per_tracer(q: list[np.ndarray] | None, v: list[np.ndarray] | None,
               sl: slice = slice(None)) -> tuple[Any, Any, Any]:
    """Per-tracer MSD* (M, n), <v*(s).v*(0)> (M, n) and <v*^2> (n,) of reduced positions
    ``q`` and velocities ``v`` (lists of (M, n_k, d) arrays, tracers side by side; either
    None when not observed), over the samples ``sl``."""
    ms = np.concatenate([msd(x[sl]) for x in q], axis=1) if q is not None else None
    ac = np.concatenate([autocorrelation(x[sl]) for x in v], axis=1) \
        if v is not None else None
    v2 = np.concatenate([_square_norm(x[sl]).mean(0) for x in v]) \
        if v is not None else None
    return ms, ac, v2


def _square_norm(x: np.ndarray) -> np.ndarray:
    """sum_a x[..., a]^2 in the order of the components: bit for bit ``(x**2).sum(-1)``,
    without its (M, n, d) temporary and length-d reduction (5x faster for d = 3)."""
    s = x[..., 0] * x[..., 0]
    for a in range(1, x.shape[-1]):
        s += x[..., a] * x[..., a]
    return s


def block_means(ms: Any, ac: Any, v2: Any, cols: Any, lags: int) -> tuple:
    """One block, ``(MSD, <v*(s).v*(0)>, <v*^2>, lags, tracer-samples)``: the means over
    the tracer columns ``cols`` of :func:`per_tracer`'s arrays (None where those are)."""
    n = (ms if ms is not None else ac)[:, cols].shape[1]
    return (ms[:, cols].mean(1) if ms is not None else None,
            ac[:, cols].mean(1) if ac is not None else None,
            float(v2[cols].mean()) if v2 is not None else None, lags, lags * n)


def tracer_curves(tr: Trajectory, m: int | None = None) -> TracerCurves:
    """The replica's tracer curves over its first ``m`` samples (default all): kept ones
    as they are (they cannot be cut: ``m`` must then be all), else computed from the
    samples the Scene observes."""
    m = tr.n_samples if m is None else int(m)
    if not tr.has_samples:
        if m != tr.n_samples:
            raise ValueError(f"tracer_curves: replica {tr.replica} was kept without its "
                             f"samples; its curves over {tr.n_samples} samples cannot be "
                             f"cut to {m}")
        return tr.curves
    obs = tr.scene.observables
    q = [tr.reduced_positions()[:m]] if "msd" in obs else None
    v = [tr.reduced_velocities()[:m]] if "vacf" in obs else None
    ms, ac, v2, _, _ = block_means(*per_tracer(q, v), slice(None), m)
    return TracerCurves(n_tracers=tr.n_tracers, msd=ms, acf=ac, v2=v2)


def without_samples(tr: Trajectory) -> Trajectory:
    """``tr`` with its tracer samples replaced by :func:`tracer_curves` (the time series,
    monitors and metadata kept): its tracer arrays 2 d n_tracers times smaller."""
    if not tr.has_samples:
        return tr
    return dataclasses.replace(tr, pos=None, vel=None, curves=tracer_curves(tr))
