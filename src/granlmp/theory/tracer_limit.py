"""From a box with many impurities to the tracer limit: the concentration correction.

The theory (DBL) is for one impurity in a pure fluid. A Scene with ``N0`` impurities among
``N`` fluid particles (x0 = N0/N) is a binary mixture, and a tagged impurity's D0* and
phi differ from the tracer limit in three ways:

* the bath cools at zeta_f* instead of zeta* (``granlmp.theory.mixture.cooling_shift``),
  which moves phi (Eq. 3.18) and the -zeta*/2 of omega1* (Eq. 4.6);
* the fluid's own density is lower by 1/(1 + x0 S^d) (S = sigma0/sigma) at the Scene's
  packing fraction, and the contact values are those of the actual composition;
* the tagged impurity also collides with the other impurities.

In the Maxwellian (first Sonine) approximation of the mixture's homogeneous cooling
state (Garzo & Dufty, Phys. Rev. E 60, 5706 (1999)) the tagged impurity's momentum relaxes
at the sum of its collision rates with each species, each of the form of Eq. (3.17b),

    nu_eff* = nu_0f* (1 + phi)^(1/2) + nu_00* (2 phi)^(1/2),
    nu_0f* = (4 h/d) sbar^(d-1) B_d chi_0f n_f,    h = (1 + alpha0)/(2 (1 + m0/m)),
    nu_00* = (4 h00/d) S^(d-1) B_d chi_00 n_0,     h00 = (1 + alpha00)/4,

(n_f, n_0 in units of the Scene's nominal density, B_d = pi^((d-1)/2)/Gamma(d/2)), and

    D0*(x0) = phi(x0) / (2 (nu_eff* - zeta_f*/2))                    (cf. Eq. 4.7),

with phi(x0) and zeta_f*(x0) from the mixture's HCS condition zeta_f = zeta_0. At x0 = 0
this is Eq. (4.7) exactly, and for a mechanically equal impurity it is Eq. (5.1) at every
x0 (the tagged particles are the fluid). The correction multiplies the measured values by

    D_factor = D0*(0)/D0*(x0),     phi_factor = phi(0)/phi(x0).

Its uncertainty (one sigma, relative) is a fraction f of the correction itself,
f = max(MODEL_FRACTION, |D0*_corrected/D0*_Eq.4.7 - 1|): the correction comes from the
same Maxwellian-Enskog description as Eq. (4.7), and where that misses the impurity's
measured D0* by a fraction, its response to the composition is trusted no better. The
Maxwellian mixture estimate gets the measured bath shifts to 2% of themselves, but the
measured concentration series (docs/error-budget.md, "The concentration correction")
give the model's response 0.54 +- 0.14 of the measured one for m0/m = 5, sigma0/sigma = 2,
alpha = 0.8 at packing 0.1, where Eq. (4.7) misses D0* by 41%, and 1.07 +- 0.17 and
1.12 +- 0.55 for sigma0/sigma = 1.5 and m0/m = 2, where it misses by 15% and 12%.

Example
-------
>>> c = tracer_correction(3, 0.1, 0.9, n_fluid=1000, n_impurities=100, mass_ratio=2.0)
>>> round(c.D_factor, 4), round(c.uncertainty, 5)
(1.0271, 0.00271)
>>> tracer_correction(3, 0.1, 0.9, 1000, 100).D_factor       # self-diffusion: none
1.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from granlmp.theory.contact import sphere_volume
from granlmp.theory.hcs import D_star, _b, is_self, phi_hcs
from granlmp.theory.mixture import _contact, cooling_shift

__all__ = ["MODEL_FRACTION", "MixtureImpurity", "TracerCorrection", "corrected",
           "mixture_impurity", "tracer_correction", "largest_count", "TracerLimit",
           "to_tracer_limit", "box_free_D"]

#: the smallest relative one-sigma uncertainty of the correction, as a fraction of
#: |factor - 1|
MODEL_FRACTION = 0.1


@dataclass(frozen=True)
class MixtureImpurity:
    """A tagged impurity in the Maxwellian HCS of the fluid + impurity mixture (reduced
    units of the Scene)."""

    #: first-Sonine D0* of a tagged impurity
    D: float
    #: temperature ratio phi = m T0/(m0 T)
    phi: float
    #: the fluid's cooling rate zeta_f*
    zeta: float
    #: the impurity's momentum relaxation rate nu_eff* (fluid and impurity collisions)
    nu: float
    #: the share of nu_eff* from impurity-impurity collisions
    impurity_share: float

    @property
    def omega1(self) -> float:
        """First cumulant of the tagged impurity's VACF, Eq. (4.6) with the mixture's
        rates: nu_eff* - zeta_f*/2 (D = phi/(2 omega1))."""
        return self.nu - self.zeta / 2.0

    @property
    def omega1_fluid_only(self) -> float:
        """:attr:`omega1` without the impurity-impurity collisions (nu_00* dropped)."""
        return self.nu * (1.0 - self.impurity_share) - self.zeta / 2.0


@dataclass(frozen=True)
class TracerCorrection:
    """The factors that take an impurity's measured D0* and phi to the tracer limit."""

    #: multiply the measured D0* by it
    D_factor: float
    #: multiply the measured phi by it
    phi_factor: float
    #: relative one-sigma uncertainty of the corrected D0* from the correction
    uncertainty: float
    #: ... of the corrected phi
    phi_uncertainty: float
    #: the bath's cooling shift zeta_f*/zeta* - 1 the impurities cause (Maxwellian)
    bath_shift: float
    #: the share of the impurity's momentum relaxation from impurity-impurity collisions
    impurity_share: float
    #: the uncertainty as a fraction of |D_factor - 1| (module docstring)
    fraction: float = MODEL_FRACTION

    def apply(self, value: float, err: float) -> tuple[float, float]:
        """(corrected D0*, its one-sigma error): :func:`corrected` by ``D_factor``."""
        return corrected(value, err, self.D_factor, self.uncertainty)

    def apply_phi(self, value: float, err: float) -> tuple[float, float]:
        """(corrected phi, its one-sigma error), as :meth:`apply`."""
        return corrected(value, err, self.phi_factor, self.phi_uncertainty)


def corrected(value: float, err: float, factor: float,
              uncertainty: float) -> tuple[float, float]:
    """``value`` x ``factor`` and its one-sigma error: ``err`` scaled with the value and
    the correction's relative ``uncertainty`` added in quadrature.

    >>> corrected(2.0, 0.5, 1.5, 0.0)
    (3.0, 0.75)
    """
    v = value * factor
    return v, math.hypot(err * factor, uncertainty * abs(v))


def mixture_impurity(dim: int, eta: float, alpha: float, n_fluid: int, n_impurities: int,
                     mass_ratio: float = 1.0, size_ratio: float = 1.0,
                     alpha0: float | None = None, alpha00: float | None = None
                     ) -> MixtureImpurity:
    """D0*, phi, zeta_f* and nu_eff* of a tagged impurity among ``n_impurities`` in
    ``n_fluid`` fluid particles at the Scene's packing fraction ``eta`` (module
    docstring). ``n_impurities = 0`` is the tracer limit (Eqs. 3.17, 3.18, 4.7).

    >>> from granlmp.theory import D_star
    >>> m = mixture_impurity(3, 0.1, 0.8, 1000, 0, 5.0, 2.0, 0.9)
    >>> abs(m.D / D_star(3, 0.1, 0.8, 0.9, 5.0, 2.0) - 1) < 1e-12
    True
    """
    from granlmp.theory.hcs import zeta_star

    a0 = alpha if alpha0 is None else alpha0
    a00 = a0 if alpha00 is None else alpha00
    M, S = float(mass_ratio), float(size_ratio)
    if n_impurities == 0:
        phi = phi_hcs(dim, eta, alpha, a0, M, S)
        zeta = zeta_star(dim, eta, alpha)
        x0 = 0.0
    else:
        est = cooling_shift(dim, eta, alpha, n_fluid, n_impurities, M, S, a0, a00)
        phi, zeta, x0 = est.phi, est.zeta_fluid, n_impurities / n_fluid
    dil = 1.0 / (1.0 + x0 * S**dim)
    nf, n0 = dil, x0 * dil
    # the composition's xi2 (3D) or xi1 (2D), as in cooling_shift
    xi = (math.pi / 6 if dim == 3 else math.pi / 4) * (eta / sphere_volume(dim)) \
        * (nf + n0 * S ** (dim - 1))
    chi_f0 = _contact(dim, eta, xi, S / (1.0 + S))
    chi_00 = _contact(dim, eta, xi, S / 2.0)
    h0f = (1.0 + a0) / (2.0 * (1.0 + M))
    sbar = 0.5 * (1.0 + S)
    nu_f = 4.0 * h0f / dim * sbar ** (dim - 1) * _b(dim) * chi_f0 * nf * math.sqrt(1.0 + phi)
    nu_0 = (1.0 + a00) / dim * S ** (dim - 1) * _b(dim) * chi_00 * n0 * math.sqrt(2.0 * phi)
    nu = nu_f + nu_0
    return MixtureImpurity(D=phi / (2.0 * (nu - zeta / 2.0)), phi=phi, zeta=zeta, nu=nu,
                           impurity_share=nu_0 / nu)


def tracer_correction(dim: int, eta: float, alpha: float, n_fluid: int, n_impurities: int,
                      mass_ratio: float = 1.0, size_ratio: float = 1.0,
                      alpha0: float | None = None, alpha00: float | None = None,
                      D_measured: float | None = None) -> TracerCorrection:
    """The correction of a tagged impurity's D0* and phi measured with ``n_impurities``
    among ``n_fluid`` to the tracer limit (factors 1 and uncertainty 0 for
    ``n_impurities = 0`` and for a mechanically equal impurity, alpha00 = alpha0 = alpha).
    ``D_measured``: the run's D0*, which sets the uncertainty's fraction (module
    docstring); without it the fraction is MODEL_FRACTION.
    """
    a0 = alpha if alpha0 is None else alpha0
    a00 = a0 if alpha00 is None else alpha00
    if n_fluid < 1 or n_impurities < 0:
        raise ValueError("n_fluid must be >= 1 and n_impurities >= 0")
    if n_impurities == 0 or (is_self(alpha, a0, mass_ratio, size_ratio) and a00 == a0):
        return TracerCorrection(1.0, 1.0, 0.0, 0.0, 0.0, 0.0)
    mix = mixture_impurity(dim, eta, alpha, n_fluid, n_impurities, mass_ratio, size_ratio,
                           a0, a00)
    d_tr = D_star(dim, eta, alpha, a0, mass_ratio, size_ratio)
    phi_tr = phi_hcs(dim, eta, alpha, a0, mass_ratio, size_ratio)
    zeta_pure = cooling_shift(dim, eta, alpha, n_fluid, 0).zeta_pure
    fd, fp = d_tr / mix.D, phi_tr / mix.phi
    shift = mix.zeta / zeta_pure - 1.0 if zeta_pure > 0 else 0.0
    f = MODEL_FRACTION
    if D_measured is not None and math.isfinite(D_measured) and D_measured > 0:
        f = max(f, abs(D_measured * fd / d_tr - 1.0))
    return TracerCorrection(D_factor=fd, phi_factor=fp, uncertainty=f * abs(fd - 1.0),
                            phi_uncertainty=f * abs(fp - 1.0), bath_shift=shift,
                            impurity_share=mix.impurity_share, fraction=f)


def box_free_D(scene: Any, D: float | None, D_err: float | None,
               fit_range: Any) -> float | None:
    """The measured D0* with the box term of :func:`granlmp.theory.finite_size.finite_size_term`
    removed, the value whose miss of Eq. (4.7) sets the correction's fraction f: a box
    near L_shear raises the measured D0* by its transverse modes (+5% to +7.5% for
    m0/m = 5, sigma0/sigma = 2 at packing 0.1, N = 281-700), which is no miss of the
    kinetic theory. ``D`` itself where the term is not assessed (d = 2, a box at or
    beyond L_shear, no window).

    >>> box_free_D(None, None, None, None) is None
    True
    """
    from granlmp.theory.finite_size import finite_size_term

    if D is None or not (math.isfinite(D) and D > 0) or scene is None or not fit_range:
        return D
    try:
        term = finite_size_term(scene, D_star=D, D_star_err=D_err,
                                fit_range=(float(fit_range[0]), float(fit_range[1])))
    except ValueError:  # a window too short for the mode sum
        return D
    if term is None or not math.isfinite(term[0]):
        return D
    return D * (1.0 - term[0])


def largest_count(dim: int, eta: float, alpha: float, n_fluid: int, limit: float,
                  mass_ratio: float = 1.0, size_ratio: float = 1.0,
                  alpha0: float | None = None, alpha00: float | None = None,
                  D_measured: float | None = None) -> int:
    """The largest impurity count (1 to n_fluid/10) whose correction's uncertainty is at
    most ``limit`` (relative), by bisection (the uncertainty grows with the count);
    ``D_measured`` as in :func:`tracer_correction` (e.g. a probe's D0*).

    >>> largest_count(3, 0.1, 0.9, 1000, 0.01/3, mass_ratio=2.0)
    100
    """
    def u(k: int) -> float:
        return tracer_correction(dim, eta, alpha, n_fluid, k, mass_ratio, size_ratio,
                                 alpha0, alpha00, D_measured).uncertainty

    hi = max(1, n_fluid // 10)
    if u(hi) <= limit:
        return hi
    lo = 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if u(mid) <= limit else (lo, mid)
    return lo


@dataclass(frozen=True)
class TracerLimit:
    """An impurity run's measured values taken to the tracer limit (the ``tracer_limit``
    record of results_<engine>.json); errors include the correction's uncertainty."""

    D_einstein: float | None
    D_einstein_err: float | None
    D_green_kubo: float | None
    D_green_kubo_err: float | None
    phi: float | None
    phi_err: float | None
    D_einstein_over_theory: float | None
    D_factor: float
    phi_factor: float
    uncertainty: float
    phi_uncertainty: float
    bath_shift: float
    fraction: float

    def to_dict(self) -> dict[str, float | None]:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def to_tracer_limit(c: TracerCorrection, D_einstein: float | None,
                    D_einstein_err: float | None, D_green_kubo: float | None,
                    D_green_kubo_err: float | None, phi: float | None,
                    phi_err: float | None, D_theory: float | None) -> TracerLimit:
    """The measured values (None where not measured; a missing error counts as 0)
    corrected by ``c``.

    >>> c = tracer_correction(3, 0.1, 0.9, 1000, 100, mass_ratio=2.0)
    >>> t = to_tracer_limit(c, 0.13, 0.0013, None, None, 0.53, 0.01, 0.12)
    >>> round(t.D_einstein, 5), round(t.D_einstein_err, 5), t.D_green_kubo
    (0.13352, 0.00138, None)
    """
    def fix(v: float | None, e: float | None, apply: Any) -> tuple[float | None, float | None]:
        if v is None or not math.isfinite(v):
            return None, None
        return apply(v, 0.0 if e is None or not math.isfinite(e) else e)

    de, dee = fix(D_einstein, D_einstein_err, c.apply)
    dg, dge = fix(D_green_kubo, D_green_kubo_err, c.apply)
    ph, phe = fix(phi, phi_err, c.apply_phi)
    over = None if de is None or not D_theory else de / D_theory
    return TracerLimit(de, dee, dg, dge, ph, phe, over, c.D_factor, c.phi_factor,
                       c.uncertainty, c.phi_uncertainty, c.bath_shift, c.fraction)


#: a tracer-limit correction uncertain by less than this (relative) is not worth a warning
#: (the not_dilute threshold where no other budget term is assessed)
WARN_UNCERTAINTY = 0.005


def dilution_warning(scene: Any) -> str | None:
    """A warning for Scene validation when the correction of the impurity's D0* to the
    tracer limit (:func:`granlmp.theory.tracer_limit.tracer_correction`, from the
    binary-mixture HCS of :func:`cooling_shift`) is uncertain by more than
    ``WARN_UNCERTAINTY``, with the largest count that stays below it; None otherwise."""
    n0 = scene.n_impurities
    if n0 == 0:
        return None
    args = (scene.dim, scene.packing_fraction, scene.alpha, scene.n_particles)
    kw = dict(mass_ratio=scene.mass_ratio, size_ratio=scene.size_ratio,
              alpha0=scene.alpha0, alpha00=scene.alpha00)
    try:
        c = tracer_correction(*args, n0, **kw)
        if c.uncertainty <= WARN_UNCERTAINTY:
            return None
        ok = largest_count(*args, WARN_UNCERTAINTY, **kw)
    except (ValueError, ArithmeticError, RuntimeError):  # an estimate never breaks validation
        return None
    return (f"tracers.count: {n0} impurities (m0/m = {scene.mass_ratio:g}, sigma0/sigma = "
            f"{scene.size_ratio:g}) shift the fluid's cooling rate by {c.bath_shift:+.1%} "
            f"(binary-mixture HCS); the correction of D0* to the tracer limit, "
            f"{c.D_factor - 1:+.1%}, is uncertain by {c.uncertainty:.2%}, beyond "
            f"{WARN_UNCERTAINTY:.1%}: the run may be flagged not_dilute; use tracers.count "
            f"<= {ok} (more replicas instead)")
