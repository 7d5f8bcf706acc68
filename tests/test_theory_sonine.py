"""Galerkin / Sonine solution of the Lorentz kinetic equation (DBL Eq. 4.22, B25)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from granlmp.theory import (
    D_enskog,
    D_fe,
    D_sonine,
    D_sonine2,
    D_sonine_table,
    D_star,
    D_star_self,
    sonine_matrices,
    theory_table,
)

# Chapman & Cowling, "The Mathematical Theory of Non-Uniform Gases" (3rd ed., 1970),
# rigid elastic spheres: exact self-diffusion coefficient ~ 1.019 x first approximation
# (quoted to 3 digits; hence the 5e-4 tolerance).  The second approximation follows
# from the Chapman-Cowling bracket integrals with Omega11:Omega12:Omega13:Omega22 =
# 1:3:12:2 and M1 = M2 = 1/2: a00 = 4, a01 = -1, a11 = 59/4 -> 1 + 1/58 = 59/58.
CC_RATIO_3D = 1.019


@pytest.mark.parametrize(
    "args",
    [
        (3, 0.1, 0.8),
        (2, 0.3, 0.6),
        (3, 0.2, 0.85, 0.7, 2.5, 1.5),
        (2, 0.25, 0.9, 0.5, 0.3, 2.0),
        (3, 0.05, 1.0, 1.0, 8.0, 0.4),
    ],
)
def test_order1_is_closed_form(args) -> None:
    assert D_sonine(*args, order=1) == pytest.approx(D_star(*args), rel=1e-12)
    # Erratum Eq. (4.21): int c.X = a_0 d phi/2; D* = -(1/d) int c.X (Eq. 3.14), whereas
    # -(2/(d phi)) int c.X = int_0^inf C_vv*(s) ds = 1/omega1* (first Sonine)
    from granlmp.theory import omega1_star, phi_hcs, sonine_coefficients

    dim = args[0]
    phi = phi_hcs(*args)
    cx = sonine_coefficients(*args, order=1)[0] * dim * phi / 2
    assert -cx / dim == pytest.approx(D_star(*args), rel=1e-12)
    assert -2 * cx / (dim * phi) == pytest.approx(1 / omega1_star(*args), rel=1e-12)
    if len(args) == 3:
        assert D_sonine(*args, order=1) == pytest.approx(D_star_self(*args), rel=1e-12)


def test_quadrature_exactness() -> None:
    """Gauss rules are exact: a larger grid reproduces the leading block to round-off."""
    for dim in (2, 3):
        for a2f in (0.0, 0.1):
            C3, K3 = sonine_matrices(dim, 0.7, 0.3, 3, a2f)
            C6, K6 = sonine_matrices(dim, 0.7, 0.3, 6, a2f)
            np.testing.assert_allclose(C6[:3, :3], C3, rtol=1e-11, atol=1e-13)
            np.testing.assert_allclose(K6[:3, :3], K3, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("dim", [2, 3])
def test_elastic_self_diffusion_converges_monotonically(dim: int) -> None:
    tab = D_sonine_table(dim, 0.2, 1.0, max_order=8)
    ratio = tab / tab[0]
    assert np.all(np.diff(ratio) > 0)  # monotone increase (variational principle)
    inc = np.diff(ratio)
    assert np.all(inc[1:] < 0.5 * inc[:-1])  # geometric-like convergence
    if dim == 3:
        assert ratio[1] == pytest.approx(59 / 58, rel=1e-12)  # second approximation
        assert ratio[-1] == pytest.approx(CC_RATIO_3D, abs=5e-4)
    else:
        assert ratio[1] == pytest.approx(43 / 42, rel=1e-12)
    # The converged value against an independent discretisation of the same Eq. 4.22,
    # the finite elements of D_fe (its own error: the change from 120 to 240 elements).
    # The Sonine sequence converges geometrically: extrapolated by its tail (last
    # increment x q/(1-q), q the ratio of the last two increments) it is uncertain by
    # about that tail. Measured: 3D 1.0189537 (tail 3.3e-7) vs D_fe 1.0189540 (FE change
    # 1e-7); 2D 1.0270936 (tail 2.1e-6) vs 1.0270945 (3e-7).
    q = inc[-1] / inc[-2]
    tail = inc[-1] * q / (1 - q)
    fe = D_fe(dim, 0.2, 1.0) / tab[0]
    fe_err = abs(fe - D_fe(dim, 0.2, 1.0, n_el=240) / tab[0])
    assert abs(ratio[-1] + tail - fe) < 2 * tail + 2 * fe_err, (ratio[-1] + tail, fe)
    # D_enskog stops when an order changes D* by less than rtol = 1e-5; the geometric tail
    # left (q < 1/2) is smaller than that last change
    assert abs(D_enskog(dim, 0.2, 1.0) / tab[0] - fe) < 1e-5 * fe + 2 * fe_err


def test_self_ratio_independent_of_density() -> None:
    r1 = D_sonine_table(3, 0.01, 0.7, max_order=4) / D_star_self(3, 0.01, 0.7)
    r2 = D_sonine_table(3, 0.4, 0.7, max_order=4) / D_star_self(3, 0.4, 0.7)
    np.testing.assert_allclose(r1, r2, rtol=1e-12)


def test_inelastic_convergence_moderate_dissipation() -> None:
    tab = D_sonine_table(3, 0.1, 0.8, max_order=6)
    assert abs(tab[-1] - tab[-2]) < 1e-5 * tab[-1]
    assert D_sonine2(3, 0.1, 0.8) == pytest.approx(tab[1], rel=1e-14)
    # converged: the finite elements of D_fe agree to the last Sonine increment plus the
    # FE discretisation (measured 0.9949027 vs 0.9949019, last increment 2.6e-6)
    fe = D_fe(3, 0.1, 0.8)
    fe_err = abs(fe - D_fe(3, 0.1, 0.8, n_el=240))
    assert abs(tab[-1] - fe) < abs(tab[-1] - tab[-2]) + 2 * fe_err, (tab[-1], fe)
    # Regression values (computed by this code, no independent source at alpha < 1): the
    # second-to-first Sonine ratio guards the inelastic matrix elements (the elastic ones
    # are checked against 59/58 and 43/42 above), self and a heavy impurity (m0 = 10 m)
    assert tab[1] / tab[0] == pytest.approx(0.99498, abs=1e-5)
    heavy = D_sonine_table(3, 0.1, 0.8, 0.8, 10.0, 1.0, max_order=4)
    assert heavy[1] / heavy[0] == pytest.approx(0.97725, abs=1e-4)


def test_a2_correction_self() -> None:
    """First Sonine with the a2 fluid: D = 1/(2[sqrt2 nu* (1-a2/32) - zeta*(1+3a2/16)/2])."""
    from granlmp.theory import a2, nu_star, zeta_star

    dim, eta, al = 3, 0.1, 0.6
    c = a2(al, dim)
    nu, z = nu_star(dim, eta, al), zeta_star(dim, eta, al)
    expect = 1 / (2 * (np.sqrt(2) * nu * (1 - c / 32) - 0.5 * z * (1 + 3 * c / 16)))
    assert D_sonine(dim, eta, al, order=1, a2_correction=True) == pytest.approx(expect, 1e-12)
    # source term a2 enters from order 2 on; stays close to the Maxwellian value
    d2 = D_sonine(dim, eta, al, order=2, a2_correction=True)
    assert d2 == pytest.approx(D_sonine2(dim, eta, al), rel=0.01)
    assert d2 != pytest.approx(D_sonine2(dim, eta, al), rel=1e-4)


def test_a2_correction_impurity_phi() -> None:
    tab = theory_table(3, 0.1, 0.7, 0.9, 2.0, 1.2)
    assert tab["D_sonine2_a2"] == pytest.approx(tab["D_sonine2"], rel=0.02)


def test_enskog_warns_when_asymptotic() -> None:
    with pytest.warns(RuntimeWarning, match="did not reach"):
        d = D_enskog(3, 0.1, 0.2)
    assert d == pytest.approx(0.95086 * D_star_self(3, 0.1, 0.2), rel=1e-5)


def test_invalid_order() -> None:
    with pytest.raises(ValueError, match="order"):
        D_sonine(3, 0.1, 0.9, order=0)


# ------------------------------------------------------ finite-element cross-check
@pytest.mark.slow
def test_fe_matches_converged_sonine() -> None:

    for args in [(3, 0.2, 1.0), (2, 0.2, 1.0), (3, 0.1, 0.8), (3, 0.1, 0.8, 0.8, 3.0, 1.0)]:
        tab = D_sonine_table(*args, max_order=12)
        assert D_fe(*args) == pytest.approx(tab[-1], rel=3e-6)
    assert D_fe(3, 0.2, 1.0) / D_star_self(3, 0.2, 1.0) == pytest.approx(CC_RATIO_3D, abs=5e-4)
    # a2-corrected fluid and source
    tab = D_sonine_table(3, 0.1, 0.8, max_order=10, a2_correction=True)
    assert D_fe(3, 0.1, 0.8, a2_correction=True) == pytest.approx(tab[-1], rel=3e-6)


@pytest.mark.slow
def test_sonine_is_asymptotic_for_strong_dissipation() -> None:
    """alpha = 0.5: partial sums oscillate about the exact (FE) solution, and D_enskog
    falls back to it; for zeta*/nu* >> 1 the first Sonine value is off by a factor ~2."""

    exact = D_fe(3, 0.1, 0.5)
    tab = D_sonine_table(3, 0.1, 0.5, max_order=10)
    assert tab[2:].min() < exact < tab[2:].max()
    assert np.all(np.abs(np.diff(tab[4:])) > 1e-4 * exact)  # no convergence
    assert exact / tab[0] == pytest.approx(0.96556, abs=2e-5)
    with pytest.warns(RuntimeWarning, match="finite-element"):
        assert D_enskog(3, 0.1, 0.5) == pytest.approx(exact, rel=1e-12)
    hot = (3, 0.35, 0.4, 0.4, 4.0, 0.5)  # phi = 6.5, zeta*/nu* = 4.6
    assert D_fe(*hot) / D_star(*hot) == pytest.approx(1.8301, abs=1e-3)


def test_exponential_tail_of_exact_solution() -> None:
    """FE solution decays like exp(-2 nu_inf c/zeta*), not like the Maxwellian exp(-c^2)."""
    import math

    from granlmp.theory import chi, zeta_star
    from granlmp.theory.lorentz_fe import _fe_system

    al, eta = 0.5, 0.1
    z, nu0 = zeta_star(3, eta, al), chi(3, eta)
    M, b, _ = _fe_system(3, 1.0, (1 + al) / 4, nu0, z, 160, 16.0, 16, 32)
    F = np.linalg.solve(M, b)
    c = np.arange(1, 160) * 0.1
    i, j = np.searchsorted(c, [8.0, 10.0])
    slope = math.log(F[j] / F[i]) / (c[j] - c[i])
    assert slope == pytest.approx(-2 * math.pi * nu0 / z, rel=0.03)


@pytest.mark.parametrize("dim,exact_over_first", [(3, 32 / (9 * np.pi)), (2, 3 * np.pi / 8)])
def test_fe_light_impurity_is_the_lorentz_gas(dim, exact_over_first):
    # m0/m -> 0, elastic: a Lorentz gas, D = <v l(v)>/d exactly. With a velocity-independent
    # mean free path (hard spheres; disks: transport cross-section 8a/3) the first
    # Chapman-Enskog approximation is <u^2>^2/<u^3> against the exact <u>: 32/(9 pi) in 3D,
    # 3 pi/8 in 2D (Chapman & Cowling). The finite-element solution must reach it.
    ratio = D_fe(dim, 0.1, 1.0, 1.0, 1e-4, 1.0) / D_star(dim, 0.1, 1.0, 1.0, 1e-4, 1.0)
    assert ratio == pytest.approx(exact_over_first, rel=1e-4)


@pytest.mark.parametrize("dim", [2, 3])
def test_fe_heavy_impurity_is_brownian(dim):
    # m0/m -> infinity: the impurity distribution stays Maxwellian (width sqrt(phi) << 1)
    # and the first Sonine approximation becomes exact.
    ratio = D_fe(dim, 0.1, 1.0, 1.0, 1e3, 1.0) / D_star(dim, 0.1, 1.0, 1.0, 1e3, 1.0)
    assert ratio == pytest.approx(1.0, rel=1e-5)


@pytest.mark.slow
def test_no_number_where_the_theory_breaks_down():
    """A heavy impurity much hotter than the fluid (m0/m = 100, alpha0 = 0.8: phi = 13.5,
    omega1* = 0.002): the first-order D* is ~3400, the second Sonine order comes out
    negative and the finite-element D* keeps growing with the speed cut-off (1.08e4, 1.11e4,
    1.27e4 at 7, 10, 14 sqrt(phi)). The table says NaN, with warnings, instead of numbers."""
    args = (3, 0.1, 0.9, 0.8, 100.0, 1.0)
    with pytest.warns(RuntimeWarning, match="speed cut-off"):
        assert math.isnan(D_fe(*args))
    with pytest.warns(RuntimeWarning):
        t = theory_table(*args)
    assert math.isnan(t["D_sonine2"]) and math.isnan(t["D_fe"]) and math.isnan(t["D_enskog"])
    assert t["D"] > 1000  # Eq. 4.7 itself is finite, only huge
    # an ordinary state is not touched by the cut-off check (same value as a fixed grid)
    assert D_fe(3, 0.1, 0.9) == pytest.approx(D_fe(3, 0.1, 0.9, c_max=7.0 * 1.5**2), rel=1e-6)


@pytest.mark.parametrize("args,a2,recorded", [
    ((3, 0.1, 0.8), True, 0.14111445671557374),
    ((3, 0.1, 0.9, 0.8, 10.0, 1.0), True, 0.22452253602665495),
    ((2, 0.2, 0.7, 0.5, 0.3, 1.5), False, 0.1476532576076338),
])
def test_D_fe_assembly_unchanged(args, a2, recorded):
    """D_fe as the element-by-element assembly (masked bincounts over every (c, mu, w)
    point) gave it: the faster assembly only reorders sums (measured <= 5e-14)."""
    assert D_fe(*args, a2_correction=a2) == pytest.approx(recorded, rel=1e-12)
