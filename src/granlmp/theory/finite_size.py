"""How the periodic box shapes D*: mode coupling to the box's transverse velocity modes.

A tagged particle is carried by the fluid's transverse (shear) velocity modes. In linearised
fluctuating hydrodynamics each mode u_k of the box (k = 2 pi n / L, n integer, n != 0)
relaxes at the rate Gamma(k) = nu (k^2 - k_perp^2) + D k^2 (nu = eta/(m n) the kinematic
shear viscosity, D the tagged particle's diffusion coefficient, which decorrelates it from
the mode) and carries an equal-time amplitude (T/(m n V)) A(k). For elastic particles
A = 1 and k_perp = 0.  In the homogeneous cooling state, in the stationary (rescaled)
representation, the scaled transverse modes are driven by the cooling (the rate crosses
zero at k_perp = sqrt(rho zeta/(2 eta)), the shear-instability wavenumber of
:mod:`granlmp.theory.instability`) and their amplitude is enhanced to
A = k^2/(k^2 - k_perp^2) (van Noije, Ernst, Brito & Orza, PRL 79, 411 (1997)). The
mode-coupling part of the velocity autocorrelation function, per Cartesian component, is

    C_box(t) = (T/(m n)) (1/V) sum_{k != 0} (1 - k_x^2/k^2) A(k) exp(-Gamma(k) t),

so the long-time D gets (T/(m n)) (1/V) sum w A/Gamma, with w = (d-1)/d on every shell
of the cubic lattice.  Its large-k part is the box-independent continuum; what depends on
L is the difference between the lattice sum and its integral. For elastic spheres (d = 3)

    (1/V) sum_{k != 0} 1/k^2 - int d^3k/(2 pi)^3 1/k^2 = -xi/(4 pi L),  xi = 2.837297,

which gives the Yeh-Hummer correction D_inf - D_L = xi T/(6 pi (eta + rho D) L) (Yeh &
Hummer, J. Phys. Chem. B 108, 15873 (2004), who write eta for eta + rho D: the tracer's
own diffusion adds to the kinematic viscosity in the mode rate). A fit of D* over a finite
window [t_lo, t_hi] sees only the modes that have relaxed within it; the window enters
through the least-squares slope of the mode's MSD (:func:`window_weights`). In d = 2 the
integral of 1/k^2 diverges at small k: D grows as T ln(L)/(4 pi (eta + rho D)) without a
limit, and only differences between boxes are reported. The derivation, with the
rescaled-representation rates, is written out in docs/finite-size.md.

Units: sigma = m = 1, the temperature T = 1 of the rescaled state (D* is a ratio and does
not depend on it), time t, and D* = D/(l v) with l = 1/(n sigma^(d-1)), v = sqrt(2T/m)
(DBL Eq. 2.22); one unit of the collision number s is l/v in time.

Example
-------
>>> round(yeh_hummer_xi(), 6)
2.837297
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from scipy import special

from .contact import mean_free_length, number_density
from .instability import enskog_transport

__all__ = [
    "XI_CUBIC",
    "Hydro",
    "hydro",
    "ewald_inverse_square",
    "direct_inverse_square",
    "yeh_hummer_xi",
    "yeh_hummer_shift",
    "window_weights",
    "box_mode_sum",
    "box_term",
    "box_difference",
    "box_term_uncertainty",
    "shear_pole",
    "TRANSPORT_UNCERTAINTY",
    "default_window",
    "finite_size_term",
    "box_corrected",
]

#: Yeh & Hummer's constant for the simple cubic lattice (their Eq. 12).
XI_CUBIC = 2.837297

#: Relative one-sigma uncertainties assumed for the transport coefficients the box term
#: uses: Enskog shear viscosity (first Sonine; its second-Sonine correction is ~2% for
#: elastic spheres and grows with inelasticity), cooling rate (first Sonine vs the a2
#: correction, added per state in :func:`box_term_uncertainty`), and the tracer D when it
#: comes from theory rather than from the run (Enskog D* is 26% below the measured value at
#: n sigma^3 = 0.5, docs/finite-size.md).
TRANSPORT_UNCERTAINTY = {"eta": 0.05, "zeta": 0.02, "D": 0.25}


@dataclass(frozen=True)
class Hydro:
    """Transport coefficients of one state in time units (sigma = m = T = 1).

    ``eta`` shear viscosity, ``nu`` = eta/(m n), ``zeta`` cooling rate, ``D`` the tracer's
    diffusion coefficient, ``n`` number density; ``k_perp`` = sqrt(zeta/(2 nu)).
    """

    dim: int
    n: float
    eta: float
    zeta: float
    D: float

    @property
    def nu(self) -> float:
        return self.eta / self.n

    @property
    def k_perp(self) -> float:
        return math.sqrt(self.zeta / (2.0 * self.nu))

    @property
    def L_shear(self) -> float:
        return 2.0 * math.pi / self.k_perp if self.k_perp > 0 else math.inf

    @property
    def s_unit(self) -> float:
        """Time per unit of collision number s: l/v = 1/(n sqrt2) (DBL Eq. 2.22)."""
        return 1.0 / (self.n * math.sqrt(2.0))

    def to_star(self, D: float) -> float:
        """A diffusion coefficient in time units as D* = D/(l v) = D n/sqrt2."""
        return D * self.n / math.sqrt(2.0)


def hydro(dim: int, packing_fraction: float, alpha: float, D_star: float,
          eta_scale: float = 1.0, zeta_scale: float = 1.0) -> Hydro:
    """The :class:`Hydro` coefficients of a state, Garzo-Dufty Enskog eta and zeta.

    ``D_star`` is the tracer's D* (measured, or a kinetic-theory value); ``eta_scale`` and
    ``zeta_scale`` multiply the Enskog values (for the uncertainty propagation).

    >>> h = hydro(3, 0.1, 0.8, 0.14)
    >>> round(h.L_shear, 2)
    20.67
    """
    t = enskog_transport(dim, packing_fraction, alpha)
    d = dim
    n = number_density(d, packing_fraction)
    # Garzo-Dufty reduced units: eta0 = (d+2) Gamma(d/2)/(8 pi^((d-1)/2)) (m T)^(1/2),
    # nu0 = n T/eta0 (instability.py docstring)
    eta0 = (d + 2) * math.gamma(d / 2) / (8.0 * math.pi ** ((d - 1) / 2))
    eta = t["eta"] * eta0 * eta_scale
    zeta = t["zeta"] * n / eta0 * zeta_scale
    l_times_v = mean_free_length(d, packing_fraction) * math.sqrt(2.0)
    return Hydro(dim=d, n=n, eta=eta, zeta=zeta, D=D_star * l_times_v)


# ---------------------------------------------------------------- lattice sums
@functools.lru_cache(maxsize=8)
def _lattice(dim: int, M: int) -> tuple[np.ndarray, np.ndarray]:
    """Shells m = |n|^2 <= M^2 of Z^d (n != 0) and their multiplicities (cached)."""
    r = np.arange(-M, M + 1)
    m = (r**2)[:, None] + (r**2)[None, :]
    if dim == 3:
        m = m[:, :, None] + (r**2)[None, None, :]
    counts = np.bincount(m.ravel(), minlength=M * M + 1)[: M * M + 1]
    shells = np.nonzero(counts)[0]
    shells = shells[shells > 0]
    return shells.astype(float), counts[shells].astype(float)


def ewald_inverse_square(dim: int) -> float:
    """The regularised sum S_d = sum'_{n in Z^d} 1/|n|^2 (continuum subtracted).

    d = 3: S_3 = lim_{delta->0} [sum_{n!=0} exp(-delta n^2)/n^2 - 2 pi^(3/2)/delta^(1/2)]
    = -pi xi. d = 2: S_2 = lim [sum_{n!=0} exp(-delta n^2)/n^2 - pi ln(pi/delta)].
    Evaluated by Ewald's split at the Gaussian width 1/(4 pi) (Poisson summation of the
    heat kernel): S_3 = pi (sum' erfc(sqrt(pi) n)/n + sum' exp(-pi n^2)/(pi n^2) - 3) and
    S_2 = pi sum' E1(pi n^2) + sum' exp(-pi n^2)/n^2 - pi.
    """
    shells, counts = _lattice(dim, 6)
    r = np.sqrt(shells)
    if dim == 3:
        real = np.sum(counts * special.erfc(math.sqrt(math.pi) * r) / r)
        recip = np.sum(counts * np.exp(-math.pi * shells) / (math.pi * shells))
        return float(math.pi * (real + recip - 3.0))
    if dim == 2:
        real = np.sum(counts * special.exp1(math.pi * shells))
        recip = np.sum(counts * np.exp(-math.pi * shells) / shells)
        return float(math.pi * real + recip - math.pi)
    raise ValueError(f"dim must be 2 or 3, got {dim!r}")


def direct_inverse_square(dim: int, delta: float, M: int | None = None) -> float:
    """Brute-force Gaussian-regulated sum over every lattice vector (no Ewald, no shells):
    sum_{n!=0} exp(-delta n^2) (1 - n_x^2/n^2) d/(d-1) / n^2 minus its continuum, which
    tends to :func:`ewald_inverse_square` as delta -> 0 (the heat-kernel expansion puts
    the whole remaining error, +delta, in one term, subtracted here).
    The (1 - n_x^2/n^2) weight checks the transverse projector's lattice average."""
    if M is None:
        M = int(math.ceil(math.sqrt(40.0 / delta)))
    r = np.arange(-M, M + 1, dtype=float)
    grids = np.meshgrid(*([r] * dim), indexing="ij")
    m = sum(g**2 for g in grids)
    ok = m > 0
    w = (1.0 - grids[0][ok] ** 2 / m[ok]) * dim / (dim - 1)
    s = float(np.sum(w * np.exp(-delta * m[ok]) / m[ok]))
    if dim == 3:
        return s - 2.0 * math.pi**1.5 / math.sqrt(delta) - delta
    return s - math.pi * math.log(math.pi / delta) - delta


@functools.lru_cache(maxsize=1)
def yeh_hummer_xi() -> float:
    """xi = -S_3/pi from the Ewald sum (2.837297 for the simple cubic lattice; cached)."""
    return float(-ewald_inverse_square(3) / math.pi)


def yeh_hummer_shift(h: Hydro, L: float, with_tracer: bool = True) -> float:
    """D*_inf - D*_L = xi T/(6 pi eta_eff L) in D* units (d = 3, elastic, long window).

    eta_eff = eta + rho D (mode coupling, default) or eta (Yeh-Hummer as published).
    """
    if h.dim != 3:
        raise ValueError("yeh_hummer_shift: the 1/L law is for d = 3 (d = 2: box_difference)")
    eta_eff = h.eta + (h.n * h.D if with_tracer else 0.0)
    return h.to_star(yeh_hummer_xi() / (6.0 * math.pi * eta_eff * L))


# ------------------------------------------------------------------- box sums
def window_weights(rate: np.ndarray, window: tuple[float, float] | None,
                   ds: float) -> np.ndarray:
    """Fraction of a mode's long-time contribution that an MSD fit over ``window`` sees.

    The mode of decay rate Gamma adds A/Gamma [t - (1 - exp(-Gamma t))/Gamma] to MSD/(2d);
    the least-squares slope over the window's lags (spacing ``ds``, the time units of
    ``rate``) is A/Gamma (1 - s_k), s_k = -slope[exp(-Gamma t)]/Gamma, between 0 (the
    mode relaxed well inside the window) and 1 (frozen over it). ``window`` None: 1.
    """
    rate = np.asarray(rate, dtype=float)
    if window is None:
        return np.ones_like(rate)
    lo, hi = window
    t = np.arange(lo, hi + 0.5 * ds, ds)
    if t.size < 3:
        raise ValueError(f"window: [{lo:g}, {hi:g}] holds fewer than 3 lags of {ds:g}")
    tc = t - t.mean()
    e = np.exp(-np.outer(rate, t))
    slope = (e - e.mean(axis=1, keepdims=True)) @ tc / (tc @ tc)
    small = rate * (hi - lo) < 1e-6  # frozen mode: exp(-Gamma t) ~ 1 - Gamma t
    s = np.where(small, 1.0, -slope / np.where(small, 1.0, rate))
    return 1.0 - s


def _rates(h: Hydro, k2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A(k) and Gamma(k) of the transverse modes (see the module docstring)."""
    kp2 = h.k_perp**2
    return k2 / (k2 - kp2), h.nu * (k2 - kp2) + h.D * k2


def _remainder(h: Hydro, k2: np.ndarray, window: tuple[float, float] | None,
               ds: float) -> np.ndarray:
    """A (1 - s)/Gamma - 1/((nu + D) k^2): the mode's weight beyond the elastic 1/k^2."""
    amp, rate = _rates(h, k2)
    return amp * window_weights(rate, window, ds) / rate - 1.0 / ((h.nu + h.D) * k2)


def box_mode_sum(h: Hydro, L: float, window: tuple[float, float] | None = None,
                 ds: float = 0.1, M: int = 24) -> float:
    """(1/V) sum_{k != 0} w A (1 - s_k)/Gamma over the box's modes (time units, T/(m n)
    factored out), with its L-independent ultraviolet part removed: in d = 3 the elastic
    1/k^2 part is the continuum-subtracted Ewald sum -(d-1)/d xi/(4 pi L (nu + D)); in
    d = 2 it is (1/2)(S_2 + 2 pi ln L)/(4 pi^2 (nu + D)). ``window`` in time units."""
    d = h.dim
    if not L > 0:
        raise ValueError(f"L: must be > 0, got {L!r}")
    if L >= h.L_shear:
        raise ValueError(f"L: the box ({L:.4g}) must be below L_shear = {h.L_shear:.4g}; "
                         "beyond it the transverse mode grows and no stationary state exists")
    w = (d - 1) / d
    shells, counts = _lattice(d, M)
    k0 = 2.0 * math.pi / L
    lat = float(np.sum(counts * _remainder(h, shells * k0**2, window, ds))) / L**d
    K = k0 * M  # shells up to M^2 are complete; beyond, the continuum
    tail = _radial_integral(lambda k2: _remainder(h, k2, window, ds), d, K)
    if d == 3:
        reg = -yeh_hummer_xi() / (4.0 * math.pi * L)
    else:
        reg = (ewald_inverse_square(2) + 2.0 * math.pi * math.log(L)) / (4.0 * math.pi**2)
    return float(w * (reg / (h.nu + h.D) + lat + tail))


def _continuum_reference(h: Hydro, window: tuple[float, float] | None, ds: float) -> float:
    """The same sum for an infinite elastic-like box (A = 1, k_perp = 0), d = 3."""
    if window is None:
        return 0.0
    el = replace(h, zeta=0.0)
    return (2.0 / 3.0) * _radial_integral(lambda k2: _remainder(el, k2, window, ds), 3, 0.0)


_GL_X, _GL_W = np.polynomial.legendre.leggauss(160)


def _radial_integral(f: Any, d: int, K: float) -> float:
    """int_{|k| > K} d^dk/(2 pi)^d f(k^2), f vectorised and decaying at least as k^-4.

    Gauss-Legendre in u = 1/k on (0, 1/K) for the far tail and in k on (K, K + k_c)
    with k_c a few times the scale where the integrand turns over.
    """
    sd = 2.0 * math.pi ** (d / 2) / math.gamma(d / 2) / (2.0 * math.pi) ** d
    k_split = max(K, 0.0) + 4.0
    a, b = max(K, 0.0), k_split
    k = 0.5 * (b - a) * (_GL_X + 1.0) + a
    inner = 0.5 * (b - a) * np.sum(_GL_W * f(k * k) * k ** (d - 1))
    u = 0.5 * (1.0 / k_split) * (_GL_X + 1.0)  # k = 1/u, dk = du/u^2
    ku = 1.0 / u
    outer = 0.5 / k_split * np.sum(_GL_W * f(ku * ku) * ku ** (d - 1) / u**2)
    return float(sd * (inner + outer))


def box_term(h: Hydro, L: float, window: tuple[float, float] | None = None,
             ds: float = 0.1) -> float:
    """D*(L) - D*_ref, the box's share of D* (d = 3; D* units).

    The reference is an infinite box with the same coefficients and no cooling-driven
    enhancement (A = 1, k_perp = 0), fitted over the same window: for elastic spheres
    it is D* of the infinite system, and with ``window`` None the term is minus the
    Yeh-Hummer shift. In the cooling state no infinite box exists; the term then holds
    the elastic-like 1/L deficit plus the enhancement of the box's transverse modes,
    and diverges as L -> L_shear. ``window`` in units of s.
    """
    if h.dim != 3:
        raise ValueError("box_term: d = 2 has no infinite-box limit (use box_difference)")
    win = None if window is None else (window[0] * h.s_unit, window[1] * h.s_unit)
    dt = ds * h.s_unit
    val = box_mode_sum(h, L, win, dt) - _continuum_reference(h, win, dt)
    return float(h.to_star(val / h.n))


def box_difference(h: Hydro, L: float, L_ref: float,
                   window: tuple[float, float] | None = None, ds: float = 0.1) -> float:
    """D*(L) - D*(L_ref) between two boxes of one state (any d, any alpha; D* units)."""
    win = None if window is None else (window[0] * h.s_unit, window[1] * h.s_unit)
    dt = ds * h.s_unit
    diff = box_mode_sum(h, L, win, dt) - box_mode_sum(h, L_ref, win, dt)
    return float(h.to_star(diff / h.n))


def shear_pole(h: Hydro, L: float) -> float:
    """The leading divergence of the cooling-state box term as L -> L_shear (D* units):
    the 2d smallest wavevectors with A = 1/(1 - x^2) and Gamma -> D k_perp^2,

        Delta D*/D* = (T/m) / (pi^2 n D^2 L_shear (1 - x^2)) (d = 3),  x = L/L_shear,

    (T = m = 1) for a long window.
    """
    x = L / h.L_shear
    if h.dim != 3 or not 0 < x < 1:
        raise ValueError(f"shear_pole: needs d = 3 and 0 < L/L_shear < 1, got {x!r}")
    return h.to_star(1.0 / (math.pi**2 * h.n * h.D * h.L_shear * (1.0 - x * x)))


def box_term_uncertainty(dim: int, packing_fraction: float, alpha: float, D_star: float,
                         L: float, window: tuple[float, float] | None = None,
                         ds: float = 0.1, L_ref: float | None = None,
                         rel_D: float | None = None) -> tuple[float, float]:
    """The box term (:func:`box_term`, or :func:`box_difference` to ``L_ref``) and its
    one-sigma uncertainty from the transport coefficients it uses.

    Each coefficient is moved by its relative uncertainty (``TRANSPORT_UNCERTAINTY``; for
    zeta also |3 a2/16|, the first Sonine correction; ``rel_D`` overrides the D one, e.g.
    the run's statistical error when D* is measured) and the changes are added in
    quadrature. ``inf`` when a moved coefficient puts the box above L_shear. Memoized: a
    run's summary asks for the same term from the budget, the box correction and the
    tracer-limit fraction (seven mode sums, about 50 ms, each time).
    """
    win = None if window is None else (float(window[0]), float(window[1]))
    return _box_term_uncertainty(dim, packing_fraction, alpha, D_star, L, win, ds, L_ref,
                                 rel_D)


@functools.lru_cache(maxsize=128)
def _box_term_uncertainty(dim: int, packing_fraction: float, alpha: float, D_star: float,
                          L: float, window: tuple[float, float] | None, ds: float,
                          L_ref: float | None, rel_D: float | None) -> tuple[float, float]:
    from .hcs import a2

    def term(eta_s: float = 1.0, zeta_s: float = 1.0, d_s: float = 1.0) -> float:
        h = hydro(dim, packing_fraction, alpha, D_star * d_s, eta_s, zeta_s)
        if L_ref is None:
            return box_term(h, L, window, ds)
        return box_difference(h, L, L_ref, window, ds)

    base = term()
    u = TRANSPORT_UNCERTAINTY
    rz = math.hypot(u["zeta"], 3.0 * a2(alpha, dim) / 16.0) if alpha < 1.0 else 0.0
    rd = u["D"] if rel_D is None else rel_D
    var = 0.0
    for kw, rel in (("eta_s", u["eta"]), ("zeta_s", rz), ("d_s", rd)):
        if rel == 0.0:
            continue
        try:
            hi, lo = term(**{kw: 1.0 + rel}), term(**{kw: 1.0 - rel})
        except ValueError:  # a moved coefficient crosses L_shear
            return float(base), math.inf
        var += (0.5 * (hi - lo)) ** 2
    return float(base), math.sqrt(var)


# ------------------------------------------------------------- scene level
def default_window(scene: Any) -> tuple[float, float]:
    """The fit window DiffusionAnalysis uses by default: [5/omega1*, s_max/3] (units of s)."""
    from .hcs import omega1_star

    w1 = omega1_star(scene.dim, scene.packing_fraction, scene.alpha, scene.alpha0,
                     scene.mass_ratio, scene.size_ratio)
    hi = scene.s_max / 3.0
    lo = 5.0 / w1
    return (lo if lo <= 0.7 * hi else 0.5 * hi), hi


def _scene_D(scene: Any) -> float:
    from .hcs import D_star

    return D_star(scene.dim, scene.packing_fraction, scene.alpha, scene.alpha0,
                  scene.mass_ratio, scene.size_ratio)


def finite_size_term(scene: Any, D_star: float | None = None,
                     D_star_err: float | None = None,
                     fit_range: tuple[float, float] | None = None) -> tuple[float, float] | None:
    """Relative size of the box term on D* and its one-sigma uncertainty.

    (box_term/D*, uncertainty/D*) for the Scene's box, fitted over ``fit_range`` (default:
    the analysis' default window), with ``D_star`` the measured value if given (else the
    first-Sonine theory, with a 25% uncertainty). Negative: the box lowers D* (elastic and
    small cooling boxes); positive: the transverse-mode enhancement near L_shear wins.
    ``None`` where it is not assessed: d = 2 (no infinite-box limit; see
    :func:`box_difference`) and boxes at or beyond L_shear (no stationary state).
    Measured (docs/finite-size.md): the term is right at n sigma^3 = 0.5 (amplitude
    1.006 ± 0.049) but 1.45 ± 0.08 times too small for a dilute gas (packing 0.1, where
    k_min lambda >= 0.3); the uncertainty returned does not include that.

    >>> from granlmp.scene import Scene
    >>> sc = Scene.from_dict({"dim": 3, "n_particles": 1000, "reduced_density": 0.5,
    ...                       "alpha": 1.0}, warn=False)
    >>> rel, err = finite_size_term(sc, D_star=0.0873, D_star_err=0.0003,
    ...                             fit_range=(2.0, 20.0))
    >>> round(rel, 4), round(err, 4)
    (-0.0312, 0.0006)
    """
    if scene.dim != 3:
        return None
    D = _scene_D(scene) if D_star is None else float(D_star)
    if not (D > 0 and math.isfinite(D)):
        return None
    rel_D = TRANSPORT_UNCERTAINTY["D"] if D_star_err is None or D_star is None \
        else float(D_star_err) / D
    win = default_window(scene) if fit_range is None else tuple(fit_range)
    L = scene.box_length
    h = hydro(3, scene.packing_fraction, scene.alpha, D)
    if L >= h.L_shear:
        return None
    val, err = box_term_uncertainty(3, scene.packing_fraction, scene.alpha, D, L, win,
                                    scene.sample_interval, rel_D=rel_D)
    return float(val / D), float(err / D)


def box_corrected(scene: Any, D_star: float, D_star_err: float,
                  fit_range: tuple[float, float]) -> tuple[float, float] | None:
    """D* with the box term removed (elastic spheres, d = 3), and its error.

    D*_corrected = D*_L - box_term: the value an infinite box gives over the same fit
    window (for windows much longer than the box's slowest transverse relaxation this is
    the Yeh-Hummer correction). The error adds the statistical one and the term's
    uncertainty in quadrature. ``None`` for the cooling state (no infinite-box limit), in
    d = 2, and for impurities that are not mechanically equal is still computed (the
    mode coupling uses the impurity's own D*).
    """
    if scene.dim != 3 or scene.alpha != 1.0 or D_star is None or not D_star > 0:
        return None
    L = scene.box_length
    val, err = box_term_uncertainty(3, scene.packing_fraction, 1.0, D_star, L,
                                    tuple(fit_range), scene.sample_interval,
                                    rel_D=(D_star_err or 0.0) / D_star)
    return D_star - val, math.hypot(D_star_err or 0.0, err)
