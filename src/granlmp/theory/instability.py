"""Linear instability of the HCS: critical box sizes for vortex and cluster formation.

Linearised Navier-Stokes hydrodynamics around the HCS with Enskog transport
coefficients (V. Garzo, "Instabilities in a free granular fluid described by the
Enskog equation", PRE 72, 021106 (2005); coefficients of V. Garzo & J. W. Dufty,
PRE 59, 5895 (1999), first Sonine / Maxwellian reference, a2 = 0; low-density
limit: J. J. Brey, M. J. Ruiz-Montero & D. Cubero, PRE 54, 3664 (1996)).

Derivation (reproduced here, dimensional form; n, T, u perturbed, u scaled by v(t)):

* transverse (shear) mode: d_s w_perp = [zeta/(2 nu) - eta k^2/(rho nu)] w_perp, so the
  scaled vortex mode grows for k < k_perp = sqrt(rho zeta/(2 eta)).
* longitudinal (heat/clustering) mode: the eigenvalue that vanishes at k = 0 crosses
  zero where w_par = 0, delta p = 0 (theta = -C_p rho) and the energy balance
  zeta (zeta_n - C_p/2) = (2 k^2/(d n)) (kappa C_p - mu n/T), i.e.
  k_par^2 = d n zeta (zeta_n - C_p/2) / (2 (kappa C_p - mu n/T)),
  with C_p = dln p/dln n|_T = 1 + eta dln p*/d eta, zeta_n = dln zeta/dln n|_T =
  1 + eta dln chi/d eta.  Bulk viscosity and the first-order cooling rate zeta_U drop out.

In the reduced units of Garzo & Dufty (eta0 = (d+2) Gamma(d/2)/(8 pi^((d-1)/2))
sqrt(mT)/sigma^(d-1), kappa0 = d(d+2)/(2(d-1)) eta0/m, nu0 = n T/eta0 = B sqrt(T/m),
B = 8 pi^((d-1)/2) n sigma^(d-1)/((d+2) Gamma(d/2))):

    k_perp = B sqrt(zeta~/(2 eta~)),
    k_par  = B sqrt((d-1) zeta~ (zeta_n - C_p/2)/((d+2)(kappa~ C_p - mu~))),

and L_c = 2 pi/k_c (periodic box of side L: smallest wave number 2 pi/L).
"""

from __future__ import annotations

import math

from ._names import packing_fraction_keyword
from .contact import chi, dlnchi_deta, number_density
from .hcs import validate_parameters

__all__ = ["enskog_transport", "instability_lengths", "critical_wavenumbers"]


@packing_fraction_keyword
def enskog_transport(dim: int, eta: float, alpha: float) -> dict[str, float]:
    """Reduced Enskog Navier-Stokes coefficients (Garzo & Dufty 1999, d dimensions, a2 = 0).

    Returns zeta (zeta/nu0), eta (eta/eta0), kappa (kappa/kappa0), mu (mu n/(T kappa0)),
    p (p/(nT)), C_p, zeta_n.  Elastic limits reproduce the Enskog values (3D: Chapman &
    Cowling first approximation; 2D: Gass, J. Chem. Phys. 54, 1898 (1971)).
    The 2D collisional coefficient of the mu equation is the d-generalisation
    2^(d-1)/(d+2) of the 3D value 4/5 (not independently verified for d=2).
    """
    validate_parameters(dim, eta, alpha)
    d = dim
    c = chi(d, eta)
    dl = dlnchi_deta(d, eta)
    a = alpha
    zeta = (d + 2) / (4.0 * d) * c * (1.0 - a**2)
    # shear viscosity
    nu_eta = 3.0 / (4.0 * d) * c * (1.0 - a + 2.0 * d / 3.0) * (1.0 + a)
    eta_k = (1.0 - 2.0 ** (d - 2) / (d + 2) * (1 + a) * (1 - 3 * a) * eta * c) / (
        nu_eta - 0.5 * zeta
    )
    gamma = 2.0 ** (2 * d + 1) / (math.pi * (d + 2)) * eta**2 * c * (1 + a)
    eta_s = eta_k * (1.0 + 2.0 ** (d - 1) / (d + 2) * eta * c * (1 + a)) + d / (d + 2) * gamma
    # heat flux coefficients
    nu_k = (1 + a) / d * c * ((d - 1) / 2.0 + 3.0 / 16.0 * (d + 8) * (1 - a))
    kappa_k = (d - 1) / d * (
        1.0 + 3.0 * 2.0 ** (d - 3) / (d + 2) * eta * c * (1 + a) ** 2 * (2 * a - 1)
    ) / (nu_k - 2.0 * zeta)
    coll = 1.0 + 3.0 * 2.0 ** (d - 2) / (d + 2) * eta * c * (1 + a)
    kappa = kappa_k * coll + 2.0 ** (2 * d + 1) * (d - 1) / ((d + 2) ** 2 * math.pi) * (
        eta**2 * c * (1 + a)
    )
    mu_k = 2.0 * (
        (1.0 + eta * dl) * zeta * kappa_k
        - 2.0 ** (d - 1) / (d + 2) * eta * c * (1.0 + 0.5 * eta * dl) * (1 + a) * a * (1 - a)
    ) / (2.0 * nu_k - 3.0 * zeta)
    mu = mu_k * coll
    # equation of state p* = 1 + 2^(d-2) (1+alpha) chi eta
    g = 2.0 ** (d - 2) * (1 + a)
    p = 1.0 + g * c * eta
    C_p = 1.0 + g * eta * c * (1.0 + eta * dl) / p
    return {
        "zeta": zeta,
        "eta": eta_s,
        "kappa": kappa,
        "mu": mu,
        "p": p,
        "C_p": C_p,
        "zeta_n": 1.0 + eta * dl,
        "bulk_viscosity": gamma,
    }


def critical_wavenumbers(dim: int, packing_fraction: float, alpha: float) -> dict[str, float]:
    """Critical wave numbers k_perp (shear) and k_par (clustering), units 1/sigma."""
    t = enskog_transport(dim, packing_fraction, alpha)
    if alpha == 1.0:
        return {"shear": 0.0, "clustering": 0.0}
    d = dim
    B = 8.0 * math.pi ** ((d - 1) / 2) * number_density(d, packing_fraction) / (
        (d + 2) * math.gamma(d / 2)
    )
    k_perp = B * math.sqrt(t["zeta"] / (2.0 * t["eta"]))
    num = (d - 1) * t["zeta"] * (t["zeta_n"] - 0.5 * t["C_p"])
    den = (d + 2) * (t["kappa"] * t["C_p"] - t["mu"])
    k_par = B * math.sqrt(num / den) if num > 0.0 and den > 0.0 else 0.0
    return {"shear": k_perp, "clustering": k_par}


def instability_lengths(dim: int, packing_fraction: float, alpha: float) -> dict[str, float]:
    """Critical box side L_c = 2 pi/k_c (units of sigma) for the HCS instabilities.

    Keys ``"shear"`` (transverse vortex mode, k_perp = sqrt(rho zeta/(2 eta))) and
    ``"clustering"`` (longitudinal heat mode, k_par^2 = d n zeta (zeta_n - C_p/2) /
    (2 (kappa C_p - mu n/T))), following the linear stability analysis of Garzo,
    PRE 72, 021106 (2005) with Garzo & Dufty PRE 59, 5895 (1999) coefficients
    (see the module docstring for the derivation).  A periodic box of side L is
    linearly unstable to a mode when L > L_c.  ``inf`` when alpha = 1.
    """
    k = critical_wavenumbers(dim, packing_fraction, alpha)
    return {key: (2.0 * math.pi / v if v > 0.0 else math.inf) for key, v in k.items()}
