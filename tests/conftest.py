"""Shared test fixtures: one way to build a Scene.

``make_scene(base, **changes)`` is a validated Scene from ``SMALL`` updated by the dict
``base`` (a test module's own defaults) and then by ``changes`` (top-level keys replace,
nested tables such as ``tracers`` replace as a whole). Scene warnings are silenced: the
tests that check warnings build their Scene with ``Scene.from_dict(..., warn=True)``.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import pytest

from granlmp.scene import Scene

#: A small, fast 3D Scene: dilute, moderately inelastic, every particle a tracer.
SMALL: dict[str, Any] = {"dim": 3, "n_particles": 500, "packing_fraction": 0.1,
                         "alpha": 0.9}


def build_scene(base: dict[str, Any] | None = None, /, **changes: Any) -> Scene:
    d = {**SMALL, **(base or {}), **changes}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return Scene.from_dict(d, warn=False)


@pytest.fixture
def make_scene() -> Callable[..., Scene]:
    """The Scene factory (see the module docstring)."""
    return build_scene
