"""Killing a real event-driven run with SIGTERM/SIGINT: it checkpoints and resumes exactly."""

import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from granlmp.trajectory import Trajectory

SCENE = """dim = 3
n_particles = 2000
packing_fraction = 0.1
alpha = 0.9
s_equilibrate = 1.0
s_max = 150.0
sample_interval = 0.5
seed = 5
n_replicas = 1
[tracers]
count = 20
"""


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_killed_edmd_run_resumes_bit_identically(tmp_path, sig):
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE)
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "granlmp.cli", "run", str(scene), "--engine", "edmd",
           "--out", str(out), "--quiet", "--json", "--allow-inhomogeneous"]
    # cwd outside the source tree: the installed package (with its compiled engine) is used
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    while not (out / "scene.toml").exists() and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)  # into the run (the whole run takes several seconds)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    if proc.returncode == 0:
        pytest.skip("the run finished before the signal arrived (machine too fast)")
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    ck = out / "checkpoint_edmd_r0"
    assert ck.exists(), "an interrupted run must leave a checkpoint"
    assert not (out / "results_edmd.json").exists()
    r = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert not ck.exists(), "the checkpoint is removed once the replica is saved"
    ref_out = tmp_path / "uninterrupted"
    r = subprocess.run(cmd[:7] + ["--out", str(ref_out), "--quiet", "--json",
                                  "--allow-inhomogeneous"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    a = Trajectory.load(out / "trajectory_edmd_r0.npz")
    b = Trajectory.load(ref_out / "trajectory_edmd_r0.npz")
    for name in ("s", "t", "T", "lnT_cooled", "collisions_per_particle", "pos", "vel"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
