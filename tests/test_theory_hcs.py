"""Closed-form HCS / first-cumulant theory (Dufty, Brey & Lutsko, Eqs. 2.21-5.1)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from granlmp.theory import (
    C_vv_star,
    D_star,
    D_star_of_s,
    D_star_self,
    a2,
    chi,
    chi0,
    collision_number,
    cooling_rate0,
    h,
    haff_temperature,
    mean_free_length,
    msd_star,
    nu_star,
    omega1_star,
    phi_hcs,
    temperature_of_s,
    theory_table,
    time_of_collision_number,
    zeta0_star,
    zeta_star,
    zeta_star_a2,
)

DIMS = (2, 3)


# ----------------------------------------------------------------- contact values
@pytest.mark.parametrize("dim", DIMS)
@pytest.mark.parametrize("eta", [0.01, 0.1, 0.25, 0.4])
def test_chi0_reduces_to_chi(dim: int, eta: float) -> None:
    assert chi0(dim, eta, 1.0) == pytest.approx(chi(dim, eta), rel=1e-14)


def test_chi_known_values() -> None:
    # Carnahan-Starling and Henderson by hand
    assert chi(3, 0.1) == pytest.approx(0.95 / 0.729, rel=1e-14)
    assert chi(2, 0.1) == pytest.approx((1 - 0.7 / 16) / 0.81, rel=1e-14)


@pytest.mark.parametrize("dim", DIMS)
def test_chi0_size_dependence(dim: int) -> None:
    # contact value grows with the impurity size; point impurity sees 1/(1-eta)
    vals = [chi0(dim, 0.3, s) for s in (1e-9, 0.5, 1.0, 2.0, 10.0)]
    assert np.all(np.diff(vals) > 0)
    assert vals[0] == pytest.approx(1 / 0.7, rel=1e-8)


# ----------------------------------------------------------------- limits
@pytest.mark.parametrize("dim", DIMS)
@pytest.mark.parametrize("M", [0.1, 0.5, 1.0, 2.0, 7.0])
def test_elastic_phi_is_equipartition(dim: int, M: float) -> None:
    assert phi_hcs(dim, 0.2, 1.0, 1.0, M, 1.7) == pytest.approx(1.0 / M, rel=1e-12)


@pytest.mark.parametrize("dim", DIMS)
@pytest.mark.parametrize("alpha", [0.3, 0.6, 0.9, 1.0])
@pytest.mark.parametrize("eta", [0.05, 0.3])
def test_self_limit_of_impurity_formulas(dim: int, alpha: float, eta: float) -> None:
    phi = phi_hcs(dim, eta, alpha)
    assert phi == 1.0
    # the corrected root is exactly phi=1 also when solved numerically (alpha0 set
    # explicitly to a float equal to alpha would short-cut; perturb the mass instead)
    assert phi_hcs(dim, eta, alpha, alpha, 1.0 + 1e-12) == pytest.approx(1.0, abs=1e-9)
    assert h(alpha, 1.0) == pytest.approx((1 + alpha) / 4)
    assert zeta0_star(dim, eta, alpha, phi=1.0) == pytest.approx(zeta_star(dim, eta, alpha))
    D1 = D_star_self(dim, eta, alpha)
    om = omega1_star(dim, eta, alpha)
    assert 1.0 / (2.0 * om) == pytest.approx(D1, rel=1e-13)
    assert D_star(dim, eta, alpha) == pytest.approx(D1, rel=1e-13)


@pytest.mark.parametrize("dim", DIMS)
def test_printed_eq_317a_is_inconsistent(dim: int) -> None:
    """Erratum: as printed, Eq. (3.17a) gives zeta0* = zeta*/2 for a tagged particle."""
    z = zeta_star(dim, 0.2, 0.8)
    assert zeta0_star(dim, 0.2, 0.8, phi=1.0, printed=True) == pytest.approx(0.5 * z)
    assert phi_hcs(dim, 0.2, 0.8, printed=True) > 1.05  # printed Eq. 3.18: no phi = 1


def test_elastic_dilute_self_diffusion() -> None:
    # Chapman-Enskog first approximation D = 3/(8 n sigma^2) sqrt(T/(pi m)), D* = D/(l v)
    assert D_star_self(3, 1e-12, 1.0) == pytest.approx(3 / (8 * math.sqrt(2 * math.pi)), rel=1e-9)
    # 2D: D = 1/(2 n sigma) sqrt(T/(pi m))
    assert D_star_self(2, 1e-12, 1.0) == pytest.approx(1 / (2 * math.sqrt(2 * math.pi)), rel=1e-9)


@pytest.mark.parametrize("dim", DIMS)
def test_phi_root_unique_and_cubic(dim: int) -> None:
    args = (dim, 0.25, 0.6, 0.9, 3.0, 0.7)
    phi = phi_hcs(*args)
    hh = h(0.9, 3.0)
    gam = zeta_star(dim, 0.25, 0.6) / (2 * nu_star(dim, 0.25, 0.9, 3.0, 0.7))
    # cubic form (1+phi)(phi - h(1+phi))^2 = gamma^2 phi^2
    assert (1 + phi) * (phi - hh * (1 + phi)) ** 2 == pytest.approx(gam**2 * phi**2, rel=1e-10)
    grid = np.linspace(1e-3, 20, 200001)
    f = np.sqrt(1 + grid) * (1 - hh * (1 + grid) / grid) - gam
    assert np.count_nonzero(np.diff(np.sign(f))) == 1


def test_D_positive_over_grid() -> None:
    for dim in DIMS:
        for eta in (0.01, 0.2, 0.45):
            for alpha in (0.05, 0.5, 1.0):
                for alpha0 in (0.05, 0.7, 1.0):
                    for M in (0.01, 1.0, 100.0):
                        for S in (0.1, 1.0, 5.0):
                            args = (dim, eta, alpha, alpha0, M, S)
                            assert omega1_star(*args) > 0
                            assert 0 < D_star(*args) < math.inf
                            assert zeta0_star(*args) == pytest.approx(zeta_star(dim, eta, alpha))


# ----------------------------------------------------------------- validation
@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"dim": 4}, "dim"),
        ({"packing_fraction": 0.5}, "packing_fraction"),
        ({"packing_fraction": 0.0}, "packing_fraction"),
        ({"alpha": 1.2}, "alpha"),
        ({"alpha": 0.0}, "alpha"),
        ({"alpha0": -0.1}, "alpha0"),
        ({"mass_ratio": 0.0}, "mass_ratio"),
        ({"size_ratio": -1.0}, "size_ratio"),
    ],
)
def test_validation(kwargs: dict, name: str) -> None:
    args = {"dim": 3, "packing_fraction": 0.1, "alpha": 0.9} | kwargs
    with pytest.raises(ValueError, match=name):
        theory_table(**args)


def test_eta_range_2d() -> None:
    theory_table(2, 0.6, 0.9)  # allowed for disks
    with pytest.raises(ValueError, match="0.7"):
        theory_table(2, 0.71, 0.9)


# ----------------------------------------------------------------- a2
def test_a2_sonine() -> None:
    assert a2(1.0, 3) == 0.0 and a2(1.0, 2) == 0.0
    r = 1 / math.sqrt(2)
    assert a2(r, 3) == pytest.approx(0.0, abs=1e-15)
    for dim in DIMS:
        assert a2(r + 1e-3, dim) < 0 < a2(r - 1e-3, dim)
    # van Noije & Ernst (1998): a2(0.9) = -0.01456 (3D), -0.02686 (2D)
    assert a2(0.9, 3) == pytest.approx(-0.992 / 68.13, rel=1e-12)
    assert a2(0.9, 3) == pytest.approx(-0.014560, abs=1e-6)
    assert a2(0.9, 2) == pytest.approx(-0.992 / 36.93, rel=1e-12)
    assert zeta_star_a2(3, 0.1, 0.9) == pytest.approx(zeta_star(3, 0.1, 0.9) * (1 - 0.00273), 1e-4)


# ----------------------------------------------------------------- Haff / s forms
@pytest.mark.parametrize("dim", DIMS)
@pytest.mark.parametrize("alpha", [0.7, 0.95, 1.0])
def test_haff_law_consistency(dim: int, alpha: float) -> None:
    eta = 0.15
    ell = mean_free_length(dim, eta)
    zs = zeta_star(dim, eta, alpha)
    for t in (0.3, 5.0, 80.0):
        T = haff_temperature(t, dim, eta, alpha)
        s_quad, _ = quad(
            lambda x: math.sqrt(2 * haff_temperature(x, dim, eta, alpha)) / ell, 0, t,
            epsabs=1e-13, epsrel=1e-12,
        )
        s = float(collision_number(t, dim, eta, alpha))
        assert s == pytest.approx(s_quad, rel=1e-9)
        assert float(time_of_collision_number(s, dim, eta, alpha)) == pytest.approx(t, rel=1e-12)
        assert float(temperature_of_s(s, zs)) == pytest.approx(T, rel=1e-12)
    # dT/dt = -zeta(t) T with zeta(t) = zeta* v(t)/l (Eq. 2.18)
    t, dt = 2.0, 1e-5
    dT = (haff_temperature(t + dt, dim, eta, alpha) - haff_temperature(t - dt, dim, eta, alpha))
    T = haff_temperature(t, dim, eta, alpha)
    assert dT / (2 * dt) == pytest.approx(-zs * math.sqrt(2 * T) / ell * T, rel=1e-7, abs=1e-14)
    assert cooling_rate0(dim, eta, alpha) == pytest.approx(zs * math.sqrt(2) / ell)


@pytest.mark.parametrize("dim", DIMS)
def test_s_forms(dim: int) -> None:
    args = (dim, 0.2, 0.7, 0.8, 2.0, 1.3)
    phi, om, D = phi_hcs(*args), omega1_star(*args), D_star(*args)
    s = np.linspace(0.0, 6.0, 6001)
    assert C_vv_star(s, om)[0] == 1.0
    # Einstein (3.13) vs (4.4): D*(s) = (1/2d) d MSD*/ds (central differences)
    ds = 1e-5
    sm = s[1:]
    dmsd = (msd_star(sm + ds, dim, phi, om) - msd_star(sm - ds, dim, phi, om)) / (4 * dim * ds)
    np.testing.assert_allclose(dmsd, D_star_of_s(sm, D, om), rtol=1e-6)
    assert msd_star(0.0, dim, phi, om) == 0.0
    # Green-Kubo (3.20): D*(s) = phi/2 int_0^s C_vv
    for s1 in (0.1, 1.0, 5.0):
        gk, _ = quad(lambda x: float(C_vv_star(x, om)), 0, s1)
        assert 0.5 * phi * gk == pytest.approx(float(D_star_of_s(s1, D, om)), rel=1e-10)
    assert float(D_star_of_s(1e3, D, om)) == pytest.approx(phi / (2 * om))


# ----------------------------------------------------------------- table
def test_theory_table_keys_and_self_limit() -> None:
    tab = theory_table(3, 0.1, 0.8)
    for key in ("chi", "chi0", "zeta", "zeta0", "nu", "h", "phi", "omega1", "D", "D_sonine2",
                "a2", "zeta_a2", "D_enskog", "D_self"):
        assert key in tab
    assert tab["phi"] == 1.0
    assert tab["D"] == pytest.approx(tab["D_self"], rel=1e-14)
    assert tab["zeta0"] == pytest.approx(tab["zeta"], rel=1e-14)
    imp = theory_table(2, 0.2, 0.8, alpha0=0.6, mass_ratio=2.0, size_ratio=0.5)
    assert "D_self" not in imp
    assert imp["zeta0"] == pytest.approx(imp["zeta"], rel=1e-12)
