"""The box term of D*: lattice sums, the Yeh-Hummer limit, the cooling state, the product."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from lattice_sums import direct_difference

from granlmp.scene import Scene
from granlmp.theory import D_star, instability_lengths, omega1_star
from granlmp.theory.finite_size import (
    XI_CUBIC,
    box_corrected,
    box_difference,
    box_term,
    direct_inverse_square,
    ewald_inverse_square,
    finite_size_term,
    hydro,
    shear_pole,
    window_weights,
    yeh_hummer_shift,
    yeh_hummer_xi,
)

PF_ELASTIC = 0.5 * math.pi / 6.0  # n sigma^3 = 0.5


# ------------------------------------------------------------------ lattice sums
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("delta", [0.05, 0.02])
def test_ewald_sum_matches_direct_lattice_sum(dim: int, delta: float) -> None:
    # the brute-force sum (every vector, transverse projector, Gaussian regulator) differs
    # from the limit only by exp(-pi^2/delta) and the truncation exp(-40): far below 1e-9
    assert direct_inverse_square(dim, delta) == pytest.approx(ewald_inverse_square(dim),
                                                              abs=1e-9)


def test_yeh_hummer_constant() -> None:
    # Yeh & Hummer quote xi to 6 decimals
    assert abs(yeh_hummer_xi() - XI_CUBIC) < 5e-7


def test_static_elastic_term_is_yeh_hummer() -> None:
    h = hydro(3, PF_ELASTIC, 1.0, 0.0873)
    for L in (8.0, 20.0, 60.0):
        assert box_term(h, L) == pytest.approx(-yeh_hummer_shift(h, L), rel=1e-10)
    # as published (eta alone) the shift is larger by (eta + rho D)/eta
    r = yeh_hummer_shift(h, 10.0, with_tracer=False) / yeh_hummer_shift(h, 10.0)
    assert r == pytest.approx((h.eta + h.n * h.D) / h.eta, rel=1e-12)


def test_window_weights_are_least_squares_slopes() -> None:
    ds, win = 0.05, (1.0, 7.0)
    t = np.arange(win[0], win[1] + 0.5 * ds, ds)
    rates = np.array([0.01, 0.3, 2.0, 10.0])
    ref = [1.0 + np.polyfit(t, np.exp(-g * t), 1)[0] / g for g in rates]
    assert window_weights(rates, win, ds) == pytest.approx(ref, rel=1e-9, abs=1e-12)


def _direct_difference(h, L1: float, L2: float, win_s, ds_s: float, eps: float) -> float:
    return direct_difference(h, 3, L1, L2, win_s, ds_s, eps)


def test_k_sum_against_direct_evaluation_cooling_state() -> None:
    h = hydro(3, 0.1, 0.8, 0.147)
    L1, L2 = 0.5 * h.L_shear, 0.8 * h.L_shear
    f1 = _direct_difference(h, L1, L2, (2.0, 20.0), 0.2, 0.2)
    f2 = _direct_difference(h, L1, L2, (2.0, 20.0), 0.2, 0.1)
    extrapolated = 2 * f2 - f1  # the regulator's error is linear in eps
    # after one Richardson step the O(eps^2) rest is a small fraction of the first step
    assert box_difference(h, L1, L2, (2.0, 20.0), 0.2) == pytest.approx(
        extrapolated, abs=0.1 * abs(f2 - f1))


def test_d2_difference_is_the_logarithm() -> None:
    h = hydro(2, 0.3, 1.0, 0.1)
    d = box_difference(h, 40.0, 20.0)
    expected = h.to_star(math.log(2.0) / (4 * math.pi * (h.eta + h.n * h.D)))
    assert d == pytest.approx(expected, rel=1e-9)


# ---------------------------------------------------------------- cooling state
def test_L_shear_matches_instability_module() -> None:
    for a in (0.9, 0.8, 0.5):
        h = hydro(3, 0.1, a, 0.1)
        assert h.L_shear == pytest.approx(instability_lengths(3, 0.1, a)["shear"], rel=1e-12)


def test_sign_and_growth_near_L_shear() -> None:
    h = hydro(3, 0.1, 0.8, D_star(3, 0.1, 0.8))
    xs = [0.6, 0.75, 0.85, 0.95, 0.99, 0.995]
    terms = [box_term(h, x * h.L_shear, (2.0, 20.0)) for x in xs]
    assert all(t > 0 for t in terms)  # the enhancement beats the 1/L deficit
    assert all(b > a for a, b in zip(terms, terms[1:], strict=False))
    # one pole: A(k_min) = 1/(1 - x^2) at the six smallest wavevectors
    r1, r2 = [(1 - x * x) * t for x, t in zip(xs[-2:], terms[-2:], strict=True)]
    assert r2 == pytest.approx(r1, rel=0.05)
    # and its residue is the closed form of the six smallest wavevectors (long window)
    for x in (0.995, 0.999):
        t = box_term(h, x * h.L_shear)
        assert t == pytest.approx(shear_pole(h, x * h.L_shear), rel=0.2 * (1 - x * x) / 0.01)
    # small boxes: the elastic-like deficit, negative
    assert box_term(h, 0.3 * h.L_shear, (2.0, 20.0)) < 0
    with pytest.raises(ValueError, match="L_shear"):
        box_term(h, 1.01 * h.L_shear)


def test_elastic_limit_is_continuous() -> None:
    h1 = hydro(3, 0.1, 1.0, 0.12)
    h2 = hydro(3, 0.1, 0.99999, 0.12)
    assert box_term(h2, 15.0, (2.0, 20.0)) == pytest.approx(box_term(h1, 15.0, (2.0, 20.0)),
                                                           rel=1e-3)


# ---------------------------------------------------------------- the product
def _scene(**kw) -> Scene:
    d = {"dim": 3, "n_particles": 1000, "reduced_density": 0.5, "alpha": 1.0,
         "s_max": 6.0, "sample_interval": 0.1, "s_equilibrate": 1.0}
    d.update(kw)
    return Scene.from_dict(d, warn=False)


def test_finite_size_term_scene() -> None:
    sc = _scene()
    rel, err = finite_size_term(sc, D_star=0.0873, D_star_err=0.0003)
    assert rel < 0 and 0 < err < abs(rel)
    h = hydro(3, sc.packing_fraction, 1.0, 0.0873)
    lo, hi = 5.0 / omega1_star(3, sc.packing_fraction, 1.0), sc.s_max / 3
    if lo > 0.7 * hi:
        lo = 0.5 * hi
    assert rel == pytest.approx(box_term(h, sc.box_length, (lo, hi), 0.1) / 0.0873, rel=1e-9)
    assert finite_size_term(Scene.from_dict({"dim": 2, "n_particles": 500,
                                             "packing_fraction": 0.3, "alpha": 1.0},
                                            warn=False)) is None
    big = Scene.from_dict({"dim": 3, "n_particles": 3000, "packing_fraction": 0.1,
                           "alpha": 0.8}, warn=False)  # L > L_shear
    assert finite_size_term(big) is None


def test_box_corrected_elastic_only() -> None:
    sc = _scene()
    v, e = box_corrected(sc, 0.0873, 0.0003, (2.0, 20.0))
    h = hydro(3, sc.packing_fraction, 1.0, 0.0873)
    assert v == pytest.approx(0.0873 - box_term(h, sc.box_length, (2.0, 20.0), 0.1), rel=1e-12)
    assert v > 0.0873 and e >= 0.0003
    hcs = Scene.from_dict({"dim": 3, "n_particles": 500, "packing_fraction": 0.1,
                           "alpha": 0.9}, warn=False)
    assert box_corrected(hcs, 0.13, 0.001, (2.0, 20.0)) is None


def test_results_json_carries_box_corrected(tmp_path) -> None:
    from granlmp.workflow.run import run_scene
    from granlmp.workflow.summary import _box_corrected

    res = run_scene(_scene(n_particles=300), "edmd", tmp_path / "el", progress=False,
                    plots=False)
    assert res["D_einstein_box_corrected"] > res["D_einstein"]
    assert res["D_einstein_box_corrected_err"] >= res["D_einstein_err"]
    saved = json.loads((tmp_path / "el" / "results_edmd.json").read_text())
    assert saved["D_einstein_box_corrected"] == res["D_einstein_box_corrected"]
    hcs = Scene.from_dict({"dim": 3, "n_particles": 200, "packing_fraction": 0.1,
                           "alpha": 0.9}, warn=False)
    assert _box_corrected(hcs, 0.13, 0.001, [2.0, 6.0]) == {
        "D_einstein_box_corrected": None, "D_einstein_box_corrected_err": None}


def test_cli_box_series(tmp_path) -> None:
    from granlmp.cli import main

    p = tmp_path / "s.toml"
    p.write_text('dim = 3\nn_particles = 400\npacking_fraction = 0.1\nalpha = 1.0\n'
                 's_max = 4.0\ns_equilibrate = 0.5\nsample_interval = 0.1\nn_replicas = 1\n')
    assert main(["run", str(p), "--box-series", "1", "--out", str(tmp_path / "o")]) == 2
    assert main(["run", str(p), "--box-series", "2", "--quiet", "--out",
                 str(tmp_path / "o")]) == 0


# ---------------------------------------------------------- measured, two boxes
@pytest.mark.slow
def test_measured_two_box_difference_elastic(tmp_path) -> None:
    """N = 300 against N = 1000 at n sigma^3 = 0.5: the measured difference of D* lies
    within 3 combined standard errors (replica spread and the prediction's uncertainty)
    of the predicted box difference (3.5% of D*, about 4 sigma from zero)."""
    from granlmp.workflow.box_series import measure_box

    win = (2.0, 10.0)
    base = {"dim": 3, "reduced_density": 0.5, "alpha": 1.0, "s_equilibrate": 2.0,
            "s_max": 30.0, "sample_interval": 0.2, "observables": ["msd"]}
    m = [measure_box(Scene.from_dict({**base, "n_particles": n, "n_replicas": r},
                                     warn=False), tmp_path / f"N{n}", win)
         for n, r in ((300, 32), (1000, 10))]
    D = 0.5 * (m[0].D + m[1].D)
    h = hydro(3, PF_ELASTIC, 1.0, D)
    pred = box_difference(h, m[0].scene.box_length, m[1].scene.box_length, win, 0.2)
    meas = m[0].D - m[1].D
    pred_err = 0.05 * abs(pred)  # eta to 5% (TRANSPORT_UNCERTAINTY)
    sigma = math.sqrt(m[0].D_err**2 + m[1].D_err**2 + pred_err**2)
    assert pred < 0
    assert abs(meas - pred) < 3 * sigma, (meas, pred, sigma)


def test_fit_box_law_recovers_amplitude() -> None:
    from granlmp.workflow.box_series import BoxPoint, fit_box_law

    rng = np.random.default_rng(3)
    b = np.array([-0.009, -0.006, -0.004, -0.002, -0.001])
    err = np.full(5, 2e-4)
    D = 0.093 + 1.3 * b + rng.normal(0, 2e-4, 5)
    pts = [BoxPoint(n_particles=100 * (i + 1), box_length=10.0 + i, L_over_L_shear=None,
                    D=float(D[i]), D_err=float(err[i]), fit_range=(2.0, 20.0),
                    box_term=float(b[i]), box_term_err=0.0) for i in range(5)]
    s = fit_box_law(pts, has_limit=True)
    assert abs(s.amplitude - 1.3) < 4 * s.amplitude_err
    assert abs(s.D_inf - 0.093) < 4 * s.D_inf_err
    assert fit_box_law(pts, has_limit=False).D_inf is None


@pytest.mark.slow
def test_study_script_quick_json(tmp_path) -> None:
    import pathlib
    import subprocess
    import sys

    script = pathlib.Path(__file__).resolve().parents[1] / "benchmarks" / "study_finite_size.py"
    r = subprocess.run([sys.executable, str(script), "--states", "elastic", "a0.8", "--quick",
                        "--json", "--no-figures", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=1800)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    for st in ("elastic", "a0.8"):
        rows = out[st]["rows"]
        assert len(rows) == 2 and all(row["D"] > 0 for row in rows)
        assert rows[0]["diff_predicted"] == 0.0
    assert out["elastic"]["rows"][1]["diff_predicted"] > 0  # the larger box has larger D*
