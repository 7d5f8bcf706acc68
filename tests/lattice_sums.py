"""Brute-force lattice sums the finite-size tests check the theory against (a helper
module, not a test file)."""

from __future__ import annotations

import math

import numpy as np

from granlmp.theory.finite_size import window_weights


def direct_difference(h, dim: int, L1: float, L2: float, win_s, ds_s: float,
                      eps: float) -> float:
    """D*(L1) - D*(L2) from a brute-force sum over every wavevector of both periodic
    boxes (side L, dimension ``dim``) with the fit window's weights and a Gaussian
    regulator exp(-eps k^2); the continuum parts cancel between the boxes."""
    win = (win_s[0] * h.s_unit, win_s[1] * h.s_unit)
    tot = []
    for L in (L1, L2):
        k0 = 2 * math.pi / L
        M = int(math.ceil(math.sqrt(36.0 / eps) / k0))
        r = np.arange(-M, M + 1, dtype=float)
        axes = np.meshgrid(*([r] * dim), indexing="ij")
        m = sum(a**2 for a in axes)
        ok = m > 0
        k2 = m[ok] * k0**2
        kp2 = h.k_perp**2
        u, inv = np.unique(k2, return_inverse=True)
        wgt = window_weights(h.nu * (u - kp2) + h.D * u, win, ds_s * h.s_unit)[inv]
        F = (1 - axes[0][ok] ** 2 / m[ok]) * k2 / (k2 - kp2) * wgt / (
            h.nu * (k2 - kp2) + h.D * k2) * np.exp(-eps * k2)
        tot.append(F.sum() / L**dim)
    return h.to_star((tot[0] - tot[1]) / h.n)
