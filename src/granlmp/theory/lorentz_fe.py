"""Finite-element solution of the Lorentz kinetic equation (DBL Eq. 4.22) on a speed grid.

Independent of the Sonine expansion and free of its asymptotic breakdown: for
alpha < 1 the exact X(c) has an exponential tail ~ exp(-2 nu c/zeta*) (the
cooling term grows like c^2 and the loss rate only like c), so X is not square
integrable with the Maxwellian weight and the Sonine sequence of
:mod:`granlmp.theory.sonine` is only asymptotic.  Here X(c) = c_hat F(c) with F
expanded in piecewise-linear hat functions on [0, c_max] (F(0) = F(c_max) = 0),
tested with the same hats (Galerkin in plain L^2).  Weak form (sigma_hat = e_z,
int dOmega -> Omega_d; only the fluid component w_z along sigma_hat matters):

    M_qp = nu0 Omega_d int dc B_p(c) int_{w_z > c_z} dw_z f1(w_z) (w_z - c_z)
           [ (c_hat . c'_hat) B_q(|c'|) - B_q(|c|) ]
         + (zeta*/2) Omega_d int c^d B_p B_q' dc,      c'_z = c_z - 2 h (c_z - w_z),

b_q = Omega_d int c^d B_q f0 dc and D* = -(1/d) Omega_d sum_p a_p int c^d B_p dc.
f1(w) = exp(-w^2)/sqrt(pi) is the one-component fluid Maxwellian.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.polynomial.legendre import leggauss

from ._names import packing_fraction_keyword, warn
from .hcs import solid_angle
from .sonine import reference_state

__all__ = ["D_fe", "CUTOFF_RTOL"]

#: Relative change of D* between two speed cut-offs below which D_fe accepts it.
CUTOFF_RTOL = 1e-4


def _fe_system(
    dim: int, phi: float, hh: float, nu0: float, zeta: float, n_el: int, c_max: float,
    n_mu: int, n_w: int, a2f: float = 0.0, a2i: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    nn = n_el - 1  # interior nodes 1..n_el-1 -> unknown index j-1
    dc = c_max / n_el
    xg, wg = leggauss(4)
    # speed quadrature points, element by element
    left = np.arange(n_el) * dc
    c = (left[:, None] + 0.5 * dc * (xg[None, :] + 1.0)).ravel()
    wc = np.tile(0.5 * dc * wg, n_el)
    el = np.repeat(np.arange(n_el), 4)
    # direction of c relative to sigma_hat: mu = cos(theta)
    if dim == 3:
        mu, wmu = leggauss(n_mu)
        wmu = 2.0 * math.pi * wmu  # azimuth
        jac_c = c**2
    else:
        k = np.arange(1, n_mu + 1)
        mu = np.cos((2 * k - 1) * math.pi / (2 * n_mu))
        wmu = np.full(n_mu, 2.0 * math.pi / n_mu)  # 2 * Gauss-Chebyshev (theta in (0, 2pi))
        jac_c = c
    xw, ww = leggauss(n_w)
    # broadcast (c, mu, w)
    C = c[:, None, None]
    MU = mu[None, :, None]
    cz = C * MU
    rho2 = C**2 * (1.0 - MU**2)
    # w_z >= c_z (approaching pairs) under a Gaussian: [max(c_z, -6), max(c_z, 0) + 6]
    # holds all but e^-36 of it; from c_z itself the range is hundreds wide for a light
    # impurity (c ~ sqrt(phi) >> 1) and n_w points would not resolve the Gaussian.
    lower = np.maximum(cz, -6.0)
    upper = np.maximum(cz, 0.0) + 6.0
    half = 0.5 * (upper - lower)
    wz = lower + half * (xw[None, None, :] + 1.0)
    fw = np.exp(-(wz**2)) / math.sqrt(math.pi) * (wz - cz) * half * ww[None, None, :]
    if a2f != 0.0:
        # marginal of the a2-corrected fluid distribution: 1 + a2 L_2^(-1/2)(w_z^2)
        fw = fw * (1.0 + a2f * (0.5 * wz**4 - 1.5 * wz**2 + 0.375))
    W = fw * (wc * jac_c)[:, None, None] * wmu[None, :, None] * nu0 * solid_angle(dim)
    cpz = cz - 2.0 * hh * (cz - wz)
    cp = np.sqrt(rho2 + cpz**2)
    cosang = (rho2 + cz * cpz) / np.maximum(C * cp, 1e-300)
    # hats at c (trial B_p and loss test B_q): element el has nodes el, el+1
    t = ((c - left[el]) / dc)[:, None, None]
    M = _collision_matrix(W, cosang, t, el[:, None, None], cp / dc, n_el)
    # cooling term (zeta/2) Omega_d int c^d B_p B_q' dc and source / moment vectors
    w1 = wc * c**dim * solid_angle(dim)
    tt = (c - left[el]) / dc
    x = c**2 / phi
    f0 = np.exp(-x) / (math.pi * phi) ** (dim / 2)
    if a2i != 0.0:
        f0 = f0 * (1.0 + a2i * (0.5 * x**2 - 0.5 * (dim + 2) * x + dim * (dim + 2) / 8.0))
    b = np.zeros(nn)
    mom = np.zeros(nn)
    for pn, bp in ((el, 1.0 - tt), (el + 1, tt)):
        okp = (pn >= 1) & (pn <= nn)
        b += np.bincount(pn[okp] - 1, weights=(w1 * bp * f0)[okp], minlength=nn)
        mom += np.bincount(pn[okp] - 1, weights=(w1 * bp)[okp], minlength=nn)
        for qn, dq in ((el, -1.0 / dc), (el + 1, 1.0 / dc)):
            ok = okp & (qn >= 1) & (qn <= nn)
            idx = (qn[ok] - 1) * nn + (pn[ok] - 1)
            M.ravel()[:] += np.bincount(
                idx, weights=(0.5 * zeta * w1 * bp * dq)[ok], minlength=nn * nn
            )
    return M, b, mom


def _collision_matrix(W: np.ndarray, cosang: np.ndarray, t: np.ndarray, el: np.ndarray,
                      cp_dc: np.ndarray, n_el: int) -> np.ndarray:
    """The collision part of M_qp on the interior nodes 1..n_el-1: gain at c' (hats of
    cp_dc = |c'|/dc), loss at c (element ``el``, local coordinate ``t``), weights ``W``."""
    nn = n_el - 1
    side = n_el + 1  # nodes 0..n_el; a c' beyond the grid lands on the dropped node n_el
    jp = np.floor(cp_dc).astype(np.int64)
    tp = cp_dc - jp
    gain = (np.minimum(jp, n_el), 1.0 - tp), (np.minimum(jp + 1, n_el), tp)
    loss = (el, 1.0 - t), (el + 1, t)
    # the loss hats depend on c alone: its weights summed over the directions and w first
    ws = -W.sum(axis=(1, 2))
    M = np.zeros((side, side))
    # one bincount per (test, trial) pair of hats; the boundary nodes' rows and columns
    # are dropped after
    for pn, bp in loss:
        wbc = W * bp * cosang
        for qn, bq in gain:
            M += np.bincount((qn * side + pn).ravel(), weights=(wbc * bq).ravel(),
                             minlength=side * side).reshape(side, side)
        for qn, bq in loss:
            M += np.bincount((qn * side + pn).ravel(), weights=(ws * (bp * bq).ravel()),
                             minlength=side * side).reshape(side, side)
    return np.ascontiguousarray(M[1:nn + 1, 1:nn + 1])


@packing_fraction_keyword
def D_fe(
    dim: int,
    eta: float,
    alpha: float,
    alpha0: float | None = None,
    mass_ratio: float = 1.0,
    size_ratio: float = 1.0,
    n_el: int = 120,
    c_max: float | None = None,
    n_mu: int = 24,
    n_w: int = 40,
    a2_correction: bool = False,
) -> float:
    """D* from the finite-element solution of Eq. (4.22).

    Maxwellian fluid and source by default; ``a2_correction`` as in
    :func:`granlmp.theory.sonine.D_sonine`.  Discretisation error O(dc^2)
    (dc = c_max/n_el) is removed by Richardson extrapolation of two grids,
    D = (4 D(n_el) - D(n_el/2))/3; the result is converged to ~1e-6 relative
    (checked against n_el, n_mu, n_w, c_max doubling).  ~0.2 s.

    With the default ``c_max`` (7 widths sqrt(phi) of the impurity Maxwellian) the cut-off
    is checked: the solve is repeated on 1.5 and, if needed, 2.25 times the range. When
    the last two still differ by more than ``CUTOFF_RTOL`` the solution's high-speed tail
    (the cooling term against a weak collisional relaxation, e.g. a heavy impurity much
    hotter than the fluid) carries D*; it may not exist, and NaN is returned with a
    RuntimeWarning rather than a cut-off dependent number.
    """
    phi, hh, nu0, zeta, a2f, a2i = reference_state(
        dim, eta, alpha, alpha0, mass_ratio, size_ratio, a2_correction
    )
    def solve(ne: int, cm: float) -> float:
        M, b, mom = _fe_system(dim, phi, hh, nu0, zeta, ne, cm, n_mu, n_w, a2f, a2i)
        a = np.linalg.solve(M, b)
        return float(-(mom @ a) / dim)

    def extrapolated(cm: float) -> float:
        return (4.0 * solve(n_el, cm) - solve(n_el // 2, cm)) / 3.0

    if c_max is not None:
        return extrapolated(c_max)
    # The impurity's Maxwellian has width sqrt(phi): a heavy impurity (phi << 1) on a
    # grid of width 7 would sit in the first element or two.
    cm = 7.0 * math.sqrt(phi)
    d = extrapolated(cm)
    for _ in range(2):
        cm *= 1.5
        d_wide = extrapolated(cm)
        if abs(d_wide - d) <= CUTOFF_RTOL * abs(d_wide):
            return d_wide
        d = d_wide
    warn(f"D_fe: Eq. 4.22 is not converged in the speed cut-off (D* {d:.4g} still "
         f"changes by more than {CUTOFF_RTOL:g} when the cut-off grows from "
         f"{cm / 1.5:.3g} to {cm:.3g}): its high-speed tail carries D*, which may "
         "not exist; returning NaN", RuntimeWarning)
    return math.nan
