"""Helpers shared by the test files (one definition each).

* :data:`SWEEP_BASE`, :data:`SCENE_1000` - the base Scenes the sweep and the Scene tests
  build on;
* :func:`minimum_image` - periodic minimum-image separation vectors;
* :func:`sem`, :func:`sem_stratified` - standard errors of a mean;
* :func:`fluid_system` - a monodisperse event-driven ``System`` at a packing fraction;
* :func:`signal_when_ready` - the READY child harness: a child process tells the test
  through a pipe that it is where a signal must land, and gets the signal there;
* :data:`MPIEXEC` - the ``mpiexec`` beside the interpreter (the mpich wheel's), or None.

Example::

    from helpers import minimum_image, sem
    d = minimum_image(x[1] - x[0], box)
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np

#: A short, elastic event-driven sweep base (300 particles, 50 tracers, s_max = 2).
SWEEP_BASE: dict[str, Any] = {"dim": 3, "n_particles": 300, "packing_fraction": 0.1,
                              "alpha": 1.0, "s_equilibrate": 0.5, "s_max": 2.0,
                              "sample_interval": 0.05, "tracers": {"count": 50},
                              "n_replicas": 1}
#: The Scene tests' base: the four required fields, 1000 particles.
SCENE_1000: dict[str, Any] = {"dim": 3, "n_particles": 1000, "packing_fraction": 0.1,
                              "alpha": 0.9}

MPIEXEC: str | None = (shutil.which("mpiexec", path=str(Path(sys.executable).parent))
                       or shutil.which("mpiexec"))


def minimum_image(d: np.ndarray, box: float) -> np.ndarray:
    """``d`` (separation vectors, any shape) folded into [-box/2, box/2] per component."""
    d = np.asarray(d, dtype=float)
    return d - box * np.round(d / box)


def sem(x: Any) -> float:
    """Standard error of the mean of independent samples ``x`` (ddof = 1)."""
    x = np.asarray(x, dtype=float).ravel()
    return float(x.std(ddof=1) / math.sqrt(x.size))


def sem_stratified(x: np.ndarray) -> float:
    """Standard error of the mean of samples ordered along a stratified variable (one
    sample per stratum, e.g. contact phases (j + U_j)/M): from the spread of
    neighbouring differences, var(x_j+1 - x_j) = 2 var within a stratum, which leaves out
    the smooth dependence on the stratified variable that stratification removes."""
    x = np.asarray(x, dtype=float).ravel()
    return float(np.std(np.diff(x)) / math.sqrt(2.0 * x.size))


def fluid_system(dim: int, n: int, phi: float, alpha: float = 1.0, seed: int = 3,
                 tc: float = 0.0) -> Any:
    """``n`` unit spheres/disks at packing fraction ``phi`` (granlmp.initial start), one
    species with restitution ``alpha``: a ``granlmp.edmd._core.System``."""
    from granlmp.edmd import _core as core
    from granlmp.initial import initial_configuration

    v0 = math.pi ** (dim / 2) / math.gamma(dim / 2 + 1) / 2**dim
    box = (n * v0 / phi) ** (1 / dim)
    pos, vel = initial_configuration(dim, n, 0, box, 1.0, 1.0, np.random.default_rng(seed))
    return core.System(dim, box, pos, vel, np.zeros(n, np.int32), n, [1, 1], [1, 1],
                       [[alpha, alpha], [alpha, alpha]], tc=tc, number_density=n / box**dim)


def signal_when_ready(child: str, args: list[str], cwd: Path, sig: int,
                      timeout: float = 120,
                      env: dict[str, str] | None = None) -> tuple[bytes, int, str]:
    """Run ``python -c child WFD *args`` and send ``sig`` once it wrote to the pipe WFD.

    The child writes its message (and closes WFD) where the signal must land, then waits
    there; the parent's read returns at once, so no sleep synchronises the two, however
    loaded the machine. The child waits in short sleeps, not one long one: the kernel may
    hand the signal to any thread (numpy's BLAS pool), and Python then runs the handler
    only at the main thread's next bytecode. A child that ends without writing gets no
    signal. Returns (the
    message, b"" if none; the exit code; stderr).
    """
    rfd, wfd = os.pipe()
    proc = subprocess.Popen([sys.executable, "-c", child, str(wfd), *args], cwd=cwd,
                            env=env, pass_fds=(wfd,), stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    os.close(wfd)
    try:
        with os.fdopen(rfd, "rb") as ready:
            msg = ready.read()  # returns once the child wrote (or exited without writing)
        if msg:
            proc.send_signal(sig)
        _, err = proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return msg, proc.returncode, err
