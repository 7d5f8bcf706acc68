"""granlmp plan: predicted error and CPU against an achieved run, and bad arguments."""

from __future__ import annotations

import math

import pytest

from granlmp.cli import main
from granlmp.scene import SceneError
from granlmp.workflow.plan import PlanRules, plan
from granlmp.workflow.run import run_scene

# 32 probe replicas and 32 planned ones: each bar is known to 1/sqrt(2 * 31) = 13%, so the
# ratio predicted/achieved of the statistical term has a log-spread of 0.18 and a
# factor 1.5 (log 0.41) is a 2.3-sigma bound
RULES = PlanRules(n_max=250, min_replicas=32, probe_replicas=32)


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("GRANLMP_CACHE_DIR", str(tmp_path / "cache"))


@pytest.mark.slow
@pytest.mark.parametrize("eta, alpha", [(0.1, 0.9), (0.25, 0.7)])
def test_predicted_error_matches_the_run(tmp_path, eta, alpha):
    p = plan(3, eta, alpha, target_error=0.2, rules=RULES)
    assert p.scene.n_replicas == 32 and p.probe.seed != p.scene.seed
    res = run_scene(p.scene, "edmd", tmp_path / "run", progress=False)
    got = res["error_budget"]
    pred = p.error_budget
    assert 1 / 1.5 < got["statistical"] / pred.statistical < 1.5
    assert 1 / 1.5 < got["total"] / p.predicted_rel_error < 1.5
    # CPU predictions are timings (benchmarks, not tests): the demo report sets the
    # engine CPU predicted beside measured


def test_unreachable_target_says_so_and_gives_the_floor():
    # at packing 0.25, alpha = 0.7 the fit-window drift alone is several percent (probe)
    p = plan(3, 0.25, 0.7, target_error=0.001, rules=PlanRules(probe_replicas=8))
    assert not p.reachable
    assert p.best_reachable_error is not None and p.best_reachable_error > 0.001
    assert p.predicted_rel_error >= p.best_reachable_error
    assert any("floor" in n for n in p.notes)


@pytest.mark.parametrize("args, field", [
    (["--target-error", "0"], "target_error"),
    (["--target-error", "1.5"], "target_error"),
    (["--target-error", "nan"], "target_error"),
    (["--target-error", "0.01", "--alpha", "1.5"], "alpha"),
    (["--target-error", "0.01", "--eta", "0.6"], "packing_fraction"),
    (["--target-error", "0.01", "--mass-ratio", "0"], "tracers.mass_ratio"),
    (["--target-error", "0.01", "--alpha0", "-1"], "tracers.alpha0"),
])
def test_bad_arguments_exit_2_naming_the_field(args, field, capsys):
    base = ["plan", "--dim", "3", "--eta", "0.1", "--alpha", "0.9"]
    # later options override the base ones (argparse keeps the last)
    assert main(base + args) == 2
    err = capsys.readouterr().err
    assert field in err and "Traceback" not in err


def test_bad_engine_and_target_raise_scene_error():
    with pytest.raises(SceneError, match="engine"):
        plan(3, 0.1, 0.9, target_error=0.01, engine="gromacs")
    with pytest.raises(SceneError, match="target_error"):
        plan(3, 0.1, 0.9, target_error=math.inf)


def test_collisions_per_unit_s_is_what_the_engine_counts():
    from granlmp.edmd import run
    from granlmp.scene import Scene
    from granlmp.workflow.cost_model import collisions_per_unit_s

    sc = Scene.from_dict({"dim": 3, "n_particles": 400, "packing_fraction": 0.25,
                          "alpha": 0.9, "s_equilibrate": 1.0, "s_max": 4.0,
                          "sample_interval": 0.5, "n_replicas": 1}, warn=False)
    c = run(sc).collisions_per_particle
    # 400 particles x 4 s x ~10 collisions: the count's Poisson scatter is below 0.5%,
    # chi (Carnahan-Starling) is good to ~1% at packing 0.25
    assert (c[-1] - c[0]) / sc.s_max == pytest.approx(collisions_per_unit_s(3, 0.25), rel=0.03)


def test_cost_model_cache_records_probe_date_and_machine(tmp_path):
    import json
    import platform

    from granlmp.workflow.cost_model import CACHE_FILE, cache_dir, cost_model

    path = cache_dir() / CACHE_FILE
    path.parent.mkdir(parents=True)
    stale = {"edmd-3d": {"engine": "edmd", "dim": 3, "c0": 9.0, "c_work": 9.0,
                         "c_sample": 9.0, "c_analysis": 9.0, "c_io": 9.0, "c_post0": 9.0,
                         "calibrated": "2000-01-01T00:00:00+00:00", "machine": "elsewhere",
                         "cpu": "other", "code_version": "0"}}
    path.write_text(json.dumps(stale))
    m = cost_model("edmd")             # another machine: recalibrated here
    assert m.machine == platform.node() and m.c_work < 1e-3 and m.calibrated[:4] != "2000"
    cached = json.loads(path.read_text())["edmd-3d"]
    assert cached["machine"] == platform.node() and cached["calibrated"] == m.calibrated
    assert cost_model("edmd") == m     # and reused, not recalibrated
