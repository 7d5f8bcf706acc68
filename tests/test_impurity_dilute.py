"""The impurity in the dilute limit: cumulant-corrected HCS, breakdown reasons, measurements.

Independent references: the closed form of Eq. (3.18) (quadrature against formula),
equipartition for elastic collisions, van Noije & Ernst's a2 formula (the impurity's own
moment equation must reproduce it for a mechanically identical impurity), and the
event-driven engine (statistics over replicas, >= 3 standard errors).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from granlmp.theory import (
    D_fe,
    a2,
    breakdown,
    impurity_hcs,
    omega1_star,
    phi_hcs,
    theory_table,
)

IMPURITIES = [(3, 0.01, 0.9, 0.9, 5.0, 2.0), (3, 0.1, 0.7, 0.9, 0.2, 0.5),
              (2, 0.02, 0.8, 0.6, 2.0, 1.0), (3, 0.01, 0.7, 0.7, 5.0, 1.0)]


@pytest.mark.parametrize("args", IMPURITIES)
def test_without_cumulants_is_eq_318(args) -> None:
    """Both cumulants set to zero: the c^2 moment condition by quadrature is the closed
    form of the corrected Eq. (3.18), omega1 is Eq. (4.6)."""
    st = impurity_hcs(*args, cumulants=False)
    assert st.phi == pytest.approx(phi_hcs(*args), rel=1e-10)
    assert st.omega1 == pytest.approx(omega1_star(*args), rel=1e-10)
    assert st.a2_impurity == 0.0


@pytest.mark.parametrize("dim,alpha", [(3, 0.9), (3, 0.6), (2, 0.8), (2, 0.5)])
def test_identical_impurity_is_the_fluid(dim, alpha) -> None:
    """A mechanically identical impurity (mass off by 1e-7, so no shortcut applies): phi = 1
    and its fourth cumulant is the fluid's, van Noije & Ernst's closed form."""
    st = impurity_hcs(dim, 0.05, alpha, alpha, 1.0 + 1e-7, 1.0)
    assert st.phi == pytest.approx(1.0, abs=1e-6)
    assert st.a2_impurity == pytest.approx(a2(alpha, dim), rel=1e-5, abs=1e-9)


@pytest.mark.parametrize("M,S", [(5.0, 2.0), (0.2, 0.5), (2.0, 1.0)])
@pytest.mark.parametrize("order", [2, 3])
def test_elastic_impurity_equipartition(M, S, order) -> None:
    """Elastic collisions: the HCS is equilibrium, phi = m/m0 and a Maxwellian (a2_0 = 0),
    at the first and the second Sonine order of the impurity."""
    for dim in (2, 3):
        st = impurity_hcs(dim, 0.05, 1.0, 1.0, M, S, order=order)
        assert st.phi == pytest.approx(1.0 / M, rel=1e-10)
        assert abs(st.a2_impurity) < 1e-10


def test_cumulants_move_phi_at_the_percent_level() -> None:
    """At m0/m = 5, alpha = 0.7 the first Sonine cumulants lower phi by 2.7% below Eq. 3.18:
    a regression guard of the size. (The event-driven phi at packing 0.005 agrees with the
    cumulant value within 0.7% and is 2.4% below Eq. 3.18: docs/validation.md.)"""
    st = impurity_hcs(3, 0.01, 0.7, 0.7, 5.0, 1.0)
    assert st.phi / phi_hcs(3, 0.01, 0.7, 0.7, 5.0, 1.0) == pytest.approx(0.973, abs=2e-3)


def test_table_reference_includes_the_cumulants() -> None:
    """theory_table's D_enskog (converged Sonine) and D_fe (finite elements) solve the same
    equation with the HCS cumulants: they agree with each other and differ from the
    Maxwellian-reference solution."""
    args = (3, 0.01, 0.8, 0.9, 5.0, 2.0)
    t = theory_table(*args)
    assert t["D_enskog"] == pytest.approx(t["D_fe"], rel=1e-5)
    assert t["D_fe"] == pytest.approx(D_fe(*args, a2_correction=True), rel=1e-12)
    assert abs(t["D_fe"] / D_fe(*args) - 1) > 3e-3
    assert t["phi_cumulant"] == pytest.approx(impurity_hcs(*args).phi, rel=1e-12)


def test_breakdown_heavy_impurity() -> None:
    """Beyond the high-mass transition (zeta*/(2 nu*) >= 1) there is a reason, not a NaN;
    an ordinary impurity has none."""
    why = breakdown(3, 0.01, 0.9, 0.9, 50.0, 1.0)
    assert why is not None and "high-mass transition" in why and "1.8" in why
    assert "high-mass" in breakdown(3, 0.1, 0.9, 0.8, 100.0, 1.0)
    assert breakdown(3, 0.01, 0.9, 0.9, 20.0, 1.0) is None      # gamma = 0.74
    assert breakdown(3, 0.01, 0.9, 0.9, 2.0, 1.0) is None
    assert breakdown(3, 0.01, 0.9, 0.9, 1e-3, 1.0) is None      # Lorentz gas: an answer
    # first Sonine cumulant not small: 2D, m0/m = 5, sigma0/sigma = 0.5, alpha = 0.7
    # (a2_0 = 0.22) and 3D, m0/m = 2, sigma0/sigma = 0.5 (a2_0 = 0.14); m0/m = 5,
    # sigma0 = sigma (a2_0 = 0.096) is below the threshold (measured phi agrees)
    assert "fourth cumulant" in breakdown(2, 0.01, 0.7, 0.7, 5.0, 0.5)
    assert "fourth cumulant" in breakdown(3, 0.01, 0.7, 0.7, 2.0, 0.5)
    assert breakdown(3, 0.01, 0.7, 0.7, 5.0, 1.0) is None
    with pytest.raises(ValueError, match="mass_ratio"):
        breakdown(3, 0.01, 0.9, 0.9, -1.0, 1.0)


# ------------------------------------------------------------------ simulations
def _impurity_runs(dim, eta, alpha, M, S, n, count, replicas, s_eq, s_max, ds, seed=3):
    pytest.importorskip("granlmp.edmd._core")
    from granlmp.edmd import run
    from granlmp.scene import Scene

    sc = Scene.from_dict({
        "dim": dim, "n_particles": n, "packing_fraction": eta, "alpha": alpha,
        "s_equilibrate": s_eq, "s_max": s_max, "sample_interval": ds, "seed": seed,
        "n_replicas": replicas, "observables": ["msd", "vacf", "cooling"],
        "tracers": {"kind": "impurity", "count": count, "mass_ratio": M, "size_ratio": S}},
        warn=False)
    return [run(sc, replica=k) for k in range(replicas)]


def _phi_series(trs, dim):
    out = []
    for tr in trs:
        v = tr.reduced_velocities()
        out.append(2.0 * (v**2).sum(-1).mean(1) / dim)
    return out


def test_impurity_cools_with_the_fluid() -> None:
    """zeta0* = zeta* in the HCS: the impurity's temperature relative to the fluid's is
    stationary, d ln phi/ds = zeta* - zeta0* = 0 within 3 standard errors (replicas), with
    an error below 5% of zeta*. A heavy impurity near the high-mass transition (m0/m = 20,
    zeta*/(2 nu*) = 0.74) relaxes slowly (omega1* = 0.074; from phi = 1/20 at the start
    to 0.165): s_equilibrate = 40 is past it. With s_equilibrate = 0 the drift is
    +0.057 +- 0.012 and the test fails."""
    trs = _impurity_runs(3, 0.01, 0.9, 20.0, 1.0, 600, 3, 16, 40.0, 16.0, 0.2)
    phis = _phi_series(trs, 3)
    slopes = [np.polyfit(tr.s, np.log(p), 1)[0] for tr, p in zip(trs, phis, strict=True)]
    m, e = np.mean(slopes), np.std(slopes, ddof=1) / math.sqrt(len(slopes))
    zeta = float(np.mean([-np.polyfit(tr.s, tr.lnT_cooled, 1)[0] for tr in trs]))
    assert abs(m) < 3.0 * e, (m, e)
    assert e < 0.05 * zeta, (e, zeta)


#: (dim, alpha, m0/m, sigma0/sigma, impurities among 2000): three grid points whose
#: impurities shift phi and D0* by less than 3e-3 through the bath (the counts of
#: benchmarks/study_impurity_dilute.py at this N)
DILUTE_POINTS = [(3, 0.9, 5.0, 2.0, 5), (3, 0.9, 0.5, 1.0, 5), (2, 0.9, 2.0, 1.0, 7)]


@pytest.mark.slow
@pytest.mark.parametrize("point", DILUTE_POINTS)
def test_dilute_phi_and_D_against_converged_theory(point) -> None:
    """Packing 0.005, 64 replicas: measured phi and D0* (Einstein, window [6, 18]/omega1)
    against the cumulant-corrected phi and the converged Eq. 4.22 with the HCS
    cumulants, each within 3 standard errors (replicas). The
    theory is taken at the fluid's own density and the measurement converted to its
    units (the box holds the impurities' volume). Ring corrections are O(eta): 8% on D*
    at packing 0.1, so about 0.4% here, below a tenth of 3 standard errors of D0*
    (with 32 replicas: 5.7-8.6% one standard error on D0*, 1.2-1.8% on phi; 64 halve
    the variance). With the impurities' restitution set to 0.6 in the run (theory 0.9)
    the phi check fails by 13 standard errors."""
    from granlmp.analysis import DiffusionAnalysis

    dim, alpha, M, S, count = point
    eta, n, reps = 0.005, 2000, 64
    dil = 1.0 + count / n * S**dim
    th = theory_table(dim, eta / dil, alpha, alpha, M, S)
    om = th["omega1_cumulant"] / dil          # per unit s of the Scene
    s_lo, s_hi = 6.0 / om, 18.0 / om
    trs = _impurity_runs(dim, eta, alpha, M, S, n, count, reps, 8.0 / om + 2.0, 2 * s_hi,
                         0.04 / om)
    means = [p.mean() for p in _phi_series(trs, dim)]
    phi, phi_e = np.mean(means), np.std(means, ddof=1) / math.sqrt(reps)
    assert abs(phi - th["phi_cumulant"]) < 3.0 * phi_e, (phi, phi_e, th["phi_cumulant"])
    r = DiffusionAnalysis(trs, fit_range=(s_lo, s_hi)).run().results
    D, D_e = r.D_einstein / dil, r.D_einstein_err / dil
    assert abs(D - th["D_enskog"]) < 3.0 * D_e, (D, D_e, th["D_enskog"])
    assert D_e < 0.08 * D and phi_e < 0.015 * phi     # the statistics resolve something


def _omega1_initial(trs, omega1_guess):
    """-d ln C_vv*/ds at s = 0 per replica (``fit_omega1``, quadratic through the origin)
    over s <= 0.3/omega1 (C_vv* averaged over the impurities and time origins)."""
    from granlmp.analysis.correlate import autocorrelation
    from granlmp.analysis.estimators import fit_omega1

    out = []
    for tr in trs:
        acf = autocorrelation(tr.reduced_velocities()).mean(1)
        s = tr.s - tr.s[0]
        n = int(np.searchsorted(s, 0.3 / omega1_guess, side="right"))
        out.append(fit_omega1(s[:n], acf[:n] / acf[0]))
    return np.mean(out), np.std(out, ddof=1) / math.sqrt(len(out))


def test_heavy_impurity_omega1_counts_the_other_impurities():
    """A heavy impurity among many (m0/m = 5, sigma0 = sigma, 50 among 500 fluid
    particles, packing 0.005, alpha = alpha0 = 0.9) also collides with the other
    impurities, which decorrelates its velocity (1 + m0/m)/2 = 3 times more per collision
    than a fluid particle does: omega1* is the cumulant Eq. 4.6 times the Maxwellian
    mixture's factor (nu_eff* - zeta_f*/2) over its tracer limit
    (granlmp.theory.tracer_limit.mixture_impurity, +10% here). Tolerance: 3 standard
    errors (replicas), 25% of the mixture's change (its measured accuracy,
    docs/error-budget.md) and the ring term (the dilute grid's density slope of omega1*
    for m0/m = 5, at most 1.7 per unit packing, docs/validation.md). Without the
    impurity-impurity rate nu_00* the prediction is 9% low and the test fails."""
    from granlmp.theory.tracer_limit import mixture_impurity

    eta, n, count, M = 0.005, 500, 50, 5.0
    th = theory_table(3, eta, 0.9, 0.9, M, 1.0)
    mix = mixture_impurity(3, eta, 0.9, n, count, M, 1.0, 0.9)
    tracer = mixture_impurity(3, eta, 0.9, n, 0, M, 1.0, 0.9)
    factor = mix.omega1 / tracer.omega1
    predicted = th["omega1_cumulant"] * factor
    om = predicted
    trs = _impurity_runs(3, eta, 0.9, M, 1.0, n, count, 96, 8.0 / om + 2.0, 5.0, 0.04 / om,
                         seed=5)
    w, w_e = _omega1_initial(trs, om)
    tol = 3.0 * w_e + 0.25 * abs(factor - 1.0) * predicted + 1.7 * eta * predicted
    assert abs(w - predicted) < tol, (w, w_e, predicted, tol)
    without = th["omega1_cumulant"] * mix.omega1_fluid_only / tracer.omega1
    assert abs(w - without) > tol, (w, without, tol)   # the term is resolved
    assert w_e < 0.01 * w
