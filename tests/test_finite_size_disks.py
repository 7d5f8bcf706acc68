"""The box effect for disks (d = 2): the lattice sum's logarithm, the windowed mode sum
against a brute-force evaluation, and (slow) one measured two-box difference."""

from __future__ import annotations

import math

import numpy as np
import pytest
from lattice_sums import direct_difference

from granlmp.scene import Scene
from granlmp.theory.finite_size import box_difference, box_mode_sum, hydro

PHI = 0.35


def _regulated_sum(L: float, eps: float) -> float:
    """(1/V) sum_{k != 0} (1 - k_x^2/k^2) exp(-eps k^2)/k^2 over every vector of the
    square lattice of side L (no shells, no Ewald): the box's elastic mode sum."""
    k0 = 2 * math.pi / L
    M = int(math.ceil(math.sqrt(40.0 / eps) / k0))
    r = np.arange(-M, M + 1, dtype=float)
    nx, ny = np.meshgrid(r, r, indexing="ij")
    m = nx**2 + ny**2
    ok = m > 0
    k2 = m[ok] * k0**2
    return float(np.sum((1 - nx[ok] ** 2 / m[ok]) * np.exp(-eps * k2) / k2) / L**2)


def test_lattice_sum_grows_as_log_L_over_4_pi() -> None:
    # at a fixed physical cutoff the sum grows by ln(L2/L1)/(4 pi); the regulator leaves
    # a rest eps/(2 L^2) per box (the heat-kernel term): 8.5e-4 of the (20, 40) slope
    eps = 0.05
    for L1, L2 in ((20.0, 40.0), (40.0, 160.0)):
        slope = (_regulated_sum(L2, eps) - _regulated_sum(L1, eps)) / math.log(L2 / L1)
        assert slope == pytest.approx(1 / (4 * math.pi), rel=2e-3)


def test_static_mode_sum_matches_the_direct_lattice_sum() -> None:
    # box_mode_sum (elastic, no window) is (1/V) sum w/((nu + D) k^2), continuum removed;
    # the direct sum's rest is exactly 4 pi^2 eps/L^2 * (1/2)/(4 pi^2) (heat-kernel term)
    h = hydro(2, PHI, 1.0, 0.16)
    eps = 0.05
    for L1, L2 in ((15.0, 30.0), (30.0, 90.0)):
        direct = (_regulated_sum(L2, eps) - eps / (2 * L2**2)) \
            - (_regulated_sum(L1, eps) - eps / (2 * L1**2))
        theory = (box_mode_sum(h, L2) - box_mode_sum(h, L1)) * (h.nu + h.D)
        assert theory == pytest.approx(direct, rel=1e-8)


def _direct_difference(h, L1: float, L2: float, win_s, ds_s: float, eps: float) -> float:
    return direct_difference(h, 2, L1, L2, win_s, ds_s, eps)


@pytest.mark.parametrize("alpha", [1.0, 0.9])
def test_windowed_difference_against_direct_evaluation(alpha: float) -> None:
    h = hydro(2, PHI, alpha, 0.16)
    win, ds = (10.0, 100.0), 0.5
    L1, L2 = (15.0, 60.0) if alpha == 1.0 else (0.5 * h.L_shear, 0.85 * h.L_shear)
    f1 = _direct_difference(h, L1, L2, win, ds, 0.2)
    f2 = _direct_difference(h, L1, L2, win, ds, 0.1)
    extrapolated = 2 * f2 - f1  # the regulator's error is linear in eps
    assert box_difference(h, L1, L2, win, ds) == pytest.approx(
        extrapolated, abs=0.1 * abs(f2 - f1))


def test_window_stops_the_logarithm() -> None:
    # boxes whose slowest mode relaxes well inside the window follow the static log;
    # boxes much larger than sqrt((nu + D) s_hi) add almost nothing over the window
    h = hydro(2, PHI, 1.0, 0.16)
    win = (10.0, 100.0)
    static = box_difference(h, 20.0, 10.0)
    assert box_difference(h, 20.0, 10.0, win, 0.5) == pytest.approx(static, rel=0.02)
    far = box_difference(h, 1000.0, 500.0, win, 0.5)
    assert 0 < far < 0.01 * box_difference(h, 1000.0, 500.0)


@pytest.mark.slow
def test_measured_two_box_difference_of_elastic_disks(tmp_path) -> None:
    """N = 100 and 400 elastic disks: the measured D*(400) - D*(100) against the windowed
    prediction, within three standard errors of the replica spread."""
    from granlmp.workflow.box_series import measure_box

    win = (10.0, 100.0)
    meas = []
    for n, reps in ((100, 120), (400, 30)):
        sc = Scene.from_dict({"dim": 2, "n_particles": n, "packing_fraction": PHI,
                              "alpha": 1.0, "s_equilibrate": 5.0, "s_max": 300.0,
                              "sample_interval": 0.5, "n_replicas": reps,
                              "observables": ["msd"], "seed": 11}, warn=False)
        meas.append((sc, measure_box(sc, tmp_path / f"N{n}", win)))
    (s1, m1), (s2, m2) = meas
    h = hydro(2, PHI, 1.0, 0.5 * (m1.D + m2.D))
    predicted = box_difference(h, s2.box_length, s1.box_length, win, 0.5)
    measured = m2.D - m1.D
    err = math.hypot(m1.D_err, m2.D_err)
    assert measured == pytest.approx(predicted, abs=3 * err)
    assert err < 0.3 * predicted  # the test resolves the difference


@pytest.mark.slow
def test_study_script_disk_mode_quick(tmp_path) -> None:
    import json
    import pathlib
    import subprocess
    import sys

    script = pathlib.Path(__file__).resolve().parents[1] / "benchmarks" / "study_finite_size.py"
    r = subprocess.run([sys.executable, str(script), "--states", "disks", "--quick", "--json",
                        "--no-figures", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=1800)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)["disks"]
    rows = out["rows"]
    assert len(rows) == 2 and rows[0]["diff_predicted"] == 0.0
    # the larger box: windowed prediction positive and below the static logarithm
    assert 0 < rows[1]["diff_predicted"] < rows[1]["diff_static"]
    assert out["summary"]["D_inf_fit"] is None  # no infinite-box limit in d = 2
