"""The cost model follows the engine: the cell grid's work per collision (width, crossings,
pair tests) against the engine's own grid and counters, the cache's model version, and
(slow) predicted against achieved CPU at dilute and dense states."""

from __future__ import annotations

import json
import math
import platform
import time

import pytest

from granlmp.edmd.engine import build_system
from granlmp.edmd.seam import CROSSING_COST, cell_work
from granlmp.engines import get_engine
from granlmp.scene import Scene


def _scene(dim: int, eta: float, n: int = 1000, **kw) -> Scene:
    return Scene.from_dict({"dim": dim, "n_particles": n, "packing_fraction": eta,
                            "alpha": 0.9, **kw}, warn=False)


@pytest.mark.parametrize("dim, eta", [(3, 0.005), (3, 0.01), (3, 0.05), (3, 0.1), (3, 0.3),
                                      (2, 0.005), (2, 0.05), (2, 0.2), (2, 0.4)])
def test_cell_width_is_the_engines(dim, eta):
    sc = _scene(dim, eta)
    assert cell_work(sc).width == pytest.approx(build_system(sc).cell_width, rel=1e-9)


def test_cell_width_with_a_large_impurity_is_the_engines():
    sc = _scene(3, 0.1, tracers={"kind": "impurity", "count": 2, "size_ratio": 2.0})
    w = cell_work(sc).width
    assert w >= 2.0 and w == pytest.approx(build_system(sc).cell_width, rel=1e-9)


def _counted(sc: Scene, collisions_per_particle: float = 20.0) -> dict[str, float]:
    """Per collision, as the engine counts them after an elastic melt of 5 collisions per
    particle: cell crossings, and pair tests (full 3^d scans and 3^(d-1)-cell slabs of
    n w^d particles a cell)."""
    s = build_system(sc)
    s.set_elastic(True)
    s.advance_collisions(5 * sc.n_total)
    c0 = s.counters()
    s.advance_collisions(int(collisions_per_particle * sc.n_total))
    c = {k: v - c0[k] for k, v in s.counters().items()}
    per_cell = sc.number_density * s.cell_width**sc.dim
    d = sc.dim
    pairs = (c["full_scans"] * 3**d + c["slab_scans"] * 3 ** (d - 1)) * per_cell
    return {"crossings": c["cell_crossings"] / c["collisions"],
            "pair_tests": pairs / c["collisions"]}


@pytest.mark.parametrize("dim, eta", [(3, 0.005), (3, 0.1), (2, 0.01), (2, 0.2)])
def test_crossings_per_collision_are_what_the_engine_counts(dim, eta):
    # 2e4 collisions, two flights each of ~X/2 crossings with an exponential path: the
    # count's relative scatter is about 1/sqrt(4e4) = 0.5%, so 1.5% at 3 sigma; the
    # Enskog mean free path (Carnahan-Starling / Henderson chi) adds up to ~1% at 0.2
    sc = _scene(dim, eta)
    assert cell_work(sc).crossings == pytest.approx(_counted(sc)["crossings"], rel=0.03)


@pytest.mark.parametrize("dim, dilute, dense", [(3, 0.005, 0.1), (2, 0.01, 0.2)])
def test_dilute_over_dense_cost_per_collision_is_the_engines(dim, dilute, dense):
    """The cell work per collision of ``cost_inputs`` (pair-test equivalents: R crossings
    plus pair tests), dilute over dense, against the same sum from the engine's counters.
    The model counts two full scans per collision; the engine does 2.1-2.3 (rescans after
    invalidated events), which moves the ratio by a few percent: 8% allowed."""
    eng = get_engine("edmd")

    def model(sc: Scene) -> float:
        inp = eng.cost_inputs(sc)
        return inp.extra_work[0] / (0.5 * inp.work)  # per collision

    def counted(sc: Scene) -> float:
        c = _counted(sc)
        return CROSSING_COST[dim] * c["crossings"] + c["pair_tests"]

    lo, hi = _scene(dim, dilute), _scene(dim, dense)
    ratio = model(lo) / model(hi)
    assert ratio > 2.5  # dilute collisions cost several dense ones
    assert ratio == pytest.approx(counted(lo) / counted(hi), rel=0.08)


def test_a_cache_of_another_model_version_is_recalibrated(tmp_path, monkeypatch):
    from dataclasses import asdict, replace

    import granlmp.workflow.cost_model as cm

    monkeypatch.setenv("GRANLMP_CACHE_DIR", str(tmp_path))
    here = cm.CostModel(engine="edmd", dim=3, c0=0.0, c_work=1e-7, c_extra=(5e-9,),
                        c_sample=1e-7, c_analysis=0.0, c_io=1e-7, c_post0=0.2,
                        calibrated="2026-01-01T00:00:00+00:00", machine=platform.node(),
                        cpu=cm.cpu_model(), code_version=cm.__version__,
                        model_version=cm.MODEL_VERSION)
    calls = []

    def fake_calibrate(engine: str, dim: int = 3) -> cm.CostModel:
        calls.append(engine)
        return here

    monkeypatch.setattr(cm, "calibrate", fake_calibrate)
    path = tmp_path / cm.CACHE_FILE
    old = replace(here, c_work=9.0, model_version=cm.MODEL_VERSION - 1)
    path.write_text(json.dumps({"edmd-3d": asdict(old)}))
    assert cm.cost_model("edmd") == here and calls == ["edmd"]  # recalibrated
    assert cm.cost_model("edmd") == here and calls == ["edmd"]  # then reused
    assert json.loads(path.read_text())["edmd-3d"]["model_version"] == cm.MODEL_VERSION
    # the layout without a model version (or without c_extra) is recalibrated too
    legacy = {k: v for k, v in asdict(here).items() if k not in ("model_version", "c_extra")}
    path.write_text(json.dumps({"edmd-3d": legacy}))
    assert cm.cost_model("edmd") == here and calls == ["edmd", "edmd"]


@pytest.mark.slow
@pytest.mark.parametrize("dim, eta, n", [(3, 0.005, 2000), (3, 0.25, 1000), (2, 0.01, 2000)])
def test_predicted_cpu_within_3x_of_the_run(dim, eta, n, tmp_path, monkeypatch):
    """Engine and post-processing CPU (process time, so another job's load does not enter
    except through the caches) of a fresh calibration against a run, within a factor 3."""
    from granlmp.theory.table_cache import computed
    from granlmp.workflow.cost_model import cost_model
    from granlmp.workflow.run import run_scene

    monkeypatch.setenv("GRANLMP_CACHE_DIR", str(tmp_path / "cache"))
    sc = _scene(dim, eta, n, n_replicas=4, s_max=10.0, seed=11)
    pred = cost_model("edmd", dim).predict(sc)
    c = time.process_time()
    with computed():  # the theory table of a first run, as the model predicts
        res = run_scene(sc, "edmd", tmp_path / "run", progress=False, plots=False)
    total = time.process_time() - c
    engine, post = float(res.cpu_s), total - float(res.cpu_s)
    assert 1 / 3 < engine / pred.engine_s < 3, (engine, pred.engine_s)
    assert 1 / 3 < post / pred.analysis_s < 3, (post, pred.analysis_s)
    assert math.isfinite(pred.total_s)
