"""Shared analysis on synthetic data with a known answer (Ornstein-Uhlenbeck tracers)."""

import math

import numpy as np
import pytest

from granlmp.analysis import DiffusionAnalysis, ornstein_uhlenbeck_trajectory
from granlmp.analysis.correlate import autocorrelation, msd
from granlmp.scene import Scene

OU = {"s_max": 20.0, "sample_interval": 0.02, "tracers": {"count": 64}}


def test_fft_kernels_match_brute_force():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(50, 3, 2)).cumsum(axis=0)
    m = x.shape[0]
    brute_msd = np.array([((x[k:] - x[:m - k]) ** 2).sum(-1).mean(0) for k in range(m)])
    brute_acf = np.array([(x[k:] * x[:m - k]).sum(-1).mean(0) for k in range(m)])
    np.testing.assert_allclose(msd(x), brute_msd, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(autocorrelation(x), brute_acf, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("dim", [2, 3])
def test_ou_recovers_known_answer(make_scene, dim):
    omega, phi = 2.0, 1.3
    tr = ornstein_uhlenbeck_trajectory(make_scene(OU, dim=dim), omega=omega, phi=phi, zeta=0.4,
                                       seed=3)
    r = DiffusionAnalysis(tr).run().results
    d_exact = phi / (2 * omega)  # Eq. 4.5
    for key in ("D_einstein", "D_green_kubo"):
        assert abs(getattr(r, key) - d_exact) < 4 * getattr(r, f"{key}_err"), key
    assert abs(r.phi_measured - phi) < 4 * r.phi_measured_err
    assert abs(r.omega1_fit - omega) < 4 * r.omega1_fit_err
    assert math.isclose(r.zeta_measured, 0.4, rel_tol=1e-9)
    # C_vv*(s) follows exp(-omega s) within its error bars (neighbouring lags are
    # strongly correlated, so test a few well separated lags)
    for s_test in (0.25, 0.5, 1.0):
        k = int(round(s_test / 0.02))
        assert abs(r.cvv[k] - math.exp(-omega * r.s[k])) < 4 * r.cvv_err[k]


def test_error_bars_are_honest(make_scene):
    """Over many seeds the one-sigma bar covers the exact D about 68% of the time."""
    n, hit_e, hit_g = 60, 0, 0
    sc = make_scene(OU, tracers={"count": 32}, s_max=10.0)
    for seed in range(n):
        tr = ornstein_uhlenbeck_trajectory(sc, omega=2.0, phi=1.0, seed=100 + seed)
        r = DiffusionAnalysis(tr).run().results
        hit_e += abs(r.D_einstein - 0.25) < r.D_einstein_err
        hit_g += abs(r.D_green_kubo - 0.25) < r.D_green_kubo_err
    # binomial(60, 0.683): standard deviation 0.060; accept +-3 sigma
    for hits in (hit_e, hit_g):
        assert 0.50 < hits / n < 0.86


def test_time_blocks_for_a_single_tracer(make_scene):
    sc = make_scene(OU, tracers={"count": 1}, s_max=400.0, sample_interval=0.05)
    tr = ornstein_uhlenbeck_trajectory(sc, omega=1.0, phi=2.0, seed=5)
    r = DiffusionAnalysis(tr).run().results
    assert r.block_kind == "time"
    assert abs(r.D_einstein - 1.0) < 4 * r.D_einstein_err
    assert abs(r.D_green_kubo - 1.0) < 4 * r.D_green_kubo_err


def test_replicas_are_pooled_and_must_match(make_scene):
    sc = make_scene(OU, tracers={"count": 8})
    trs = [ornstein_uhlenbeck_trajectory(sc, omega=2.0, seed=k) for k in range(3)]
    r = DiffusionAnalysis(trs).run().results
    assert r.n_tracers == 24 and r.n_replicas == 3
    other = ornstein_uhlenbeck_trajectory(
        make_scene(OU, tracers={"count": 8}, sample_interval=0.04), omega=2.0)
    with pytest.raises(ValueError, match="s grid"):
        DiffusionAnalysis([trs[0], other])


def test_short_trajectory_is_rejected_clearly(make_scene):
    tr = ornstein_uhlenbeck_trajectory(make_scene(OU, s_max=0.1, sample_interval=0.02), omega=2.0)
    with pytest.raises(ValueError, match="at least 8 samples"):
        DiffusionAnalysis(tr)


def test_more_blocks_than_pairs_of_samples_still_fit_the_cooling_rate(make_scene):
    # 40 samples in 100 blocks: the cooling-rate fit uses blocks of two samples (it raised
    # IndexError); the Ornstein-Uhlenbeck bath does not cool, zeta* = 0 exactly
    sc = make_scene(OU, tracers={"count": 128}, s_max=0.78, sample_interval=0.02)
    tr = ornstein_uhlenbeck_trajectory(sc, omega=2.0, seed=3)
    assert tr.n_samples == 40
    r = DiffusionAnalysis(tr, n_blocks=100).run().results
    assert r.zeta_measured == pytest.approx(0.0, abs=1e-12)


def test_four_replicas_are_the_blocks(make_scene):
    sc = make_scene(OU, tracers={"count": 16})
    trs = [ornstein_uhlenbeck_trajectory(sc, omega=2.0, seed=40 + k) for k in range(6)]
    r = DiffusionAnalysis(trs).run().results
    assert r.block_kind == "replicas" and r.n_blocks == 6
    assert abs(r.D_einstein - 0.25) < 4 * r.D_einstein_err


def _observing(tr, observables):
    """The same synthetic trajectory as a Scene observing only ``observables`` would give."""
    from granlmp.trajectory import Trajectory

    sc = Scene.from_dict({**tr.scene.to_dict(), "observables": list(observables)}, warn=False)
    return Trajectory(scene=sc, engine=tr.engine, s=tr.s, t=tr.t, T=tr.T,
                      lnT_cooled=tr.lnT_cooled,
                      collisions_per_particle=tr.collisions_per_particle,
                      pos=tr.pos if "msd" in observables else None,
                      vel=tr.vel if "vacf" in observables else None, replica=tr.replica,
                      meta=dict(tr.meta))


@pytest.mark.parametrize("kind", ["tracers", "time"])
def test_only_the_observed_parts_are_computed(make_scene, kind, tmp_path):
    """msd alone gives the same Einstein D* as both together (same window), vacf alone
    the same Green-Kubo D*; what is not observed is None and is not stored."""
    from granlmp.trajectory import Trajectory

    count = 64 if kind == "tracers" else 1
    full = ornstein_uhlenbeck_trajectory(make_scene(OU, tracers={"count": count}), omega=2.0,
                                         phi=1.3, zeta=0.4, seed=5)
    both = DiffusionAnalysis(full, fit_range=(3.0, 6.0)).run().results
    only_msd = DiffusionAnalysis(_observing(full, ["msd"]), fit_range=(3.0, 6.0)).run().results
    only_vacf = DiffusionAnalysis(_observing(full, ["vacf"]), fit_range=(3.0, 6.0)).run().results
    assert only_msd.block_kind == both.block_kind == kind
    assert only_msd.D_einstein == pytest.approx(both.D_einstein, rel=1e-12)
    assert only_msd.D_green_kubo is None and only_msd.omega1_fit is None
    assert only_msd.zeta_measured is None and only_msd.cvv.size == 0
    assert only_vacf.D_green_kubo == pytest.approx(both.D_green_kubo, rel=1e-12)
    assert only_vacf.phi_measured == pytest.approx(both.phi_measured, rel=1e-12)
    assert only_vacf.D_einstein is None and only_vacf.msd.size == 0
    # the default window without C_vv* comes from the theory's omega1 (Eq. 4.6)
    r = DiffusionAnalysis(_observing(full, ["msd"])).run().results
    assert r.fit_range[0] > 0 and math.isfinite(r.D_einstein)
    # not observed, not stored: the file has no velocity array, the dump no v columns
    tr = _observing(full, ["msd", "cooling"])
    tr.save(tmp_path / "t.npz")
    back = Trajectory.load(tmp_path / "t.npz")
    assert back.vel is None and np.array_equal(back.pos, tr.pos)
    with np.load(tmp_path / "t.npz") as z:
        assert "vel" not in z.files
    tr.write_lammps_dump(tmp_path / "t.lammpstrj")
    assert "ITEM: ATOMS id type xu yu zu\n" in (tmp_path / "t.lammpstrj").read_text()
    with pytest.raises(ValueError, match="no velocities"):
        tr.reduced_velocities()
