"""granlmp plan: predicted error and CPU against an achieved run, and bad arguments."""

from __future__ import annotations

import math

import pytest

import granlmp.workflow.plan as plan_mod
from granlmp.cli import main
from granlmp.scene import SceneError
from granlmp.workflow.plan import PlanRules, plan
from granlmp.workflow.run import run_scene

RULES = PlanRules(n_max=250, min_replicas=32, probe_replicas=32)
#: small and fast: the plans of the dilute and 2D states below in a few CPU seconds
FAST = PlanRules(n_max=300, min_replicas=8, probe_replicas=8, max_probe_replicas=16,
                 s_max_factors=(1.0,))


def ratio_bound(n_probe: int, n_run: int, k: float = 3.0) -> float:
    """A k-sigma bound on predicted/achieved of a replica-spread error: each bar is known to
    1/sqrt(2 (n - 1)) relative (chi distribution), so the log of the ratio has the spread
    sqrt(1/(2(n_probe - 1)) + 1/(2(n_run - 1))) (0.18 for 32 and 32: a factor 1.71)."""
    return math.exp(k * math.sqrt(1 / (2 * (n_probe - 1)) + 1 / (2 * (n_run - 1))))


@pytest.fixture(autouse=True, scope="module")
def _cache(tmp_path_factory):
    """One planner cache for the module: the cost models are calibrated once (probes are
    cached by Scene, so sharing changes no result)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("GRANLMP_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
        yield


def _check_against_run(p, tmp_path, cpu_factor: float | None = None) -> dict:
    """Run the plan's Scene and compare: the statistical term and the total within the
    3-sigma ratio bound of the two replica counts; the engine CPU (process time of the
    replicas, what the cost model predicts) within ``cpu_factor`` when given."""
    assert p.probe.seed != p.scene.seed  # other replicas than the probe's
    res = run_scene(p.scene, p.engine, tmp_path / "run", progress=False, plots=False)
    got = res["error_budget"]
    bound = ratio_bound(p.probe.n_replicas, p.scene.n_replicas)
    assert 1 / bound < got["statistical"] / p.error_budget.statistical < bound
    assert 1 / bound < got["total"] / p.predicted_rel_error < bound
    if cpu_factor is not None:
        pred = p.cost[p.engine].engine_s
        assert 1 / cpu_factor < res["cpu_s"] / pred < cpu_factor, (res["cpu_s"], pred)
    return res


@pytest.mark.slow
@pytest.mark.parametrize("eta, alpha", [(0.1, 0.9), (0.25, 0.7)])
def test_predicted_error_matches_the_run(tmp_path, eta, alpha):
    p = plan(3, eta, alpha, target_error=0.2, rules=RULES)
    assert p.scene.n_replicas == 32
    # the engine CPU: a loose factor 5 (the cost model is a fit of six short runs on
    # a shared machine; process time, so another job's load does not enter)
    _check_against_run(p, tmp_path, cpu_factor=5.0)


def test_predicted_error_matches_a_small_run(tmp_path):
    # 16 probe and 16 planned replicas: the 3-sigma bound is a factor 2.17
    rules = PlanRules(n_max=150, min_replicas=16, probe_replicas=16, s_max_factors=(1.0,))
    p = plan(3, 0.1, 0.9, target_error=0.3, rules=rules)
    assert p.scene.n_replicas == 16
    _check_against_run(p, tmp_path)


@pytest.fixture
def fast_rules(monkeypatch):
    """`granlmp plan` with the FAST rules (the CLI takes the module's defaults)."""
    monkeypatch.setitem(plan_mod.plan.__kwdefaults__, "rules", FAST)


@pytest.mark.parametrize("args", [
    ["--dim", "3", "--packing-fraction", "0.005", "--alpha", "0.9"],
    ["--dim", "3", "--packing-fraction", "0.01", "--alpha", "0.8", "--alpha0", "0.9",
     "--mass-ratio", "5", "--size-ratio", "2"],
    ["--dim", "2", "--packing-fraction", "0.2", "--alpha", "0.9"],
    ["--dim", "2", "--packing-fraction", "0.1", "--alpha", "0.7"],
    ["--dim", "2", "--packing-fraction", "0.3", "--alpha", "1"],
])
def test_event_driven_plan_succeeds_dilute_and_in_2d(args, fast_rules, capsys):
    assert main(["plan", *args, "--target-error", "0.05", "--engine", "edmd"]) == 0
    out = capsys.readouterr().out
    assert "plan for d = " in out and "predicted CPU edmd" in out


def test_a_lammps_refusal_never_blocks_an_event_driven_plan(fast_rules, monkeypatch):
    from granlmp.lammps import LammpsSettingsError

    def refuse(scene):
        raise LammpsSettingsError("lammps.dt_over_tc", "refused on purpose")

    monkeypatch.setattr("granlmp.lammps.run_design.design", lambda scene, *a, **k: refuse(scene))
    p = plan(2, 0.2, 0.9, target_error=0.05, engine="edmd")
    assert "edmd" in p.cost and "lammps" not in p.cost
    assert any("not a valid lammps run" in n for n in p.notes)
    with pytest.raises(LammpsSettingsError, match="lammps.dt_over_tc"):
        plan(2, 0.2, 0.9, target_error=0.05, engine="lammps")


def test_a_window_beyond_the_cpu_cap_is_reported_not_quoted(capsys):
    # m0/m = 1000: omega1* ~ 1.5e-4, a diffusive window needs s_max ~ 2.6e5
    p = plan(3, 0.01, 0.9, mass_ratio=1000.0, target_error=0.05)
    assert not p.reachable and p.probe is None and math.isnan(p.predicted_rel_error)
    assert p.to_dict()["predicted_rel_error"] is None
    assert any("probe_cpu_cap_s" in n for n in p.notes)
    assert main(["plan", "--dim", "3", "--packing-fraction", "0.01", "--alpha", "0.9",
                 "--mass-ratio", "1000", "--target-error", "0.05"]) == 0
    out = capsys.readouterr().out
    assert "NOT reachable" in out and "not probed" in out


def test_unresolved_drift_is_not_a_floor():
    from granlmp.analysis.budget import ErrorBudget

    budget = ErrorBudget(statistical=0.01, statistical_uncertainty=0.2, notes={})
    probe = plan_mod.Probe(n_replicas=16, D_einstein=0.1, rel_sd_replica=0.1,
                           budget=budget, drift=0.0269, drift_err=0.0691,
                           fit_range=[1.0, 5.0], cpu_s=0.0, seed=plan_mod.PROBE_SEED)
    assert not probe.drift_resolved()
    assert plan_mod.systematic_floor(probe, "edmd", 0.01) == 0.0
    # counted at its error scaled to the run while the run cannot resolve a 1% drift...
    assert probe.window_term(0.01, 2.0, 64) == pytest.approx(0.0691 / 2)
    # ... and not once it can (2 x 0.0691 sqrt(16/B) <= 1% from B = 3056)
    assert probe.window_term(0.01, 2.0, 3056) == 0.0
    resolved = plan_mod.Probe(**{**probe.__dict__, "drift": 0.2})
    assert plan_mod.systematic_floor(resolved, "edmd", 0.01) == pytest.approx(0.2)


@pytest.mark.slow
@pytest.mark.parametrize("dim, eta, alpha", [(3, 0.005, 0.9), (3, 0.01, 0.9), (2, 0.2, 0.9)])
def test_event_driven_plan_run_achieves_its_prediction(tmp_path, dim, eta, alpha):
    rules = PlanRules(n_max=400, min_replicas=16, probe_replicas=16)
    p = plan(dim, eta, alpha, target_error=0.1, rules=rules)
    _check_against_run(p, tmp_path)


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


def test_cost_model_cache_records_probe_date_and_machine(tmp_path, monkeypatch):
    import json
    import platform

    from granlmp.workflow.cost_model import CACHE_FILE, cache_dir, cost_model

    monkeypatch.setenv("GRANLMP_CACHE_DIR", str(tmp_path / "cache"))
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
