"""The engine seam: a small fake engine, registered here and nowhere else, runs through
``granlmp run``, ``compare``, ``sweep``, ``plan`` and the error budget.

The fake engine draws Ornstein-Uhlenbeck tracers (granlmp.analysis.synthetic), whose
D* = phi/(2 omega) is known exactly, declares a ``softness`` term of its own and a
CPU cost exactly proportional to its declared work, so every number it leaves in a
result, a budget or a plan has an independent expected value.
"""

from __future__ import annotations

import json
import math

import pytest

import granlmp.workflow.cost_model as cm
import granlmp.workflow.plan as plan_mod
import granlmp.workflow.plan_probe as probe_mod
from granlmp.analysis import DiffusionAnalysis, ornstein_uhlenbeck_trajectory
from granlmp.analysis.budget import error_budget
from granlmp.cli import main
from granlmp.engines import (
    CostInputs,
    CostProbe,
    SystematicTerm,
    engine_names,
    get_engine,
    register_engine,
    unregister_engine,
)
from granlmp.lammps.hard_sphere_limit import Estimate, HardSphereLimit
from granlmp.scene import Scene, SceneError

#: CPU seconds per unit of declared work: the fake's cost law, for the cost model to find
CPU_PER_WORK = 2e-7
RAW_SOFTNESS, CORRECTED_SOFTNESS = 0.007, 0.002


class OUEngine:
    """Tracers with exponential velocity correlations, D* = phi/(2 omega) exactly."""

    settings_field = None
    hard_spheres = False
    runs_in_mpi_pool = True
    cost_probes = (CostProbe(64, 0.1, 4.0, 0.05, 1.0), CostProbe(128, 0.1, 4.0, 0.05, 1.0),
                   CostProbe(128, 0.1, 8.0, 0.1, 1.0))

    def __init__(self, name: str, omega: float, phi: float = 1.0):
        self.name, self.omega, self.phi = name, omega, phi
        self.runs: list[int] = []

    @property
    def D_exact(self) -> float:
        return self.phi / (2 * self.omega)

    def run(self, scene, replica=0, progress=False, checkpoint=None):
        self.runs.append(replica)
        tr = ornstein_uhlenbeck_trajectory(scene, omega=self.omega, phi=self.phi,
                                           seed=1000 * scene.seed + replica)
        tr.engine, tr.replica = self.name, replica
        cpu = CPU_PER_WORK * self.cost_inputs(scene).work
        tr.meta.update({"wall_s": cpu, "cpu_s": cpu})
        return tr

    def default_workers(self) -> int:
        return 1

    def check_scene(self, scene) -> None:
        if scene.dim != 3:
            raise SceneError("dim", f"{self.name} runs d = 3 only, got {scene.dim}")

    def cost_inputs(self, scene) -> CostInputs:
        # particle-units of s: not a multiple of the model's per-sample column N M
        return CostInputs(work=float(scene.n_total * (scene.s_equilibrate + scene.s_max)),
                          unit="particle-s")

    def systematic_terms(self, scene):
        return (SystematicTerm("softness", RAW_SOFTNESS, "fake raw bias",
                               CORRECTED_SOFTNESS, "fake corrected bias"),)

    def hard_sphere_limit(self, scene, results, method="correction", out=None, force=False,
                          progress=False):
        raw = {"D_einstein": Estimate(results.get("D_einstein"),
                                      results.get("D_einstein_err"))}
        lim = {"D_einstein": Estimate(raw["D_einstein"].value / (1 + RAW_SOFTNESS), None)}
        return HardSphereLimit(method, (0.0,), raw, lim, {"D_einstein": None})


SCENE = {"dim": 3, "n_particles": 300, "packing_fraction": 0.1, "alpha": 0.9,
         "s_max": 20.0, "sample_interval": 0.05, "n_replicas": 4, "seed": 3,
         "tracers": {"count": 100}}


@pytest.fixture
def fakes():
    engines = [register_engine(OUEngine("ou_fast", omega=2.0)),
               register_engine(OUEngine("ou_slow", omega=4.0))]
    yield engines
    for e in engines:
        unregister_engine(e.name)


def _scene_file(tmp_path, **kw):
    sc = Scene.from_dict({**SCENE, **kw}, warn=False)
    path = tmp_path / "scene.toml"
    sc.save(path)
    return sc, path


def _within(value, err, exact):
    # the one-sigma bar is Student-t scaled over 4 replica blocks: 3 of it is the tolerance
    return abs(value - exact) <= 3 * err


def test_registry_lists_and_refuses(fakes):
    assert engine_names()[:2] == ("edmd", "lammps")
    assert {"ou_fast", "ou_slow"} <= set(engine_names())
    assert get_engine("ou_fast") is fakes[0]
    from granlmp import engines

    assert "ou_fast" in engines.ENGINES  # the former constant reads the registry
    with pytest.raises(ValueError, match="already registered"):
        register_engine(OUEngine("edmd", omega=1.0))
    with pytest.raises(ValueError, match="engine: must be one of"):
        get_engine("nope")


def test_run_through_the_cli_writes_the_fake_engines_result(fakes, tmp_path, capsys):
    _, path = _scene_file(tmp_path)
    out = tmp_path / "out"
    rc = main(["run", str(path), "--engine", "ou_fast", "--out", str(out), "--json",
               "--allow-inhomogeneous", "--hard-sphere-limit"])
    assert rc == 0, capsys.readouterr().err
    res = json.loads((out / "results_ou_fast.json").read_text())
    assert res["engine"] == "ou_fast" and fakes[0].runs == [0, 1, 2, 3]
    assert _within(res["D_einstein"], res["D_einstein_err"], fakes[0].D_exact)
    # the budget carries the engine's own term and note, the result its hard-sphere limit
    b = res["error_budget"]
    assert b["softness"] == RAW_SOFTNESS and b["notes"]["softness"] == "fake raw bias"
    assert b["total"] >= RAW_SOFTNESS
    lim = json.loads(capsys.readouterr().out)["hard_sphere_limit"]
    assert lim["limit"]["D_einstein"]["value"] == pytest.approx(
        res["D_einstein"] / (1 + RAW_SOFTNESS))
    # the engine's own check of the Scene: exit 2 naming the field, before any run
    _, bad = _scene_file(tmp_path, dim=2, n_particles=200)
    fakes[0].runs.clear()
    assert main(["run", str(bad), "--engine", "ou_fast", "--out", str(tmp_path / "b")]) == 2
    assert "dim" in capsys.readouterr().err and fakes[0].runs == []


def test_budget_of_a_hard_sphere_engine_has_no_softness(fakes):
    sc = Scene.from_dict(SCENE, warn=False)
    a = DiffusionAnalysis([fakes[0].run(sc, k) for k in range(4)]).run()
    soft = error_budget(a, sc, "ou_fast", terms=fakes[0].systematic_terms(sc))
    hard = error_budget(a, sc, "edmd", terms=get_engine("edmd").systematic_terms(sc))
    assert soft.softness == RAW_SOFTNESS
    assert hard.softness is None and hard.notes["softness"] == "does not apply: hard spheres"
    assert soft.total == pytest.approx(math.hypot(hard.total, RAW_SOFTNESS))


def test_compare_two_fake_engines(fakes, tmp_path, capsys):
    _, path = _scene_file(tmp_path)
    rc = main(["compare", str(path), "--engines", "ou_fast,ou_slow", "--out",
               str(tmp_path / "c"), "--json"])
    assert rc == 0, capsys.readouterr().err
    table = json.loads(capsys.readouterr().out)
    for e in fakes:
        r = table["engines"][e.name]
        assert _within(r["D_einstein"], r["D_einstein_err"], e.D_exact)
    # D* 0.125 against 0.25 with bars of a few percent: far beyond 3 combined sigma
    assert table["D_einstein_difference_sigma"] < -3


def test_sweep_runs_the_fake_engine(fakes, tmp_path):
    import tomli_w

    from granlmp.workflow.sweep import run_sweep

    spec = {"engines": ["ou_fast"], "base": SCENE, "grid": {"alpha": [0.9, 0.7]}}
    p = tmp_path / "sw.toml"
    p.write_text(tomli_w.dumps(spec))
    rows, text = run_sweep(p, out=tmp_path / "sw", executor="serial", progress=False)
    assert [r["engine"] for r in rows] == ["ou_fast", "ou_fast"]
    assert all(_within(r["D_einstein"], r["D_einstein_err"], fakes[0].D_exact) for r in rows)
    assert text.count("| ou_fast |") == 2


def test_plan_reads_the_engines_terms_and_cost(fakes, tmp_path, monkeypatch):
    monkeypatch.setenv("GRANLMP_CACHE_DIR", str(tmp_path / "cache"))
    fake = fakes[0]

    def probe(scene, n_replicas, use_cache):  # the fake's replicas stand in for EDMD's
        sc = scene.replace(n_replicas=n_replicas, seed=probe_mod.PROBE_SEED)
        a = DiffusionAnalysis([fake.run(sc, k) for k in range(n_replicas)]).run()
        r = a.results
        drift, drift_err = probe_mod._drift(a)
        sd1 = r.D_einstein_err * math.sqrt(n_replicas) / probe_mod.t_factor(n_replicas)
        return probe_mod.Probe(n_replicas, r.D_einstein, sd1 / r.D_einstein,
                               error_budget(a, sc, "edmd"), drift, drift_err,
                               list(r.fit_range), 0.0, probe_mod.PROBE_SEED)

    real_calibrate = cm.calibrate

    def calibrate(engine, dim=3):  # only the fake engine is calibrated here
        if engine != fake.name:
            raise RuntimeError("not calibrated in this test")
        return real_calibrate(engine, dim)

    monkeypatch.setattr(probe_mod, "_event_driven_probe", probe)
    monkeypatch.setattr(cm, "calibrate", calibrate)
    monkeypatch.setattr(cm, "POST_PROCESSING_ENGINE", fake.name)
    p = plan_mod.plan(3, 0.1, 0.9, target_error=0.05, engine=fake.name)
    b = p.error_budget
    assert b.softness == CORRECTED_SOFTNESS and b.notes["softness"] == "fake corrected bias"
    floor = math.sqrt(sum(v * v for v in (p.probe.drift, b.finite_size, b.concentration,
                                          CORRECTED_SOFTNESS) if v is not None))
    assert p.best_reachable_error == pytest.approx(floor, rel=1e-12)
    assert b.total <= 0.05
    # the cost model found the fake's law from its declared work
    engine_s = p.cost[fake.name].engine_s
    expect = p.scene.n_replicas * CPU_PER_WORK * fake.cost_inputs(p.scene).work
    assert engine_s == pytest.approx(expect, rel=1e-3)
    assert any("no edmd cost model" in n for n in p.notes)


def test_check_scene_reads_only_the_engines_own_settings():
    # the softest spring the validator allows overlaps beyond lammps.overlap_max at T0;
    # the event-driven engine does not read it
    sc = Scene.from_dict({**SCENE, "lammps": {"tc_over_tau": 0.1}}, warn=False)
    with pytest.raises(SceneError) as err:
        get_engine("lammps").check_scene(sc)
    assert err.value.field == "lammps.tc_over_tau"
    get_engine("edmd").check_scene(sc)
    get_engine("lammps").check_scene(Scene.from_dict(SCENE, warn=False))
