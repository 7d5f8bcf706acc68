"""theory.mixture: the binary-mixture HCS reduces to the tracer-limit theory."""

import math

import pytest

from granlmp.theory import D_star, phi_hcs, zeta0_star, zeta_star
from granlmp.theory.mixture import _zeta_pair, cooling_shift, tracer_D


@pytest.mark.parametrize("dim", [2, 3])
def test_pair_rates_reproduce_eq_317(dim):
    eta, alpha, a0, M, S = 0.1, 0.8, 0.7, 3.0, 1.5
    z = zeta_star(dim, eta, alpha)
    from granlmp.theory import chi, chi0
    assert _zeta_pair(dim, 1.0, chi(dim, eta), 1.0, 1.0, 1.0, 1.0, 1.0, alpha) == \
        pytest.approx(z, rel=1e-12)
    phi = phi_hcs(dim, eta, alpha, a0, M, S)
    # impurity (mass M, temperature M phi) among fluid particles: corrected Eq. 3.17a
    z0 = _zeta_pair(dim, 1.0, chi0(dim, eta, S), 0.5 * (1 + S), M, 1.0, M * phi, 1.0, a0)
    assert z0 == pytest.approx(zeta0_star(dim, eta, alpha, a0, M, S), rel=1e-10)
    assert z0 == pytest.approx(z, rel=1e-8)            # the HCS condition


def test_tracer_limit_and_identical_impurities():
    few = cooling_shift(3, 0.1, 0.8, 10**7, 1, 2.0, 1.5, 0.7)
    assert few.phi == pytest.approx(phi_hcs(3, 0.1, 0.8, 0.7, 2.0, 1.5), rel=1e-5)
    assert abs(few.shift) < 1e-5
    same = cooling_shift(3, 0.1, 0.8, 1000, 100)
    assert abs(same.shift) < 1e-12 and same.phi == pytest.approx(1.0)
    assert same.collision_fraction == pytest.approx(100 / 1100)


def test_large_impurities_dilute_the_fluid():
    est = cooling_shift(3, 0.01, 0.8, 4000, 40, 5.0, 2.0, 0.9)
    x0s3 = 40 / 4000 * 8
    assert est.shift_density == pytest.approx(1 / (1 + x0s3) - 1, rel=0.05)
    assert est.shift == pytest.approx(est.shift_density + est.shift_exchange, rel=1e-12)
    assert est.shift < -0.05
    # linear in the number of impurities while dilute
    half = cooling_shift(3, 0.01, 0.8, 4000, 20, 5.0, 2.0, 0.9)
    assert half.shift == pytest.approx(est.shift / 2, rel=0.05)


def test_tracer_D_is_eq_47_at_the_pure_cooling_rate():
    for args in ((3, 0.1, 0.8, 0.9, 2.0, 1.5), (2, 0.2, 0.7, 0.5, 0.5, 1.0)):
        dim, eta, a, a0, M, S = args
        assert tracer_D(dim, eta, a0, M, S, zeta_star(dim, eta, a)) == \
            pytest.approx(D_star(dim, eta, a, a0, M, S), rel=1e-10)
    assert math.isfinite(tracer_D(3, 0.1, 0.9, 2.0, 1.0, -0.01))   # noisy zeta < 0
