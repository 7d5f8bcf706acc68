"""Killing a real event-driven run with SIGTERM/SIGINT: it checkpoints and resumes exactly.

The child is the real command line (``granlmp.cli.main``) with the engine's chunk hook
set: at the chosen phase it writes READY to a pipe and then waits inside the run, so the
signal always lands mid-run however loaded the machine is (no sleeps as synchronisation).
"""

import json
import signal
import subprocess
import sys

import numpy as np
import pytest
from helpers import signal_when_ready

from granlmp.trajectory import Trajectory

SCENE = """dim = 3
n_particles = 500
packing_fraction = 0.1
alpha = 0.9
s_equilibrate = 2.0
s_max = 12.0
sample_interval = 0.5
seed = 5
n_replicas = 1
[tracers]
count = 20
"""

# Runs the CLI in a child; the hook blocks the run at a chosen point until a signal comes.
CHILD = r"""
import json, os, signal, sys, time
import granlmp.edmd.engine as engine
from granlmp.cli import main

# Ctrl-C as at a terminal even when the test runner was started with SIGINT ignored
# (a background job: Python then installs no KeyboardInterrupt handler)
signal.signal(signal.SIGINT, signal.default_int_handler)

ready_fd, phase, k_min = int(sys.argv[1]), sys.argv[2], int(sys.argv[3])

def hook(runner):
    if hook.fired or runner.prog["phase"] != phase or int(runner.prog["k"]) < k_min:
        return
    hook.fired = True
    os.write(ready_fd, json.dumps({"phase": phase, "k": int(runner.prog["k"])}).encode())
    os.close(ready_fd)
    # The parent's signal raises KeyboardInterrupt in here (SIGTERM via the CLI's handler),
    # that is inside the run; a signal that never comes fails the test instead of hanging.
    # Short sleeps: the kernel may hand the signal to a BLAS worker thread, and then only
    # the main thread's next bytecode runs the handler (one long sleep would not wake).
    for _ in range(1200):
        time.sleep(0.1)
    os._exit(3)

hook.fired = False
engine._chunk_hook = hook
sys.exit(main(sys.argv[4:]))
"""


def _cli(scene, out):
    return ["run", str(scene), "--engine", "edmd", "--out", str(out), "--quiet", "--json",
            "--allow-inhomogeneous"]


def _run_cli(args, cwd):
    # cwd outside the source tree: the installed package (with its compiled engine) is used
    r = subprocess.run([sys.executable, "-m", "granlmp.cli", *args], cwd=cwd,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return r


def interrupted_child(args, cwd, phase, k_min, sig):
    """Run the CLI with ``args`` until the hook fires at ``phase``, then send ``sig``.

    Returns (where the run was stopped, exit code, stderr)."""
    msg, code, err = signal_when_ready(CHILD, [phase, str(k_min), *args], cwd, sig)
    assert msg, f"the child never reached {phase} (exit {code}): {err}"
    return json.loads(msg), code, err


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    d = tmp_path_factory.mktemp("uninterrupted")
    (d / "s.toml").write_text(SCENE)
    _run_cli(_cli(d / "s.toml", d / "out"), d)
    return Trajectory.load(d / "out" / "trajectory_edmd_r0.npz")


@pytest.mark.parametrize("sig,phase,k_min", [(signal.SIGTERM, "sample", 8),
                                             (signal.SIGINT, "melt", 0)])
def test_killed_edmd_run_resumes_bit_identically(tmp_path, uninterrupted, sig, phase, k_min):
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE)
    out = tmp_path / "killed"
    where, code, err = interrupted_child(_cli(scene, out), tmp_path, phase, k_min, sig)
    assert where["phase"] == phase and where["k"] >= k_min
    assert code == 130, err
    assert "Traceback" not in err
    ck = out / "checkpoint_edmd_r0"
    assert ck.exists(), "an interrupted run must leave a checkpoint"
    assert not (out / "results_edmd.json").exists()
    _run_cli(_cli(scene, out), tmp_path)
    assert not ck.exists(), "the checkpoint is removed once the replica is saved"
    a = Trajectory.load(out / "trajectory_edmd_r0.npz")
    for name in ("s", "t", "T", "lnT_cooled", "collisions_per_particle", "pos", "vel"):
        np.testing.assert_array_equal(getattr(a, name), getattr(uninterrupted, name),
                                      err_msg=name)
