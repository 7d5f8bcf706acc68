"""The engines: one protocol, a registry by name, and :func:`simulate`, the Python way to
run a Scene.

Each engine takes a Scene and returns one Trajectory per replica (an independent random
stream, ``SeedSequence([seed, replica])``). Everything outside an engine's own package
(the command line, ``granlmp run``, sweeps, the planner, the cost model, the error
budget) asks the registry for what differs between engines, never its name:

* :class:`Engine` - what an engine declares: its name, the Scene table of its settings,
  how it runs a replica, its default worker processes, a check of its own settings, its
  cost-model inputs, its systematic error-budget terms and its hard-sphere limit;
* :func:`register_engine`, :func:`get_engine`, :func:`engine_names` - the registry. The
  built-in engines (``edmd``: :mod:`granlmp.edmd.seam`, ``lammps``:
  :mod:`granlmp.lammps.seam`) are imported on first use, so listing the names costs
  nothing.

Example
-------
>>> engine_names()[:2]
('edmd', 'lammps')
>>> get_engine("edmd").default_workers()
1
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from granlmp.scene import Scene
from granlmp.trajectory import Trajectory

if TYPE_CHECKING:  # pragma: no cover
    from granlmp.lammps.hard_sphere_limit import HardSphereLimit

__all__ = ["Engine", "CostInputs", "CostProbe", "SystematicTerm", "register_engine",
           "get_engine", "find_engine", "engine_names", "run_engine", "simulate",
           "replica_indices"]


@dataclass(frozen=True)
class CostInputs:
    """What :mod:`granlmp.workflow.cost_model` needs of one replica of a Scene."""

    #: the engine's work per replica: particle-collisions (event-driven), atom-steps
    #: (LAMMPS); the model's ``c_work`` is CPU seconds per unit of it
    work: float
    #: the unit of ``work``, for messages
    unit: str
    #: further work per replica whose CPU per unit differs from ``work``'s, each with its
    #: own fitted coefficient (event-driven: the cell-grid work in pair tests); the same
    #: number of terms for every Scene of an engine
    extra_work: tuple[float, ...] = ()
    #: the units of ``extra_work``, for messages
    extra_units: tuple[str, ...] = ()


@dataclass(frozen=True)
class CostProbe:
    """One short probe Scene the cost model is calibrated on (3D counts; halved in 2D)."""

    n_particles: int
    packing_fraction: float
    s_max: float
    sample_interval: float
    s_equilibrate: float


@dataclass(frozen=True)
class SystematicTerm:
    """A systematic component an engine adds to the error budget of D* (relative, one
    sigma), e.g. LAMMPS ``softness``: its size on the raw value and what remains after the
    engine's hard-sphere limit (the value the plan is for)."""

    #: the ErrorBudget component it fills (:data:`granlmp.analysis.budget.BUDGET_TERMS`)
    name: str
    #: relative bias of the raw value (None: not assessed)
    raw: float | None
    #: the budget's note for the raw value
    raw_note: str
    #: the error left once the engine's correction is applied (None: not assessed)
    corrected: float | None = None
    corrected_note: str = "not assessed"


@runtime_checkable
class Engine(Protocol):
    """What an engine declares (the built-in ones: :mod:`granlmp.edmd.seam`,
    :mod:`granlmp.lammps.seam`; a small fake one: tests/test_engine_seam.py)."""

    #: the registry name (``--engine NAME``, ``results_<name>.json``)
    name: str
    #: the Scene table of its settings ("lammps", "edmd"), None when it has none
    settings_field: str | None
    #: it simulates exact hard spheres (no softness term, no hard-sphere limit)
    hard_spheres: bool
    #: it can run inside an mpi4py.futures worker (``granlmp sweep --executor mpi``)
    runs_in_mpi_pool: bool
    #: the probe Scenes its cost model is calibrated on
    cost_probes: tuple[CostProbe, ...]

    def run(self, scene: Scene, replica: int = 0, progress: bool = False,
            checkpoint: Any = None) -> Trajectory:
        """One replica of ``scene``; an interrupted run resumes from ``checkpoint``. An
        engine may also take ``final_checkpoint`` (bool): ``granlmp run`` passes False,
        since it writes the returned Trajectory at once (edmd)."""
        ...

    def default_workers(self) -> int:
        """Processes for a Scene's replicas when the caller does not say."""
        ...

    def check_scene(self, scene: Scene) -> None:
        """SceneError naming the field (e.g. ``lammps.tc_over_tau``) when this engine cannot
        run ``scene`` faithfully; checks only this engine's settings."""
        ...

    def cost_inputs(self, scene: Scene) -> CostInputs:
        """The cost model's inputs for one replica of ``scene``."""
        ...

    def systematic_terms(self, scene: Scene) -> tuple[SystematicTerm, ...]:
        """The engine's own systematic error-budget terms at ``scene`` (empty for exact
        hard spheres)."""
        ...

    def hard_sphere_limit(self, scene: Scene, results: Any, method: str = "correction",
                          out: Any = None, force: bool = False,
                          progress: bool = False) -> HardSphereLimit | None:
        """Hard-sphere estimates of a finished run's results (None for hard spheres)."""
        ...


#: the built-in engines, imported on first use (module, attribute)
_BUILTIN = {"edmd": ("granlmp.edmd.seam", "ENGINE"),
            "lammps": ("granlmp.lammps.seam", "ENGINE")}
_REGISTRY: dict[str, Engine] = {}


def register_engine(engine: Engine, replace: bool = False) -> Engine:
    """Add ``engine`` to the registry under ``engine.name`` (ValueError if the name is taken,
    unless ``replace``); returns it. In a process pool, register in the workers too (or
    fork after registering)."""
    missing = [m for m in ("name", "settings_field", "hard_spheres", "runs_in_mpi_pool",
                           "cost_probes", "run", "default_workers", "check_scene",
                           "cost_inputs", "systematic_terms", "hard_sphere_limit")
               if not hasattr(engine, m)]
    if missing:
        raise TypeError(f"engine: {type(engine).__name__} lacks {', '.join(missing)} "
                        "(see granlmp.engines.Engine)")
    name = engine.name
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"engine.name: must be an identifier, got {name!r}")
    if not replace and (name in _REGISTRY or name in _BUILTIN):
        raise ValueError(f"engine.name: {name!r} is already registered")
    _REGISTRY[name] = engine
    return engine


def unregister_engine(name: str) -> None:
    """Remove a registered engine (the built-in ones come back on next use)."""
    _REGISTRY.pop(name, None)


def engine_names() -> tuple[str, ...]:
    """Every engine name: the built-in ones first, then the registered ones."""
    return tuple(_BUILTIN) + tuple(n for n in _REGISTRY if n not in _BUILTIN)


def find_engine(name: str | None) -> Engine | None:
    """The engine ``name``, or None when no engine has that name."""
    if name is None:
        return None
    if name not in _REGISTRY and name in _BUILTIN:
        module, attr = _BUILTIN[name]
        _REGISTRY[name] = getattr(importlib.import_module(module), attr)
    return _REGISTRY.get(name)


def get_engine(name: str) -> Engine:
    """The engine ``name`` (ValueError naming the known engines otherwise)."""
    engine = find_engine(name) if isinstance(name, str) else None
    if engine is None:
        raise ValueError(f"engine: must be one of {engine_names()}, got {name!r}")
    return engine


def __getattr__(name: str) -> Any:
    if name == "ENGINES":  # the names, read at each access so registered engines count
        return engine_names()
    raise AttributeError(f"module 'granlmp.engines' has no attribute {name!r}")


def run_engine(name: str, scene: Scene, replica: int = 0, progress: bool = False,
               **kw: Any) -> Trajectory:
    """One replica of ``scene`` with engine ``name`` (``checkpoint=PATH`` resumes)."""
    return get_engine(name).run(scene, replica=replica, progress=progress, **kw)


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
        A registered engine name (:func:`engine_names`): ``"edmd"`` (event-driven exact
        hard spheres/disks, :mod:`granlmp.edmd`) or ``"lammps"`` (calibrated soft spheres,
        :mod:`granlmp.lammps`).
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
    eng = get_engine(engine)
    if not isinstance(progress, bool):
        raise TypeError(f"progress: must be True or False, got {progress!r}")
    return [eng.run(scene, replica=k, progress=progress)
            for k in replica_indices(scene, replicas)]
