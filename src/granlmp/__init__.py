"""granlmp: diffusion of tagged and impurity particles in freely cooling granular gases.

Three sources of numbers share one analysis:

* :mod:`granlmp.theory` - closed-form kinetic theory (Dufty, Brey & Lutsko) and beyond;
* :mod:`granlmp.edmd` - an event-driven engine for exact inelastic hard spheres/disks;
* :mod:`granlmp.lammps` - soft-sphere runs with a calibrated Hookean contact in LAMMPS;
* :mod:`granlmp.analysis` - MSD*(s), C_vv*(s) and D*(s) from either engine's
  :class:`~granlmp.trajectory.Trajectory`.
"""

from granlmp.scene import Scene, SceneError, SceneWarning, Tracers
from granlmp.trajectory import Trajectory

__version__ = "0.1.0"
__all__ = ["Scene", "SceneError", "SceneWarning", "Tracers", "Trajectory", "__version__"]
