"""Atomic file writes: a reader never sees a half-written result."""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any


def cache_dir() -> Path:
    """Where granlmp keeps what it can recompute (the planner's calibrations, theory tables):
    $GRANLMP_CACHE_DIR, else $XDG_CACHE_HOME/granlmp, else ~/.cache/granlmp."""
    env = os.environ.get("GRANLMP_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "granlmp"


def atomic_write(path: Path, write: Callable[[str], None]) -> None:
    """Call ``write(tmp_path)`` on a temporary file beside ``path``, then rename it over."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path: Path, text: str) -> None:
    def _w(tmp: str) -> None:
        with open(tmp, "w") as fh:
            fh.write(text)

    atomic_write(path, _w)


def atomic_write_bytes(path: Path, data: bytes) -> None:
    def _w(tmp: str) -> None:
        with open(tmp, "wb") as fh:
            fh.write(data)

    atomic_write(path, _w)


def checkpoint_path(checkpoint: str | os.PathLike[str] | None) -> Path | None:
    """Validate an engine's ``checkpoint`` argument: None, or a file path (not a folder)."""
    if checkpoint is None:
        return None
    if not isinstance(checkpoint, (str, os.PathLike)):
        raise TypeError(f"checkpoint must be a path or None, got {checkpoint!r}")
    path = Path(checkpoint)
    if path.is_dir():
        raise ValueError(f"checkpoint {path} is a directory; give a file path")
    return path


def json_default(obj: Any) -> Any:
    """``json.dumps(default=...)`` for numpy scalars and arrays, paths, and records with a
    ``to_dict`` (a RunSummary, an ErrorBudget)."""
    import numpy as np

    if callable(getattr(obj, "to_dict", None)):
        return obj.to_dict()
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj)}")


def finite_tree(obj: Any) -> Any:
    """``obj`` with plain Python containers and numbers only (numpy values and paths as
    :func:`json_default` converts them) and every non-finite float as None."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite_tree(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite_tree(v) for v in obj]
    if obj is None or isinstance(obj, (str, int)):
        return obj
    return finite_tree(json_default(obj))


def strict_json(obj: Any, indent: int | None = 2) -> str:
    """JSON that any parser reads: numpy values converted, NaN and infinities as null
    (Python's json would write the non-standard NaN / Infinity tokens)."""
    return json.dumps(finite_tree(obj), indent=indent, allow_nan=False)
