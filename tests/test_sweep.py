"""Sweeps: grid expansion, validation, and a killed sweep resuming without rerunning."""

import signal
import subprocess
import sys

import pytest
from helpers import SWEEP_BASE, signal_when_ready

from granlmp.scene import SceneError
from granlmp.workflow.sweep import expand, run_sweep

BASE = SWEEP_BASE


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


# The real command line in a child; once a first point is finished the engine's chunk
# hook says so on a pipe and waits inside the second point's run for the parent's signal.
CHILD = r"""
import os, sys, time
from pathlib import Path
import granlmp.edmd.engine as engine
from granlmp.cli import main

ready_fd, out = int(sys.argv[1]), Path(sys.argv[2])

def hook(runner):
    if hook.fired or runner.prog["phase"] != "sample" or int(runner.prog["k"]) < 2:
        return
    if not list(out.glob("*/results_edmd.json")):
        return
    hook.fired = True
    os.write(ready_fd, b"READY")
    os.close(ready_fd)
    # SIGTERM raises KeyboardInterrupt in here, inside the second point; short sleeps since
    # the signal may land on a BLAS thread, and the main thread runs the handler between them
    for _ in range(1200):
        time.sleep(0.1)
    os._exit(3)

hook.fired = False
engine._chunk_hook = hook
sys.exit(main(sys.argv[3:]))
"""


def test_killed_sweep_resumes_where_it_stopped(tmp_path):
    p = tmp_path / "sw.toml"
    _write_sweep(p, 2.0)
    out = tmp_path / "out"
    args = ["sweep", str(p), "--out", str(out), "--executor", "serial", "--json"]
    # cwd outside the source tree: the installed package (with its compiled engine) is used
    msg, code, err = signal_when_ready(CHILD, [str(out), *args], tmp_path, signal.SIGTERM)
    assert msg == b"READY", f"the child never reached a second point ({code}): {err}"
    assert code == 130, err
    finished = {f: f.stat().st_mtime_ns for f in out.glob("*/results_edmd.json")}
    assert len(finished) == 1, "the kill lands inside the second point"
    r = subprocess.run([sys.executable, "-m", "granlmp.cli", *args], capture_output=True,
                       text=True, timeout=300, cwd=tmp_path)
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
