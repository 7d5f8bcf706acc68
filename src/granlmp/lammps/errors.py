"""Exceptions of the LAMMPS engine."""

from __future__ import annotations

from typing import Any

from granlmp.scene import SceneError

from .loader import LammpsUnavailable

__all__ = ["LammpsUnavailable", "LammpsSettingsError", "LammpsRunError"]


class LammpsSettingsError(SceneError):
    """A Scene whose [lammps] settings cannot give a faithful run (checked before running).

    The message names the setting (``lammps.<key>``) and the allowed range.
    """


class LammpsRunError(RuntimeError):
    """A run stopped by a safety check or a LAMMPS error.

    ``partial`` holds the Trajectory of what was sampled before the stop (possibly with
    zero samples), ``reason`` is a short tag ('overlap', 'temperature', 'lammps',
    'placement').
    """

    def __init__(self, message: str, partial: Any = None, reason: str = "lammps"):
        super().__init__(message)
        self.partial = partial
        self.reason = reason
