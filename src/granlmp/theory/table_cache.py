""":func:`~granlmp.theory.theory_table` cached in the process and on disk across runs.

A run's summary needs the theory table of its state; its finite-element solve of Eq. 4.22
costs about as much CPU as the engine of a planned event-driven Scene. Runs of one state
(repeats, more replicas, a re-analysis) reuse the table from ``cache_dir()/theory/``
(:func:`granlmp.io.cache_dir`): one small JSON file per state, written atomically, so
concurrent processes never lose each other's entries. The file name is a hash of the
arguments, the package version, numpy's version and the source of :mod:`granlmp.theory`,
so an edited theory or another numpy recomputes. An unreadable, corrupt or foreign entry
is recomputed (and rewritten), never raised. Values are those of :func:`theory_table`
bit for bit (floats are written by ``repr``, which round-trips exactly; NaN and inf too),
and the warnings the computation gave are given again on every cached call.

Example
-------
>>> tab = cached_theory_table(3, 0.1, 0.9, 0.9, 1.0, 1.0)   # doctest: +SKIP
>>> tab == theory_table(3, 0.1, 0.9, 0.9, 1.0, 1.0)          # doctest: +SKIP
True
"""

from __future__ import annotations

import builtins
import contextlib
import functools
import hashlib
import json
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from granlmp._version import __version__
from granlmp.io import atomic_write_text, cache_dir

from .table import theory_table

__all__ = ["cached_theory_table", "computed", "theory_cache_path", "CACHE_SUBDIR"]

#: the folder under :func:`granlmp.io.cache_dir` that holds one file per state
CACHE_SUBDIR = "theory"
#: inside :func:`computed`: every call computes the table
_FRESH = False


@contextlib.contextmanager
def computed() -> Iterator[None]:
    """Within the block every call computes the table, reading no cache (what the cost
    model's probes time: the first run of a state)."""
    global _FRESH
    old, _FRESH = _FRESH, True
    try:
        yield
    finally:
        _FRESH = old


@functools.lru_cache(maxsize=1)
def _code_digest() -> str:
    """sha256 of the package version, numpy's version and every theory source file."""
    import numpy as np

    h = hashlib.sha256(f"{__version__}\0{np.__version__}\0".encode())
    for p in sorted(Path(__file__).parent.glob("*.py")):
        h.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


def _key(args: tuple[Any, ...]) -> dict[str, Any]:
    names = ("dim", "packing_fraction", "alpha", "alpha0", "mass_ratio", "size_ratio")
    return {"args": dict(zip(names, args, strict=True)), "code": _code_digest()}


def theory_cache_path(args: tuple[Any, ...]) -> Path:
    """The cache file of ``theory_table(*args)`` (the six positional arguments)."""
    text = json.dumps(_key(args), sort_keys=True)
    return cache_dir() / CACHE_SUBDIR / f"{hashlib.sha256(text.encode()).hexdigest()[:32]}.json"


def _plain(args: tuple[Any, ...]) -> bool:
    """Only built-in ints and floats (and alpha0 None) key a file: their JSON is exact."""
    return all(type(a) in (int, float) or (a is None and i == 3) for i, a in enumerate(args))


def _read(path: Path, key: dict[str, Any]) -> tuple[dict[str, float], list[Any]] | None:
    """The cached (table, warnings) at ``path`` when it is there, whole and for ``key``."""
    try:
        entry = json.loads(path.read_text())
        if entry["key"] != key:
            return None
        table = {str(k): float(v) for k, v in entry["table"].items()}
        caught = [(str(m), str(c)) for m, c in entry["warnings"]]
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError, AttributeError):
        return None  # absent, half-foreign or corrupt: recomputed
    return table, caught


def _write(path: Path, key: dict[str, Any], table: dict[str, float],
           caught: list[tuple[str, str]]) -> None:
    try:
        atomic_write_text(path, json.dumps({"key": key, "table": table, "warnings": caught}))
    except OSError:  # a read-only or full cache only costs the next run the solve
        pass


def _category(name: str) -> type[Warning]:
    cat = getattr(builtins, name, None)
    return cat if isinstance(cat, type) and issubclass(cat, Warning) else RuntimeWarning


def _compute(args: tuple[Any, ...]) -> tuple[dict[str, float], list[tuple[str, str]]]:
    """``theory_table(*args)`` and the warnings it gave (message, category name)."""
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        table = theory_table(*args)
    return table, [(str(w.message), w.category.__name__) for w in rec]


@functools.lru_cache(maxsize=256)
def _cached(args: tuple[Any, ...]) -> tuple[dict[str, float], tuple[tuple[str, str], ...]]:
    if not _plain(args):  # e.g. numpy scalars: computed, not written
        table, caught = _compute(args)
        return table, tuple(caught)
    key, path = _key(args), theory_cache_path(args)
    hit = _read(path, key)
    if hit is None:
        hit = _compute(args)
        _write(path, key, *hit)
    return hit[0], tuple(hit[1])


def cached_theory_table(dim: int, packing_fraction: float, alpha: float,
                        alpha0: float | None = None, mass_ratio: float = 1.0,
                        size_ratio: float = 1.0) -> dict[str, float]:
    """:func:`theory_table` with the same positional arguments, from the cache when it
    holds them (a fresh dict each call; the table's warnings are given again)."""
    args = (dim, packing_fraction, alpha, alpha0, mass_ratio, size_ratio)
    table, caught = _compute(args) if _FRESH else _cached(args)
    for message, category in caught:
        warnings.warn(message, _category(category), stacklevel=2)
    return dict(table)
