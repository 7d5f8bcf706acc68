"""Checkpoint files of the in-process LAMMPS driver (one .npz, written atomically).

A checkpoint holds everything needed to continue a run: every atom's wrapped position,
image flags and velocity (float64, by atom id) with its type, the driver state (step, s
and collision accumulators, the rescale log lnT_cooled - ln T, the pending steps of the
chunk in progress, the index of the next sampling / rescale event, counters, wall and
CPU time so far) and every sample taken so far. Nothing depends on a random number
generator after the start, so nothing else is needed.

It belongs to one (Scene.key(), replica, code version, engine); :func:`read_checkpoint`
ignores, with a :class:`LammpsCheckpointWarning`, a file that is unreadable or belongs
to something else (the run then starts afresh and overwrites it).
"""

from __future__ import annotations

import io
import json
import warnings
from pathlib import Path
from typing import Any

import numpy as np

import granlmp
from granlmp.io import atomic_write_bytes, json_default
from granlmp.scene import Scene

from .sampler import Sampler

__all__ = ["CHECKPOINT_VERSION", "LammpsCheckpointWarning", "read_checkpoint",
           "write_checkpoint"]

CHECKPOINT_VERSION = 1


class LammpsCheckpointWarning(UserWarning):
    """A checkpoint was found but cannot be used (it is ignored and later overwritten)."""


def write_checkpoint(path: Path, header: dict[str, Any], atoms: dict[str, np.ndarray],
                     samples: dict[str, np.ndarray]) -> None:
    """Write header + arrays to ``path`` atomically (temporary file, fsync, os.replace)."""
    head = {"format": "granlmp-lammps-checkpoint", "version": CHECKPOINT_VERSION,
            "code_version": granlmp.__version__, **header}
    arrays = {f"atom__{k}": np.asarray(v) for k, v in atoms.items()}
    arrays.update({f"sample__{k}": np.asarray(v) for k, v in samples.items()})
    buf = io.BytesIO()
    np.savez(buf, header=np.array(json.dumps(head, default=json_default)), **arrays)
    atomic_write_bytes(Path(path), buf.getvalue())


def _ignore(path: Path, why: str) -> None:
    warnings.warn(f"checkpoint {path} ignored: {why}; the run starts afresh and will "
                  "overwrite it", LammpsCheckpointWarning, stacklevel=3)


def read_checkpoint(path: Path, scene: Scene, replica: int) -> dict[str, Any] | None:
    """The checkpoint at ``path`` for (scene, replica), or None (absent or unusable).

    Returns {'header': dict, 'atoms': {name: array}, 'samples': {name: array}}.
    """
    path = Path(path)
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            header = json.loads(str(z["header"]))
            atoms = {k[len("atom__"):]: z[k] for k in z.files if k.startswith("atom__")}
            samples = {k[len("sample__"):]: z[k] for k in z.files if k.startswith("sample__")}
    except Exception as exc:  # noqa: BLE001 - any unreadable file is ignored
        _ignore(path, f"not a readable checkpoint ({type(exc).__name__}: {exc})")
        return None
    if not isinstance(header, dict) or header.get("format") != "granlmp-lammps-checkpoint":
        _ignore(path, "not a LAMMPS-engine checkpoint")
        return None
    if header.get("version") != CHECKPOINT_VERSION:
        _ignore(path, f"checkpoint format version {header.get('version')!r}, this code "
                      f"reads {CHECKPOINT_VERSION}")
        return None
    if header.get("scene_key") != scene.key():
        _ignore(path, f"it belongs to Scene {header.get('scene_key')!r}, not {scene.key()!r}")
        return None
    if header.get("replica") != replica:
        _ignore(path, f"it belongs to replica {header.get('replica')!r}, not {replica}")
        return None
    if header.get("code_version") != granlmp.__version__:
        _ignore(path, f"written by granlmp {header.get('code_version')!r}, this is "
                      f"{granlmp.__version__}")
        return None
    n, d, nt = scene.n_total, scene.dim, scene.n_tracers
    m = int(header.get("n_samples", -1))
    want = {"x": (n, 3), "v": (n, 3), "f": (n, 3), "image": (n, 3), "type": (n,)}
    bad = [k for k, shp in want.items() if k not in atoms or atoms[k].shape != shp]
    want_s = {k: (m, nt, d) if k in Sampler.TRACER_KEYS else (m,)
              for k in Sampler.keys_for(scene)}
    bad += [k for k, shp in want_s.items() if k not in samples or samples[k].shape != shp]
    if bad or not (0 <= m <= scene.n_samples):
        _ignore(path, f"arrays {bad} have the wrong shape" if bad else
                f"it holds {m} samples, the Scene has {scene.n_samples}")
        return None
    return {"header": header, "atoms": atoms, "samples": samples}
