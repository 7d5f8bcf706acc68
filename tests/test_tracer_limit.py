"""The concentration correction to the tracer limit (granlmp.theory.tracer_limit).

Fast: its limits against independent closed forms (x0 -> 0 is Eq. 4.7, a mechanically
equal impurity is Eq. 5.1 at any concentration, the elastic mixture's first
Chapman-Enskog rates), and the budget's use of it. Slow: the corrected D0* of a box with
many impurities against an event-driven run at a five-times smaller concentration.
"""

import math

import pytest

from granlmp.analysis.budget import DILUTE_FRACTION, _not_dilute
from granlmp.theory import D_star, D_star_self, omega1_star, phi_hcs
from granlmp.theory.tracer_limit import (
    MODEL_FRACTION,
    box_free_D,
    largest_count,
    mixture_impurity,
    to_tracer_limit,
    tracer_correction,
)

HARD = dict(mass_ratio=5.0, size_ratio=2.0, alpha0=0.9)


def test_no_impurities_is_no_correction():
    c = tracer_correction(3, 0.1, 0.8, 1000, 0, **HARD)
    assert (c.D_factor, c.phi_factor, c.uncertainty) == (1.0, 1.0, 0.0)


@pytest.mark.parametrize("dim", [2, 3])
def test_dilute_limit_is_eq_4_7_and_linear_in_x(dim):
    # x0 = 0 is the tracer-limit theory (Eqs. 3.18, 4.7) itself
    m = mixture_impurity(dim, 0.1, 0.8, 1000, 0, **HARD)
    assert m.D == pytest.approx(D_star(dim, 0.1, 0.8, 0.9, 5.0, 2.0), rel=1e-12)
    assert m.phi == pytest.approx(phi_hcs(dim, 0.1, 0.8, 0.9, 5.0, 2.0), rel=1e-12)
    assert m.omega1 == pytest.approx(omega1_star(dim, 0.1, 0.8, 0.9, 5.0, 2.0), rel=1e-12)
    assert m.omega1_fluid_only == m.omega1              # no other impurities to meet
    # ... and the correction vanishes continuously, linearly in x0 = N0/N
    small = [tracer_correction(dim, 0.1, 0.8, n, 1, **HARD).D_factor - 1.0
             for n in (10**6, 2 * 10**6)]
    assert abs(small[0]) < 1e-4
    assert small[0] / small[1] == pytest.approx(2.0, rel=1e-3)


@pytest.mark.parametrize("dim", [2, 3])
def test_self_diffusion_has_no_correction_at_any_concentration(dim):
    # tagged fluid particles are the fluid: the mixture formula is Eq. 5.1 at every x0
    for n0 in (1, 50, 100):
        m = mixture_impurity(dim, 0.2, 0.7, 1000, n0, 1.0, 1.0, 0.7)
        assert m.D == pytest.approx(D_star_self(dim, 0.2, 0.7), rel=1e-9)
    c = tracer_correction(dim, 0.2, 0.7, 1000, 100, 1.0, 1.0, 0.7)
    assert (c.D_factor, c.uncertainty) == (1.0, 0.0)


@pytest.mark.parametrize("M", [0.5, 2.0, 5.0])
def test_elastic_mixture_is_the_first_chapman_enskog_rate_sum(M):
    # elastic, equal sizes: phi = m/m0 (equipartition), zeta = 0, all contact values
    # equal, so D0*(0)/D0*(x0) = nu(x0)/nu(0) = n_f + n_0 nu_00/nu_0f with
    # nu_00/nu_0f = (1/2)(2/M)^(1/2) / (h (1 + 1/M)^(1/2)), h = 1/(1 + M)
    n, n0 = 1000, 100
    x = n0 / n
    nf, nz = 1 / (1 + x), x / (1 + x)
    ratio = 0.5 * math.sqrt(2.0 / M) / ((1.0 / (1.0 + M)) * math.sqrt(1.0 + 1.0 / M))
    c = tracer_correction(3, 0.1, 1.0, n, n0, M, 1.0, 1.0)
    assert c.D_factor == pytest.approx(nf + nz * ratio, rel=1e-9)
    assert c.phi_factor == pytest.approx(1.0, rel=1e-9)


def test_uncertainty_and_largest_count():
    c = tracer_correction(3, 0.1, 0.8, 281, 2, **HARD)
    assert c.uncertainty == pytest.approx(MODEL_FRACTION * abs(c.D_factor - 1.0))
    # big heavy impurities speed up: the fluid is thinner and cools more slowly
    assert c.D_factor < 1 and c.bath_shift < 0
    k = largest_count(3, 0.1, 0.8, 1000, 0.01 / 3, **HARD)
    assert tracer_correction(3, 0.1, 0.8, 1000, k, **HARD).uncertainty <= 0.01 / 3
    assert tracer_correction(3, 0.1, 0.8, 1000, k + 1, **HARD).uncertainty > 0.01 / 3
    # a measured D0* that Eq. 4.7 misses by more than MODEL_FRACTION widens it
    d_th = D_star(3, 0.1, 0.8, 0.9, 5.0, 2.0)
    for miss, want in ((0.3, 0.3), (0.05, MODEL_FRACTION), (-0.2, 0.2)):
        cm = tracer_correction(3, 0.1, 0.8, 281, 2, **HARD,
                               D_measured=d_th * (1 + miss) / c.D_factor)
        assert cm.fraction == pytest.approx(want)
        assert cm.uncertainty == pytest.approx(want * abs(c.D_factor - 1.0))
    t = to_tracer_limit(c, 0.08, 0.0, None, None, 0.23, 0.0, 0.05)
    assert t.D_einstein == pytest.approx(0.08 * c.D_factor)
    assert t.D_einstein_err == pytest.approx(c.uncertainty * t.D_einstein)
    assert t.D_green_kubo is None and t.D_einstein_over_theory == t.D_einstein / 0.05


def test_not_dilute_is_the_term_left_against_the_others():
    notes = {"concentration": ""}
    assert not _not_dilute(0.003, [0.01, None], notes)           # 0.3% < 1%/3
    assert _not_dilute(0.004, [0.01, 0.0], notes)                # 0.4% > 1%/3
    assert "NOT DILUTE" in notes["concentration"]
    assert not _not_dilute(None, [0.01], notes)                  # self-diffusion
    assert DILUTE_FRACTION == pytest.approx(1 / 3)


def _impurity_run(count, replicas, seed):
    from granlmp.engines import simulate
    from granlmp.scene import Scene
    from granlmp.workflow.summary import summarize

    scene = Scene.from_dict(dict(
        dim=3, n_particles=250, packing_fraction=0.1, alpha=0.9, s_max=18.5,
        sample_interval=0.025, n_replicas=replicas, seed=seed,
        observables=["msd", "cooling"],
        tracers=dict(kind="impurity", count=count, mass_ratio=1.0, size_ratio=1.5,
                     alpha0=0.9)), warn=False)
    return summarize(simulate(scene, "edmd"), "edmd")


@pytest.mark.slow
def test_correction_agrees_with_a_five_times_smaller_concentration():
    # sigma0/sigma = 1.5 at packing 0.1: 25 impurities among 250 (x0 = 0.1, a third of
    # the volume) against 5 (x0 = 0.02); the model moves D0* by 15.6% and 3.9%, so the
    # raw values differ by far more than the tolerance, 3 combined one-sigma errors
    # (statistical and the correction's own uncertainty)
    many, few = _impurity_run(25, 60, 91), _impurity_run(5, 300, 92)
    t_many, t_few = many.tracer_limit, few.tracer_limit
    tol = 3.0 * math.hypot(t_many["D_einstein_err"], t_few["D_einstein_err"])
    assert abs(t_many["D_einstein"] - t_few["D_einstein"]) < tol
    # the budget's concentration term is the correction's uncertainty
    assert many.error_budget["concentration"] == pytest.approx(t_many["uncertainty"])
    # ... and the uncorrected values would not agree: the test can tell
    raw_tol = 3.0 * math.hypot(many.D_einstein_err, few.D_einstein_err)
    assert abs(many.D_einstein - few.D_einstein) > raw_tol


def _impurity_scene(n: int, alpha: float, dim: int = 3):
    from granlmp.scene import Scene

    return Scene.from_dict({"dim": dim, "n_particles": n, "packing_fraction": 0.1,
                            "alpha": alpha, "s_max": 18.5, "sample_interval": 0.025,
                            "tracers": {"kind": "impurity", "count": 1, "mass_ratio": 5.0,
                                        "size_ratio": 2.0, "alpha0": 0.9}}, warn=False)


def test_box_free_D_is_the_yeh_hummer_corrected_value_where_that_applies():
    # elastic fluid: the box-free D* that sets f is the box-corrected D* the analysis
    # reports (theory.finite_size.box_corrected, validated against box series in
    # docs/finite-size.md), reached through the other function
    from granlmp.theory.finite_size import box_corrected

    sc, win = _impurity_scene(700, 1.0), (6.0, 18.0)
    D = 0.08
    ref = box_corrected(sc, D, 0.001, win)[0]
    assert abs(ref / D - 1.0) > 1e-3  # a term the test can see
    assert box_free_D(sc, D, 0.001, win) == pytest.approx(ref, rel=1e-12)


def test_box_free_D_lowers_f_where_the_box_raises_D():
    # the hard state near L_shear: the transverse modes raise the measured D0*, which is
    # no miss of Eq. 4.7, so the fraction f falls; in 2D the term is not assessed
    sc, win = _impurity_scene(700, 0.8), (6.0, 18.0)
    D = 1.57 * D_star(3, 0.1, 0.8, 0.9, 5.0, 2.0)
    Dfree = box_free_D(sc, D, 0.002, win)
    assert Dfree < D
    raw = tracer_correction(3, 0.1, 0.8, 700, 1, 5.0, 2.0, 0.9, D_measured=D)
    free = tracer_correction(3, 0.1, 0.8, 700, 1, 5.0, 2.0, 0.9, D_measured=Dfree)
    assert free.fraction < raw.fraction and free.uncertainty < raw.uncertainty
    sc2 = _impurity_scene(400, 0.8, dim=2)
    assert box_free_D(sc2, D, 0.002, win) == D
