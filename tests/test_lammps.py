"""LAMMPS engine: loader, contact model, calibration, input files, settings, run."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import lammps  # noqa: F401  (a required dependency: missing, the module fails)
import numpy as np
import pytest
from helpers import minimum_image, sem_stratified

from granlmp import SceneError
from granlmp.lammps import (
    LammpsRunError,
    LammpsSettingsError,
    calibrate,
    design,
    run,
    write_input,
)
from granlmp.lammps import inputs as lmp_inputs
from granlmp.lammps import run_design as lmp_design
from granlmp.lammps.calibration import binary_collisions
from granlmp.lammps.contact import (
    damping_ratio,
    fit_damping_restitution,
    peak_overlap,
    restitution_from_damping_ratio,
    spring_constant,
    verlet_restitution,
)

LMP = Path(sys.executable).parent / "lmp"


def _env_without_ld() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "LD_LIBRARY_PATH"}
    return env


SOFT = {"n_particles": 300, "s_equilibrate": 0.2, "s_max": 0.3,
        "sample_interval": 0.1}


# ------------------------------------------------------------------ loader
def test_loader_without_ld_library_path():
    code = ("from granlmp.lammps.loader import load_lammps\n"
            "m = load_lammps()\n"
            "l = m.lammps(cmdargs=['-log', 'none', '-screen', 'none'])\n"
            "print('VERSION', l.version(), l.has_package('GRANULAR'))\n")
    r = subprocess.run([sys.executable, "-c", code], env=_env_without_ld(),
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "VERSION 20250722 True" in r.stdout


def test_loader_reports_missing_mpi():
    code = ("import granlmp.lammps.loader as L\n"
            "L._preload_mpi = lambda: None\n"
            "try:\n"
            "    L.load_lammps()\n"
            "except L.LammpsUnavailable as e:\n"
            "    print('UNAVAILABLE', e)\n")
    r = subprocess.run([sys.executable, "-c", code], env=_env_without_ld(),
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "UNAVAILABLE" in r.stdout
    assert "libmpi.so.12" in r.stdout and "pip install 'lammps[mpi]==2025.7.22.4.0'" in r.stdout


# ------------------------------------------------------------ contact model
@pytest.mark.parametrize("alpha,b_ref,w0tc_ref", [(0.9, 0.033518, 3.14336),
                                                   (0.7, 0.112808, 3.16178),
                                                   (0.5, 0.215454, 3.21715)])
def test_damping_ratio_known_values(alpha, b_ref, w0tc_ref):
    b = damping_ratio(alpha)
    assert b == pytest.approx(b_ref, abs=2e-6)
    kn = spring_constant(0.5, alpha, 1.0)
    assert math.sqrt(kn / 0.5) == pytest.approx(w0tc_ref, abs=2e-5)


@pytest.mark.parametrize("alpha", [0.95, 0.7, 0.5, 0.2])
def test_damping_ratio_against_the_damped_oscillator(alpha):
    # Integrate xi'' = -xi - 2 b xi' (omega0 = 1) from xi = 0, xi' = 1 until xi returns
    # to 0: the exit speed is the restitution of the linear-dashpot contact.
    from scipy.integrate import solve_ivp

    b = damping_ratio(alpha)
    back = solve_ivp(lambda t, y: [y[1], -y[0] - 2 * b * y[1]], [0, 10], [0.0, 1.0],
                     events=[lambda t, y: y[0] if t > 1e-9 else 1.0,  # separation
                             lambda t, y: y[1]],                       # deepest overlap
                     rtol=1e-11, atol=1e-13)
    exit_speed = -back.y_events[0][0][1]
    tc = back.t_events[0][0]
    assert exit_speed == pytest.approx(alpha, rel=1e-8)
    assert tc == pytest.approx(math.pi / math.sqrt(1 - b * b), rel=1e-8)
    assert restitution_from_damping_ratio(b) == pytest.approx(alpha, rel=1e-12)
    assert peak_overlap(1.0, alpha, tc) == pytest.approx(back.y_events[1][0][0], rel=1e-8)


def test_verlet_model_converges_and_fit_inverts():
    # First order in dt/t_c: halving dt roughly halves the bias.
    b1 = np.mean(verlet_restitution(0.5, 0.02)) - 0.5
    b2 = np.mean(verlet_restitution(0.5, 0.01)) - 0.5
    assert b1 < 0 and b2 < 0 and 1.6 < b1 / b2 < 2.4
    e_in = fit_damping_restitution(0.5, 0.05)
    assert e_in > 0.5
    assert abs(np.mean(verlet_restitution(e_in, 0.05)) - 0.5) < 1e-8
    # Fine step: the exact ODE result e = e_in.
    assert abs(np.mean(verlet_restitution(0.7, 1e-3)) - 0.7) < 1e-4
    assert peak_overlap(2.0, 0.9, 1e-3) == pytest.approx(2.0 * 1e-3 / math.pi, rel=0.06)


# -------------------------------------------------------------- calibration
#: Contact phases of the numpy model's fine phase average (quadrature error ~1e-7).
FINE_PHASES = (np.arange(4096) + 0.5) / 4096
#: LAMMPS against the numpy Verlet model per collision: both integrate the same contact
#: in double precision; positions of magnitude L ~ 50 carry rounding 1e-14, over a step's
#: travel g dt ~ 1e-3 that is ~1e-11 on e (measured: at most 1e-11).
PER_COLLISION_TOL = 1e-9
#: The damping fit averages N_PHASES_FIT = 256 phase midpoints; e(phase) jumps where the
#: number of steps in contact changes, so that average misses the continuous one by
#: O(1/256): at most 7e-5 over alpha 0.4-0.9 and dt/t_c 0.05-0.1 (regression bound).
FIT_QUADRATURE_TOL = 1e-4
#: Phase averages compared for 18 pairs: 4 standard errors keeps the chance that any one
#: of them fails by chance at 18 x 6e-5 ~ 1e-3.
K_SEM = 4.0


@pytest.mark.parametrize("dim", [3, 2])
@pytest.mark.parametrize("alpha", [0.9, 0.7, 0.5])
def test_calibration_restitution(make_scene, dim, alpha):
    """Two-particle LAMMPS collisions (calibrate) against the numpy model of the same
    Verlet contact: collision by collision at the very phases LAMMPS ran, and as phase
    averages within K_SEM standard errors (then within those of the target alpha)."""
    sc = make_scene(SOFT, dim=dim, alpha=alpha, packing_fraction=0.1 if dim == 3 else 0.2,
                tracers=dict(kind="impurity", count=2, mass_ratio=3.0, size_ratio=1.5,
                             alpha0=alpha, alpha00=max(0.5, alpha - 0.1)))
    res = calibrate(sc, n_phases=64)
    names = [r["pair"] for r in res["pairs"]]
    assert names == ["fluid-fluid", "fluid-impurity", "impurity-impurity"]
    assert res["settings"]["pair_style"] == "granular"
    # the same collisions, with their phases: binary_collisions draws (j + U_j)/M per pair
    ds = design(sc)
    e_lammps = binary_collisions(ds, ds.active_pairs, n_phases=64, seed=12345)
    rng = np.random.default_rng(12345)
    r_step = float(sc.lammps.dt_over_tc)
    for r, p, e in zip(res["pairs"], ds.active_pairs, e_lammps, strict=True):
        phases = (np.arange(64) + rng.random(64)) / 64
        model = verlet_restitution(p.e_lammps, r_step, phases=phases)
        assert np.max(np.abs(e - model)) < PER_COLLISION_TOL, r
        assert r["measured"] == pytest.approx(float(np.mean(e)), abs=1e-15)
        assert r["sem"] == pytest.approx(sem_stratified(e), rel=1e-12)
        fine = float(np.mean(verlet_restitution(p.e_lammps, r_step, phases=FINE_PHASES)))
        assert abs(r["measured"] - fine) < K_SEM * r["sem"], (r, fine)
        # and the contact was fitted so that the phase average is the target
        assert abs(r["measured"] - r["target"]) < K_SEM * r["sem"] + abs(fine - r["target"])
        assert abs(fine - r["target"]) < FIT_QUADRATURE_TOL, (fine, r["target"])
    if alpha == 0.5:
        # without the damping fit the default step would miss the 2e-3 target
        assert res["pairs"][0]["uncorrected_bias"] < -2e-3


def test_calibration_gran_hooke_self(make_scene):
    res = calibrate(make_scene(SOFT, alpha=0.7, lammps={"pair_style": "gran/hooke"}), n_phases=64)
    assert res["settings"]["pair_style"] == "gran/hooke"
    assert len(res["pairs"]) == 1
    assert abs(res["pairs"][0]["measured"] - 0.7) < 2e-3


# --------------------------------------------------------------- input file
@pytest.mark.parametrize("kw", [
    dict(dim=3, cooling="free"),
    # the contact in mean free times (tc_over_tau): a step short enough for samples
    # every 0.02 at this density
    dict(dim=2, cooling="rescaled", packing_fraction=0.45, lammps={"tc_over_tau": 1e-2},
         tracers=dict(kind="impurity", count=3, mass_ratio=2.0, size_ratio=1.2)),
])
def test_input_file_runs_with_lmp(make_scene, tmp_path, kw):
    sc = make_scene(SOFT, s_equilibrate=0.02, s_max=0.04, sample_interval=0.02, **kw)
    path = write_input(sc, tmp_path / "hcs.in")
    text = path.read_text()
    assert "@" not in text
    assert "variable dim        equal" in text
    exe = [str(LMP)] if LMP.exists() else [sys.executable, "-m", "lammps.executable"]
    r = subprocess.run(exe + ["-in", path.name, "-log", "none"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=60, env=_env_without_ld())
    out = r.stdout + r.stderr
    assert r.returncode == 0, out[-2000:]
    assert "ERROR" not in out
    assert f"with {sc.n_total} atoms" in out
    # the last thermo line: the fluid cooled or was rescaled, s advanced
    lines = [ln.split() for ln in out.splitlines() if ln.strip() and ln.split()[0].isdigit()]
    last = [float(v) for v in lines[-1]]
    assert 0.5 < last[2] <= 1.0 + 1e-9 and last[3] > 0


@pytest.mark.parametrize("kw", [
    # N = 1100 at 0.45 is no cube: a simple cubic start had spacing 0.987 sigma (refused)
    dict(dim=3, n_particles=1100, packing_fraction=0.45),
    dict(dim=3, n_particles=700, packing_fraction=0.49),
    dict(dim=2, n_particles=500, packing_fraction=0.65,
         tracers=dict(kind="impurity", count=3, size_ratio=1.05)),
    # impurities wider than the lattice spacing (refused before): fluid sites within
    # contact of an impurity are left empty, periodic images included
    dict(dim=3, n_particles=1200, packing_fraction=0.3,
         tracers=dict(kind="impurity", count=2, size_ratio=2.5)),
    dict(dim=2, n_particles=500, packing_fraction=0.6,
         tracers=dict(kind="impurity", count=2, size_ratio=1.5)),
])
def test_dense_lattice_start_without_overlaps(make_scene, kw):
    from granlmp.lammps.inputs import render_input, setup_part
    from granlmp.lammps.loader import new_lammps

    sc = make_scene(SOFT, **kw)
    ds = design(sc)
    assert ds.placement == "lattice"
    lmp = new_lammps(omp_threads=1)
    try:
        lmp.commands_string(setup_part(render_input(ds)))
        n = int(lmp.get_natoms())
        x = np.ctypeslib.as_array(lmp.gather_atoms("x", 1, 3)).reshape(n, 3)[:, :sc.dim]
        typ = np.ctypeslib.as_array(lmp.gather_atoms("type", 0, 1))
    finally:
        lmp.close()
    assert n == sc.n_particles + sc.n_impurities and (typ == 2).sum() == sc.n_impurities
    L = sc.box_length
    diam = np.where(typ == 2, sc.size_ratio, 1.0)
    for i in range(n):  # every pair at least at contact (minimum image)
        d = minimum_image(x[i + 1:] - x[i], L)
        r = np.sqrt((d**2).sum(1))
        assert np.all(r >= 0.5 * (diam[i] + diam[i + 1:]) - 1e-9), i


def test_impurity_at_a_box_corner_clears_its_periodic_images(make_scene):
    # The sphere regions that empty the fluid sites around an impurity must include its
    # periodic images: put one on the site nearest a corner, where its contact sphere
    # reaches across three faces.
    import dataclasses

    from granlmp.initial import lattice_sites
    from granlmp.lammps.inputs import render_input, setup_part
    from granlmp.lammps.loader import new_lammps

    sc = make_scene(SOFT, n_particles=1200, packing_fraction=0.3,
                tracers=dict(kind="impurity", count=1, size_ratio=2.5))
    ds = design(sc)
    L = sc.box_length
    sites = lattice_sites(3, *ds.lattice, L)
    corner = sites[np.argmin((sites**2).sum(1))]
    assert np.all(corner < 0.5 * (1 + sc.size_ratio))  # its contact sphere crosses 3 faces
    ds = dataclasses.replace(ds, impurity_sites=corner[None, :])
    lmp = new_lammps(omp_threads=1)
    try:
        lmp.commands_string(setup_part(render_input(ds)))
        n = int(lmp.get_natoms())
        x = np.ctypeslib.as_array(lmp.gather_atoms("x", 1, 3)).reshape(n, 3)
        typ = np.ctypeslib.as_array(lmp.gather_atoms("type", 0, 1)).copy()
    finally:
        lmp.close()
    assert n == sc.n_total and (typ == 2).sum() == 1
    d = minimum_image(x[typ == 1] - x[typ == 2], L)
    assert np.sqrt((d**2).sum(1)).min() >= 0.5 * (1 + sc.size_ratio) - 1e-9


def test_template_found_from_package():
    p = lmp_inputs.template_path()
    assert p.name == lmp_inputs.TEMPLATE_NAME and p.is_file()


# ------------------------------------------------------------ bad settings
def test_bad_settings_fail_early(make_scene):
    with pytest.raises(SceneError, match="lammps.dt_over_tc"):
        make_scene(SOFT, lammps={"dt_over_tc": 0.3})
    with pytest.raises(LammpsSettingsError, match=r"lammps.tc_over_tau.*overlap_max"):
        design(make_scene(SOFT, lammps={"tc_over_tau": 0.1, "overlap_max": 0.01}))
    with pytest.raises(LammpsSettingsError, match="fluid-impurity"):
        design(make_scene(SOFT, lammps={"tc_over_tau": 0.02},
                      tracers=dict(kind="impurity", count=1, mass_ratio=1e-3)))
    with pytest.raises(LammpsSettingsError, match="packing_fraction.*lattice"):
        design(make_scene(SOFT, n_particles=1000, packing_fraction=0.45,  # no lattice holds them
                      tracers=dict(kind="impurity", count=100, size_ratio=1.5)))
    with pytest.raises(LammpsSettingsError, match="replica"):
        design(make_scene(SOFT), replica=-1)
    # 1e-2 x 0.1 of a mean free time per step: s advances 1.5e-4, samples need 120 steps
    with pytest.raises(LammpsSettingsError, match=r"lammps.dt_over_tc.*120 steps"):
        design(make_scene(SOFT, sample_interval=0.015,
                          lammps={"tc_over_tau": 1e-2, "dt_over_tc": 0.1}))
    design(make_scene(SOFT, sample_interval=0.02, lammps={"tc_over_tau": 1e-2, "dt_over_tc": 0.1}))


def test_settings_error_crosses_processes(make_scene, tmp_path):
    """A replica worker's LammpsSettingsError reaches the caller whole (CLI exit 2 with
    its message), not as a broken process pool."""
    import pickle

    e = pickle.loads(pickle.dumps(LammpsSettingsError("lammps.dt_over_tc", "too coarse")))
    assert isinstance(e, LammpsSettingsError) and e.field == "lammps.dt_over_tc"
    assert str(e) == "lammps.dt_over_tc: too coarse"
    from granlmp.workflow.run import run_scene

    sc = make_scene(SOFT, n_replicas=2, lammps={"tc_over_tau": 0.1, "overlap_max": 0.01})
    with pytest.raises(LammpsSettingsError, match="overlap_max"):
        run_scene(sc, "lammps", tmp_path, progress=False, plots=False, workers=2)
    # the console command: exit code 2 and the message naming the setting, no traceback
    (tmp_path / "soft.toml").write_text(sc.to_toml())
    r = subprocess.run([sys.executable, "-m", "granlmp", "run", "soft.toml", "--engine",
                        "lammps", "--quiet"], cwd=tmp_path, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    assert "lammps.tc_over_tau: " in r.stderr and "overlap_max" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr, r.stderr
    with pytest.raises(SceneError, match="pair_style"):
        make_scene(SOFT, lammps={"pair_style": "gran/hertz"})


def test_overlap_stop_keeps_partial(make_scene, monkeypatch):
    # Disable the early check so that the run-time monitor must stop the run.
    monkeypatch.setattr(lmp_design, "OVERLAP_CHECK_SPEEDS", 1e-3)
    sc = make_scene(SOFT, lammps={"tc_over_tau": 0.05, "overlap_max": 1e-3}, s_equilibrate=0.0)
    with pytest.raises(LammpsRunError, match="overlap") as ei:
        run(sc)
    assert ei.value.reason == "overlap"
    tr = ei.value.partial
    assert tr is not None and tr.n_samples < sc.n_samples
    assert tr.meta["stopped"]["reason"] == "overlap"


# --------------------------------------------------------------------- run
@pytest.mark.parametrize("kw", [
    dict(dim=3, cooling="free", tracers=dict(kind="self", count=7)),
    dict(dim=2, cooling="rescaled", packing_fraction=0.3,
         tracers=dict(kind="impurity", count=3, mass_ratio=2.0, size_ratio=1.3, alpha0=0.8)),
])
def test_run_trajectory(make_scene, kw):
    sc = make_scene(SOFT, lammps={"tc_over_tau": 5e-3}, **kw)
    tr = run(sc)
    d = sc.dim
    assert tr.complete and tr.engine == "lammps"
    assert tr.pos.shape == (sc.n_samples, sc.n_tracers, d) == tr.vel.shape
    # every sample (the first too: s counts from s_equilibrate) lands on the nearest step
    # to its grid point: half a step, plus the step-to-step change of the rate (< 10%)
    step_s = math.sqrt(2.0 * tr.T.max()) * tr.meta["dt"] / tr.meta["ell"]
    assert np.max(np.abs(tr.s - np.asarray(sc.s_grid))) < 0.55 * step_s
    assert tr.t[0] == 0.0 and np.all(np.diff(tr.t) > 0)
    assert np.all(np.isfinite(tr.T)) and np.all(tr.T > 0)
    if sc.cooling == "free":
        assert np.allclose(tr.lnT_cooled, np.log(tr.T))
        assert np.all(np.diff(tr.T) < 0)
    else:
        assert np.all(np.abs(tr.T - 1.0) < 0.05)
        assert np.all(np.diff(tr.lnT_cooled) < 0)
        assert tr.meta["counters"]["rescales"] > 0
    # collisions per unit s close to Enskog (30 %: short run, small N)
    rate = tr.collisions_per_particle[-1] / tr.s[-1]
    assert rate == pytest.approx(tr.meta["collisions_per_s_enskog"], rel=0.3)
    # unwrapped positions move continuously (no jumps of a box length)
    dx = np.diff(tr.pos, axis=0)
    assert np.max(np.abs(dx)) < 0.5 * tr.meta["box_length"]
    assert set(tr.monitors) == {"transverse_ratio", "structure_factor_kmin"}
    assert 0.2 < np.mean(tr.monitors["transverse_ratio"]) < 5
    assert tr.meta["max_overlap_fraction"] < sc.lammps.overlap_max
    assert tr.meta["wall_s"] > 0 and tr.meta["cpu_s"] > 0


def test_run_samples_only_what_is_observed(make_scene):
    sc = make_scene(SOFT, s_equilibrate=0.05, s_max=0.1, lammps={"tc_over_tau": 5e-3},
                observables=["vacf"])
    tr = run(sc)
    assert tr.pos is None and tr.vel.shape == (sc.n_samples, sc.n_tracers, sc.dim)
    assert tr.monitors == {}


def test_run_replicas_differ_and_repeat(make_scene):
    sc = make_scene(SOFT, s_equilibrate=0.05, s_max=0.1, lammps={"tc_over_tau": 5e-3})
    a, b, c = run(sc, replica=0), run(sc, replica=1), run(sc, replica=0)
    assert not np.allclose(a.vel, b.vel)
    np.testing.assert_allclose(a.vel, c.vel)


def test_homogeneity_monitors_synthetic():
    from granlmp.analysis.homogeneity import homogeneity_monitors

    rng = np.random.default_rng(3)
    n, L, reps = 1000, 10.0, 40
    m = np.ones(n)
    # uncorrelated positions and velocities: both have mean 1; one configuration has
    # std 1/sqrt(6) (sum of 6 exponential terms) and 1/sqrt(3); test the mean of 40
    hs = [homogeneity_monitors(rng.random((n, 3)) * L, rng.normal(size=(n, 3)), m, L)
          for _ in range(reps)]
    tr = np.array([h["transverse_ratio"] for h in hs])
    sk = np.array([h["structure_factor_kmin"] for h in hs])
    assert abs(tr.mean() - 1.0) < 4 * (1 / math.sqrt(6)) / math.sqrt(reps)
    assert abs(sk.mean() - 1.0) < 4 * (1 / math.sqrt(3)) / math.sqrt(reps)
    x = rng.random((n, 3)) * L
    v = rng.normal(size=(n, 3))
    # a shear wave v_y = 3 sin(2 pi x/L) dominates the transverse current
    v2 = v.copy()
    v2[:, 1] += 3.0 * np.sin(2 * np.pi * x[:, 0] / L)
    assert homogeneity_monitors(x, v2, m, L)["transverse_ratio"] > 50
    # all particles in one slab: S(k_min) of order N
    x3 = x.copy()
    x3[:, 0] = 0.1 * x3[:, 0]
    assert homogeneity_monitors(x3, v, m, L)["structure_factor_kmin"] > 0.1 * n


def test_gran_hooke_with_impurities_switches_to_granular(make_scene):
    from granlmp import SceneWarning

    imp = dict(kind="impurity", count=2, mass_ratio=2.0)
    assert design(make_scene(SOFT, tracers=imp)).pair_style == "granular"
    with pytest.warns(SceneWarning, match="lammps.pair_style"):
        ds = design(make_scene(SOFT, tracers=imp, lammps={"pair_style": "gran/hooke"}))
    assert ds.pair_style == "granular" and ds.notes


def test_discrete_contact_duration(make_scene):
    from granlmp.lammps.contact import verlet_collision

    # the Verlet contact is a little shorter than t_c, first order in dt/t_c
    d_fine = np.mean(verlet_collision(0.9, 1e-3)[1])
    d_coarse = np.mean(verlet_collision(0.5, 0.05)[1])
    assert abs(d_fine - 1.0) < 1e-3
    assert 0.97 < d_coarse < 0.99
    ds = design(make_scene(SOFT, alpha=0.5))
    assert ds.pairs[0].tc_discrete == pytest.approx(
        ds.tc * np.mean(verlet_collision(ds.pairs[0].e_lammps, ds.scene.lammps.dt_over_tc)[1]))
