"""Native event-driven molecular dynamics of smooth inelastic hard spheres/disks.

``run(scene)`` integrates the exact dynamics of Sec. 2 of the paper (collision rule
Eq. 2.1, Haff cooling Eqs. 2.21-2.25) and returns an engine-neutral
:class:`~granlmp.trajectory.Trajectory` sampled on the collision-number grid s.
The low-level engine is :class:`granlmp.edmd._core.System`.
"""

from granlmp.edmd.engine import CollapseError, build_system, run

__all__ = ["CollapseError", "build_system", "run"]
