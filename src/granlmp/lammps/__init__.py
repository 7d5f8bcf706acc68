"""Soft-sphere (LAMMPS) engine: a stiff Hookean contact fitted to the restitution alpha.

Public functions:

* :func:`load_lammps` - import the ``lammps`` module with libmpi.so.12 preloaded
  (no LD_LIBRARY_PATH needed); :class:`LammpsUnavailable` says what is missing;
* :func:`write_input` - a complete plain LAMMPS input of a Scene (``lmp -in FILE``);
* :func:`run` - the Scene run in-process, sampled on the collision-number grid
  (Eqs. 2.22-2.25), returning a :class:`~granlmp.trajectory.Trajectory`; with
  ``checkpoint=PATH`` it checkpoints (periodically and on SIGINT/SIGTERM) and resumes
  (:class:`LammpsCheckpointWarning` when a file cannot be used); it also runs under
  ``mpiexec -n P`` (every rank returns the same Trajectory; save from rank 0);
* :func:`calibrate` - binary collisions of every type pair in LAMMPS at the Scene's
  stiffness and step: measured vs target restitution;
* :func:`design` - every derived number (t_c, dt, k_n, damping per pair) of a Scene.

The contact model and its bias correction are in :mod:`granlmp.lammps.contact`; the
derivation and the reasons behind the LAMMPS settings are in docs/engines.md ("LAMMPS engine").
"""

from .calibration import calibrate
from .checkpoint import LammpsCheckpointWarning
from .engine import run
from .errors import LammpsRunError, LammpsSettingsError, LammpsUnavailable
from .inputs import write_input
from .loader import load_lammps
from .run_design import design

__all__ = ["calibrate", "design", "load_lammps", "run", "write_input", "LammpsCheckpointWarning",
           "LammpsRunError", "LammpsSettingsError", "LammpsUnavailable"]
