"""Sweeps: grid expansion, validation, and a killed sweep resuming without rerunning."""

import signal
import subprocess
import sys
import time

import pytest

from granlmp.scene import SceneError
from granlmp.workflow.sweep import expand, run_sweep

BASE = {"dim": 3, "n_particles": 300, "packing_fraction": 0.1, "alpha": 1.0,
        "s_equilibrate": 0.5, "s_max": 2.0, "sample_interval": 0.05,
        "tracers": {"count": 50}, "n_replicas": 1}


def test_expand_grid_and_points():
    pts = expand({"base": BASE, "grid": {"alpha": [1.0, 0.9], "packing_fraction": [0.1, 0.2]},
                  "points": [{"n_particles": 300}, {"n_particles": 400}]})
    assert len(pts) == 8
    assert {p["n_particles"] for p, _ in pts} == {300, 400}


def test_invalid_grid_point_names_the_field():
    with pytest.raises(SceneError, match=r"sweep.grid\[alpha=1.5\].alpha"):
        expand({"base": BASE, "grid": {"alpha": [0.9, 1.5]}})
    with pytest.raises(SceneError, match="sweep.gird"):
        expand({"base": BASE, "gird": {}})


def _write_sweep(path, s_max):
    import tomli_w

    spec = {"engines": ["edmd"], "base": {**BASE, "s_max": s_max},
            "grid": {"alpha": [1.0, 0.95, 0.9]}}
    path.write_text(tomli_w.dumps(spec))


def test_sweep_runs_in_parallel_and_reuses(tmp_path):
    p = tmp_path / "sw.toml"
    _write_sweep(p, 2.0)
    rows, text = run_sweep(p, out=tmp_path / "out", workers=2, progress=False)
    assert len(rows) == 3 and all("error" not in r for r in rows)
    assert (tmp_path / "out" / "D_over_theory.png").exists()
    rows2, _ = run_sweep(p, out=tmp_path / "out", executor="serial", progress=False)
    assert all(r["cached"] for r in rows2)


def test_killed_sweep_resumes_where_it_stopped(tmp_path):
    p = tmp_path / "sw.toml"
    _write_sweep(p, 400.0)  # a few seconds per point
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "granlmp.cli", "sweep", str(p), "--out", str(out),
           "--executor", "serial", "--json"]
    # cwd outside the source tree: the installed package (with its compiled engine) is used
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            cwd=tmp_path)
    deadline = time.time() + 120
    while time.time() < deadline and not list(out.glob("*/results_edmd.json")):
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=60)
    finished = {f: f.stat().st_mtime_ns for f in out.glob("*/results_edmd.json")}
    assert 1 <= len(finished) < 3, "the kill must land mid-sweep"
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    for f, mtime in finished.items():
        assert f.stat().st_mtime_ns == mtime, "a finished point was rerun"
    assert len(list(out.glob("*/results_edmd.json"))) == 3


def test_mpi_executor_refuses_lammps_scenes(tmp_path):
    import tomli_w

    p = tmp_path / "sw.toml"
    p.write_text(tomli_w.dumps({"engines": ["lammps"], "base": BASE}))
    with pytest.raises(SceneError, match="sweep.engines.*dask"):
        run_sweep(p, out=tmp_path / "out", executor="mpi", progress=False)
