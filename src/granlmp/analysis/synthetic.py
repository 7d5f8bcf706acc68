"""Synthetic tracer trajectories with a known answer, for testing the analysis.

Each velocity component is an Ornstein-Uhlenbeck process in s with decay rate omega
and variance phi/2 (reduced units, so <v*^2> = d phi/2 as in Eq. 3.15). Position and
velocity are advanced together with the exact Gaussian transition of the OU process,
so C_vv*(s) = exp(-omega s) and D* = phi/(2 omega) hold exactly (Eqs. 4.2, 4.5).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from granlmp.scene import Scene
from granlmp.trajectory import Trajectory


def ornstein_uhlenbeck_trajectory(scene: Scene, omega: float, phi: float = 1.0,
                                  zeta: float = 0.0, seed: int = 0) -> Trajectory:
    """A Trajectory of ``scene.n_tracers`` independent OU tracers on the scene's s grid.

    The fluid temperature follows T(s) = exp(-zeta s) (Eq. 2.25) so that the
    analysis has to divide velocities by v(t) = sqrt(2T) to recover v*.
    """
    if omega <= 0 or phi <= 0:
        raise ValueError("omega and phi must be positive")
    rng = np.random.default_rng(seed)
    m, n, d = scene.n_samples, scene.n_tracers, scene.dim
    h = scene.sample_interval
    var = phi / 2.0
    e1, e2 = np.exp(-omega * h), np.exp(-2 * omega * h)
    cvv = var * (1 - e2)
    cxx = var / omega**2 * (2 * omega * h - 3 + 4 * e1 - e2)
    cxv = var / omega * (1 - e1) ** 2
    chol = np.linalg.cholesky(np.array([[cxx, cxv], [cxv, cvv]]))
    q = np.zeros((m, n, d))
    v = np.zeros((m, n, d))
    v[0] = rng.normal(0.0, np.sqrt(var), size=(n, d))
    for k in range(1, m):
        z = rng.normal(size=(2, n, d))
        nx = chol[0, 0] * z[0]
        nv = chol[1, 0] * z[0] + chol[1, 1] * z[1]
        q[k] = q[k - 1] + v[k - 1] * (1 - e1) / omega + nx
        v[k] = v[k - 1] * e1 + nv
    s = np.arange(m) * h
    T = np.exp(-zeta * s)
    return Trajectory(
        scene=scene, engine="synthetic-ou", s=s, t=s, T=T, lnT_cooled=np.log(T),
        collisions_per_particle=s, pos=q * scene.mean_free_path_unit,
        vel=v * np.sqrt(2 * T)[:, None, None], replica=seed,
        meta={"omega": omega, "phi": phi, "D_exact": phi / (2 * omega)})


def ou_mixture_trajectory(scene: Scene, rates: Sequence[float], variances: Sequence[float],
                          zeta: float = 0.0, seed: int = 0) -> Trajectory:
    """Tracers whose velocity components are sums of independent OU processes.

    Component k decays at ``rates[k]`` with variance ``variances[k]`` (reduced units), so
    C_vv*(s) is the normalised sum of exp(-rates[k] s) and D*(s) approaches its plateau as
    the slowest components allow: weights ~ rate^(3/2) on a log-spaced set of rates give a
    C_vv* ~ s^(-3/2) tail and a D*(s) ~ D* - c s^(-1/2) approach, the shape of the
    long-time tail. Exact Gaussian transitions per component, as in
    :func:`ornstein_uhlenbeck_trajectory`; :func:`ou_mixture_msd` is the exact MSD*(s).
    """
    rates, variances = np.asarray(rates, float), np.asarray(variances, float)
    if rates.shape != variances.shape or rates.ndim != 1 or rates.size == 0:
        raise ValueError("rates and variances must be equal-length 1-d sequences")
    if np.any(rates <= 0) or np.any(variances <= 0):
        raise ValueError("rates and variances must be positive")
    rng = np.random.default_rng(seed)
    m, n, d, h = scene.n_samples, scene.n_tracers, scene.dim, scene.sample_interval
    q = np.zeros((m, n, d))
    v = np.zeros((m, n, d))
    for omega, var in zip(rates, variances, strict=True):
        e1, e2 = np.exp(-omega * h), np.exp(-2 * omega * h)
        cov = np.array([[var / omega**2 * (2 * omega * h - 3 + 4 * e1 - e2),
                         var / omega * (1 - e1) ** 2],
                        [var / omega * (1 - e1) ** 2, var * (1 - e2)]])
        chol = np.linalg.cholesky(cov)
        qk, vk = np.zeros((n, d)), rng.normal(0.0, np.sqrt(var), size=(n, d))
        v[0] += vk
        for k in range(1, m):
            z = rng.normal(size=(2, n, d))
            qk = qk + vk * (1 - e1) / omega + chol[0, 0] * z[0]
            vk = vk * e1 + chol[1, 0] * z[0] + chol[1, 1] * z[1]
            q[k] += qk
            v[k] += vk
    s = np.arange(m) * h
    T = np.exp(-zeta * s)
    return Trajectory(
        scene=scene, engine="synthetic-ou-mixture", s=s, t=s, T=T, lnT_cooled=np.log(T),
        collisions_per_particle=s, pos=q * scene.mean_free_path_unit,
        vel=v * np.sqrt(2 * T)[:, None, None], replica=seed,
        meta={"rates": rates.tolist(), "variances": variances.tolist(),
              "D_exact": float((variances / rates).sum())})


def ou_mixture_msd(s: np.ndarray, rates: Sequence[float], variances: Sequence[float],
                   dim: int) -> np.ndarray:
    """Exact MSD*(s) of :func:`ou_mixture_trajectory`:
    sum_k 2 d var_k (rate_k s - 1 + exp(-rate_k s))/rate_k^2."""
    s = np.asarray(s, float)[:, None]
    r, var = np.asarray(rates, float)[None, :], np.asarray(variances, float)[None, :]
    return (2 * dim * var * (r * s - 1 + np.exp(-r * s)) / r**2).sum(1)
