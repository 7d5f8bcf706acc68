"""Pair-correlation contact values for hard spheres (d=3) and hard disks (d=2).

The Enskog closure (Appendix B of Dufty, Brey & Lutsko, "Diffusion in a granular
fluid - theory", Eqs. B3-B4) needs the equilibrium contact values chi (fluid-fluid)
and chi0 (fluid-impurity) entering Eqs. (3.17) and (3.17b) of that paper.
"""

from __future__ import annotations

import math

from ._names import packing_fraction_keyword

__all__ = ["ETA_MAX", "chi", "chi0", "dlnchi_deta", "structure_factor_zero", "sphere_volume",
           "number_density", "mean_free_length"]

#: Upper bound (inclusive) accepted for the packing fraction: fluid branch of
#: hard spheres up to freezing (0.494) and hard disks up to ~0.70.
ETA_MAX: dict[int, float] = {3: 0.494, 2: 0.70}


def _check_dim(dim: int) -> None:
    if dim not in (2, 3):
        raise ValueError(f"dim must be 2 or 3, got {dim!r}")


def _check_eta(dim: int, eta: float) -> None:
    _check_dim(dim)
    if not (0.0 < eta <= ETA_MAX[dim]):
        raise ValueError(
            f"packing_fraction (eta) must satisfy 0 < packing_fraction <= {ETA_MAX[dim]} "
            f"for dim={dim}, got {eta!r}"
        )


def sphere_volume(dim: int, diameter: float = 1.0) -> float:
    """Volume v_d of a d-sphere of the given diameter (pi/6 in 3D, pi/4 in 2D for sigma=1)."""
    _check_dim(dim)
    r = 0.5 * diameter
    return math.pi ** (dim / 2) / math.gamma(dim / 2 + 1) * r**dim


@packing_fraction_keyword
def number_density(dim: int, eta: float) -> float:
    """Number density n = eta / v_d in units sigma = 1."""
    return eta / sphere_volume(dim)


@packing_fraction_keyword
def mean_free_length(dim: int, eta: float) -> float:
    """Length unit l = 1/(n sigma^(d-1)) of Eq. (2.16) (sigma = 1)."""
    return 1.0 / number_density(dim, eta)


@packing_fraction_keyword
def chi(dim: int, eta: float) -> float:
    """Fluid-fluid contact value of the pair correlation function.

    d=3: Carnahan-Starling, chi = (1 - eta/2)/(1 - eta)^3.
    d=2: Henderson, chi = (1 - 7 eta/16)/(1 - eta)^2.
    """
    _check_eta(dim, eta)
    if dim == 3:
        return (1.0 - 0.5 * eta) / (1.0 - eta) ** 3
    return (1.0 - 7.0 * eta / 16.0) / (1.0 - eta) ** 2


def dlnchi_deta(dim: int, eta: float) -> float:
    """d ln chi/d eta of :func:`chi` (Carnahan-Starling / Henderson)."""
    if dim == 3:
        return -0.5 / (1.0 - 0.5 * eta) + 3.0 / (1.0 - eta)
    return -(7.0 / 16.0) / (1.0 - 7.0 * eta / 16.0) + 2.0 / (1.0 - eta)


@packing_fraction_keyword
def structure_factor_zero(dim: int, eta: float) -> float:
    """S(k -> 0) = 1/(d(beta P)/dn) of the equilibrium fluid with the equation of state
    beta P/n = 1 + 2^(d-1) eta chi that :func:`chi` implies (Carnahan-Starling in 3D,
    Henderson in 2D): d(beta P)/dn = 1 + 2^(d-1) eta chi (2 + eta d ln chi/d eta)."""
    return 1.0 / (1.0 + 2 ** (dim - 1) * eta * chi(dim, eta)
                  * (2.0 + eta * dlnchi_deta(dim, eta)))


@packing_fraction_keyword
def enskog_frequency(dim: int, eta: float, T: float = 1.0, m: float = 1.0) -> float:
    """Enskog collision frequency per particle (sigma = 1, Maxwellian at temperature T):

    omega_E = (2 pi^((d-1)/2) / Gamma(d/2)) n sigma^(d-1) chi sqrt(T/m),

    i.e. 4 sqrt(pi) n sigma^2 chi sqrt(T/m) in 3D. Per unit s (Eq. 2.22) this is
    omega_E l/v = 2^(1/2) pi^((d-1)/2) chi / Gamma(d/2) collisions per particle.
    """
    n = number_density(dim, eta)
    return 2.0 * math.pi ** ((dim - 1) / 2) / math.gamma(dim / 2) * n * chi(dim, eta) \
        * math.sqrt(T / m)


@packing_fraction_keyword
def chi0(dim: int, eta: float, size_ratio: float = 1.0) -> float:
    """Fluid-impurity contact value at infinite dilution of the impurity.

    With S = sigma0/sigma and z = sigma sigma0/(sigma + sigma0) = S/(1+S) (sigma=1):

    d=3, Boublik (J. Chem. Phys. 53, 471 (1970)) / Mansoori, Carnahan, Starling &
    Leland (J. Chem. Phys. 54, 1523 (1971)) mixture value,
        g_ij = 1/(1-xi3) + 3 xi2 z/(1-xi3)^2 + 2 xi2^2 z^2/(1-xi3)^3,
    xi_k = (pi/6) sum_s n_s sigma_s^k.  At infinite dilution xi3 = eta, xi2 = eta/sigma,
    so chi0 = 1/(1-eta) + 3 eta z/(1-eta)^2 + 2 eta^2 z^2/(1-eta)^3.

    d=2, Jenkins & Mancini (J. Appl. Mech. 54, 27 (1987)) mixture value,
        g_ij = 1/(1-eta) + (9/8) z xi1/(1-eta)^2,  xi1 = (pi/4) sum_s n_s sigma_s,
    which at infinite dilution gives chi0 = 1/(1-eta) + (9/8) eta z/(1-eta)^2.

    Both reduce to :func:`chi` at S = 1 (z = 1/2).
    """
    _check_eta(dim, eta)
    if not size_ratio > 0.0:
        raise ValueError(f"size_ratio must be > 0, got {size_ratio!r}")
    z = size_ratio / (1.0 + size_ratio)
    if dim == 3:
        return (
            1.0 / (1.0 - eta)
            + 3.0 * eta * z / (1.0 - eta) ** 2
            + 2.0 * eta**2 * z**2 / (1.0 - eta) ** 3
        )
    return 1.0 / (1.0 - eta) + 9.0 / 8.0 * eta * z / (1.0 - eta) ** 2
