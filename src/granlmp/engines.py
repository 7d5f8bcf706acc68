"""The engines by name. Each takes a Scene and returns a Trajectory per replica."""

from __future__ import annotations

from collections.abc import Callable

from granlmp.scene import Scene
from granlmp.trajectory import Trajectory

ENGINES = ("edmd", "lammps")

RunFn = Callable[..., Trajectory]


def get_engine(name: str) -> RunFn:
    """``run(scene, replica=0, progress=False, checkpoint=None) -> Trajectory`` of engine
    ``name``; every engine takes a checkpoint path (an interrupted run resumes from it)."""
    if name == "edmd":
        from granlmp.edmd import run
    elif name == "lammps":
        from granlmp.lammps import run
    else:
        raise ValueError(f"engine: must be one of {ENGINES}, got {name!r}")
    return run


def run_engine(name: str, scene: Scene, replica: int = 0, progress: bool = False,
               **kw: object) -> Trajectory:
    return get_engine(name)(scene, replica=replica, progress=progress, **kw)
