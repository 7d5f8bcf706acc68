"""The atoms of a LAMMPS instance as numpy arrays in atom-id order, over all ranks."""

from __future__ import annotations

from typing import Any

import numpy as np


class Atoms:
    """All atoms in id order, gathered over the ranks (every method is collective)."""

    def __init__(self, lmp: Any):
        self.lmp = lmp
        self.n = int(lmp.get_natoms())

    def gather(self, name: str, dtype: int, count: int) -> np.ndarray:
        a = np.ctypeslib.as_array(self.lmp.gather_atoms(name, dtype, count))
        return a.reshape(self.n, count) if count > 1 else a

    def x(self) -> np.ndarray:
        return self.gather("x", 1, 3)

    def v(self) -> np.ndarray:
        return self.gather("v", 1, 3)

    def image(self) -> np.ndarray:
        return self.gather("image", 0, 3)  # unpacked image flags

    def scale_velocities(self, f: float) -> None:
        """v *= f for the atoms this rank owns (same f on every rank)."""
        nlocal = int(self.lmp.extract_global("nlocal"))
        if nlocal > 0:  # a rank may own no atom
            v = self.lmp.numpy.extract_atom("v")
            v[:nlocal] *= f

    def scatter(self, name: str, a: np.ndarray) -> None:
        """Set a per-atom (N, 3) array by atom id (float64, or int32 for 'image')."""
        dtype, t = (0, np.int32) if name == "image" else (1, np.float64)
        self.lmp.scatter_atoms(name, dtype, 3, np.ctypeslib.as_ctypes(
            np.ascontiguousarray(a, dtype=t).ravel()))

    def restore(self, x: np.ndarray, v: np.ndarray, image: np.ndarray) -> None:
        """Set positions, velocities and image flags by atom id, then migrate the atoms."""
        self.scatter("x", x)
        self.scatter("v", v)
        self.scatter("image", image)
        # remap into the box (updating image flags) and send every atom to its owner
        self.lmp.command("displace_atoms all move 0 0 0 units box")
