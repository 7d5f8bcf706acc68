"""Both engines on one small scene: they agree with each other and, dilute, with theory."""

import math

import pytest

from granlmp.scene import Scene
from granlmp.workflow.run import run_scene

pytestmark = pytest.mark.slow  # both engines on one Scene, long enough for 5%


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    sc = Scene.from_dict({"dim": 3, "n_particles": 400, "packing_fraction": 0.03,
                          "alpha": 0.95, "s_equilibrate": 2.0, "s_max": 10.0,
                          "sample_interval": 0.02, "seed": 11, "n_replicas": 1,
                          "lammps": {"tc_over_tau": 3e-3}}, warn=False)
    out = tmp_path_factory.mktemp("agree")
    return {e: run_scene(sc, e, out, progress=False, plots=False) for e in ("edmd", "lammps")}


@pytest.mark.parametrize("key", ["D_einstein", "D_green_kubo"])
def test_engines_agree_within_combined_error(results, key):
    a, b = results["edmd"], results["lammps"]
    comb = math.hypot(a[f"{key}_err"], b[f"{key}_err"])
    assert abs(a[key] - b[key]) < 3 * comb, (a[key], b[key], comb)


@pytest.mark.parametrize("engine", ["edmd", "lammps"])
def test_dilute_nearly_elastic_agrees_with_enskog(results, engine):
    r = results[engine]
    d_ref = r["D_theory_enskog"]
    # Correlated-collision (ring) corrections are a few percent at eta = 0.03; allow 5%
    # on top of three standard errors.
    assert abs(r["D_einstein"] - d_ref) < 3 * r["D_einstein_err"] + 0.05 * d_ref
    assert abs(r["phi_measured"] - 1.0) < 0.02
    zt = r["theory"]["zeta_a2"]
    assert abs(r["zeta_measured"] - zt) < 3 * r["zeta_measured_err"] + 0.03 * zt
