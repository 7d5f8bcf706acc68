"""run_scene caching: no rerun of finished work; corrupted or partial results recomputed."""

import json

import pytest

import granlmp.workflow.run as wr
from granlmp.analysis import ornstein_uhlenbeck_trajectory
from granlmp.workflow.summary import RESULT_KEYS


@pytest.fixture
def fake_engine(monkeypatch):
    calls = []

    def run_engine(name, scene, replica=0, progress=False, **kw):
        calls.append((name, replica))
        tr = ornstein_uhlenbeck_trajectory(scene, omega=3.0, phi=1.0, seed=replica)
        tr.engine = name
        tr.meta.update({"wall_s": 0.1, "cpu_s": 0.1})
        return tr

    monkeypatch.setattr(wr, "run_engine", run_engine)
    return calls


REPLICAS = {"s_max": 10.0, "sample_interval": 0.02, "n_replicas": 2,
            "tracers": {"count": 16}}


def test_results_have_documented_keys_and_are_reused(make_scene, tmp_path, fake_engine):
    res = wr.run_scene(make_scene(REPLICAS), "edmd", tmp_path, progress=False, plots=False)
    assert all(k in res for k in RESULT_KEYS)
    assert len(fake_engine) == 2
    again = wr.run_scene(make_scene(REPLICAS), "edmd", tmp_path, progress=False, plots=False)
    assert len(fake_engine) == 2, "a finished scene must not be simulated again"
    assert again["cached"] and again["D_einstein"] == res["D_einstein"]
    changed = make_scene(REPLICAS).replace(alpha=0.8)
    wr.run_scene(changed, "edmd", tmp_path, progress=False, plots=False)
    assert len(fake_engine) == 4, "another Scene is another run"


def test_corrupted_results_are_recomputed_from_kept_trajectories(make_scene, tmp_path, fake_engine):
    wr.run_scene(make_scene(REPLICAS), "edmd", tmp_path, progress=False, plots=False)
    p = wr.results_path(tmp_path, "edmd")
    p.write_text(p.read_text()[:100])  # a half-written file
    res = wr.run_scene(make_scene(REPLICAS), "edmd", tmp_path, progress=False, plots=False)
    assert not res["cached"]
    assert len(fake_engine) == 2, "the replica trajectories were complete and reused"
    json.loads(p.read_text())


def test_partial_replicas_resume(make_scene, tmp_path, fake_engine):
    wr.run_scene(make_scene(REPLICAS), "edmd", tmp_path, progress=False, plots=False)
    wr.results_path(tmp_path, "edmd").unlink()
    wr.trajectory_path(tmp_path, "edmd", 1).write_bytes(b"garbage")
    wr.run_scene(make_scene(REPLICAS), "edmd", tmp_path, progress=False, plots=False)
    assert fake_engine[2:] == [("edmd", 1)], "only the broken replica is rerun"


def test_force_reruns(make_scene, tmp_path, fake_engine):
    wr.run_scene(make_scene(REPLICAS), "edmd", tmp_path, progress=False, plots=False)
    wr.run_scene(make_scene(REPLICAS), "edmd", tmp_path, force=True, progress=False, plots=True)
    assert len(fake_engine) == 4
    assert (tmp_path / "edmd_msd.png").exists()


def test_compare_two_engines_table_and_cache(make_scene, tmp_path, fake_engine):
    from granlmp.workflow.compare import compare_scene

    table, text = compare_scene(make_scene(REPLICAS), tmp_path, ["edmd", "lammps"], progress=False)
    assert sorted(set(fake_engine)) == [("edmd", 0), ("edmd", 1), ("lammps", 0), ("lammps", 1)]
    for label in ("D* Einstein", "D* Green-Kubo", "homogeneous", "error bars from"):
        assert f"| {label} |" in text
    # same synthetic trajectories for both "engines": no difference at all
    assert table["D_einstein_difference_sigma"] == pytest.approx(0.0, abs=1e-12)
    assert all((tmp_path / p).exists() for p in table["plots"])
    # a second comparison reuses both results (and re-reads the trajectories for the plots)
    n = len(fake_engine)
    table2, _ = compare_scene(make_scene(REPLICAS), tmp_path, ["edmd", "lammps"], progress=False)
    assert len(fake_engine) == n
    assert table2["engines"]["lammps"]["D_einstein"] == table["engines"]["lammps"]["D_einstein"]


def test_error_basis_warns_unless_replicas():
    from granlmp.workflow.report import error_basis

    assert error_basis({"block_kind": "replicas", "n_blocks": 4}) == "4 replicas"
    one = error_basis({"block_kind": "tracers", "n_blocks": 8, "n_replicas": 1})
    assert one.startswith("8 tracer groups of 1 replica") and "n_replicas >= 4" in one
    assert "time blocks" in error_basis({"block_kind": "time", "n_blocks": 3, "n_replicas": 2})
    assert error_basis({}) == "-"
