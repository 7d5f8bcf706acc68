"""The engines by name, and :func:`simulate`, the Python way to run a Scene.

Each engine takes a Scene and returns one Trajectory per replica (an independent random
stream, ``SeedSequence([seed, replica])``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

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


def _is_int(x: object) -> bool:
    return isinstance(x, (int, np.integer)) and not isinstance(x, bool)


def replica_indices(scene: Scene, replicas: int | Sequence[int] | None) -> list[int]:
    """The replica indices ``replicas`` selects (see :func:`simulate`), validated."""
    n = scene.n_replicas
    if replicas is None:
        return list(range(n))
    if _is_int(replicas):
        k = int(replicas)  # type: ignore[arg-type]
        if not 1 <= k <= n:
            raise ValueError(f"replicas: a count must be in [1, n_replicas = {n}], got {k}")
        return list(range(k))
    if isinstance(replicas, (str, bytes)) or not isinstance(replicas, Sequence):
        raise TypeError(f"replicas: must be None, a count or a list of indices, "
                        f"got {replicas!r}")
    picked = list(replicas)
    if not picked:
        raise ValueError("replicas: the list of indices is empty")
    for k in picked:
        if not _is_int(k) or not 0 <= int(k) < n:
            raise ValueError(f"replicas: indices must be integers in [0, {n - 1}] "
                             f"(n_replicas = {n}), got {k!r}")
    if len(set(int(k) for k in picked)) != len(picked):
        # a repeated replica is the same stream twice, not an independent error block
        raise ValueError(f"replicas: indices must be distinct, got {picked}")
    return [int(k) for k in picked]


def simulate(scene: Scene, engine: str = "edmd",
             replicas: int | Sequence[int] | None = None,
             progress: bool = False) -> list[Trajectory]:
    """Run replicas of ``scene`` with ``engine`` and return their Trajectories, in order.

    Parameters
    ----------
    scene:
        The :class:`~granlmp.scene.Scene` to simulate.
    engine:
        ``"edmd"`` (event-driven exact hard spheres/disks, :mod:`granlmp.edmd`) or
        ``"lammps"`` (calibrated soft spheres, :mod:`granlmp.lammps`).
    replicas:
        ``None``: all ``scene.n_replicas``; an int ``k``: the first ``k`` of them; a list:
        those replica indices (each in ``[0, n_replicas)``, distinct). Replica ``k`` is the
        same stream whichever way it is selected, so its Trajectory is bit-identical
        (event-driven engine) to the one ``granlmp run`` saves.
    progress:
        Show a progress bar per replica (drawn only when stderr is a terminal).

    Nothing is written to disk; for cached, resumable runs with results files use the
    ``granlmp run`` command or :func:`granlmp.workflow.run.run_scene`.

    Example
    -------
    >>> import granlmp
    >>> scene = granlmp.Scene.from_dict({"dim": 3, "n_particles": 500,
    ...                                  "packing_fraction": 0.1, "alpha": 0.9,
    ...                                  "s_max": 20, "n_replicas": 4})
    >>> trajectories = granlmp.simulate(scene, engine="edmd")     # doctest: +SKIP
    >>> len(trajectories)                                          # doctest: +SKIP
    4
    """
    if not isinstance(scene, Scene):
        raise TypeError(f"scene: must be a granlmp.Scene, got {type(scene).__name__}")
    run = get_engine(engine)
    if not isinstance(progress, bool):
        raise TypeError(f"progress: must be True or False, got {progress!r}")
    return [run(scene, replica=k, progress=progress)
            for k in replica_indices(scene, replicas)]
