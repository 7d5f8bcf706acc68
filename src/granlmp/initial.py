"""Overlap-free initial configurations: a lattice filled at random, Maxwellian velocities.

Engine-neutral: the event-driven engine starts from these positions, and the LAMMPS input
builds the same lattice (``granlmp.lammps.inputs``) when random insertion cannot work.

The lattice (simple cubic/square, body-centred, face-centred or centred-rectangular) and
its cell counts per axis are chosen to maximise the nearest-neighbour distance for the
number of sites needed, so any packing fraction a Scene allows (up to 0.494 in 3D, 0.70 in
2D) starts without overlaps. Impurities take random sites; lattice sites closer than the
impurity-fluid contact distance (sigma + sigma0)/2 to an impurity are left empty. The
lattice is then melted elastically by the engine (``melt_collisions``).
"""

from __future__ import annotations

import itertools
import math
from typing import NamedTuple

import numpy as np

# Basis of the lattices in units of the (rectangular) unit cell.
_BASES: dict[int, dict[str, np.ndarray]] = {
    3: {
        "sc": np.array([[0.0, 0.0, 0.0]]),
        "bcc": np.array([[0.0, 0.0, 0.0], [0.5, 0.5, 0.5]]),
        "fcc": np.array([[0.0, 0.0, 0.0], [0.5, 0.5, 0.0], [0.5, 0.0, 0.5], [0.0, 0.5, 0.5]]),
    },
    2: {
        "sq": np.array([[0.0, 0.0]]),
        "crect": np.array([[0.0, 0.0], [0.5, 0.5]]),
    },
}


def _nn_distance(name: str, a: np.ndarray) -> float:
    """Nearest-neighbour distance of a lattice with rectangular cell sides ``a``."""
    if name in ("sc", "sq"):
        return float(a.min())
    if name == "bcc":
        return float(min(a.min(), 0.5 * math.sqrt(float((a**2).sum()))))
    if name == "crect":
        return float(min(a.min(), 0.5 * math.hypot(a[0], a[1])))
    if name == "fcc":
        pairs = [0.5 * math.hypot(a[i], a[j]) for i, j in ((0, 1), (0, 2), (1, 2))]
        return float(min(a.min(), *pairs))
    raise ValueError(name)


def best_lattice(dim: int, n_sites: int, box: float) -> tuple[str, tuple[int, ...], float]:
    """Lattice type and cell counts with at least ``n_sites`` sites and the largest
    nearest-neighbour distance in a periodic box of side ``box``."""
    best: tuple[float, int, str, tuple[int, ...]] | None = None
    for name, basis in _BASES[dim].items():
        k = len(basis)
        cells = n_sites / k
        base = max(1, int(round(cells ** (1.0 / dim))))
        rng = range(max(1, base - 2), base + 3)
        for counts in itertools.product(rng, repeat=dim - 1):
            rest = math.ceil(cells / math.prod(counts))
            full = (*counts, max(1, rest))
            if k * math.prod(full) < n_sites:
                continue
            nn = _nn_distance(name, box / np.array(full, dtype=float))
            score = (nn, -k * math.prod(full))
            if best is None or score > (best[0], best[1]):
                best = (nn, -k * math.prod(full), name, full)
    assert best is not None
    return best[2], best[3], best[0]


def lattice_basis(dim: int, name: str) -> np.ndarray:
    """Basis of lattice ``name`` in units of its rectangular unit cell."""
    return _BASES[dim][name].copy()


def lattice_sites(dim: int, name: str, counts: tuple[int, ...], box: float) -> np.ndarray:
    basis = _BASES[dim][name]
    a = box / np.array(counts, dtype=float)
    grids = np.meshgrid(*[np.arange(c) for c in counts], indexing="ij")
    origins = np.stack([g.ravel() for g in grids], axis=1).astype(float)
    sites = (origins[:, None, :] + basis[None, :, :]).reshape(-1, dim) * a
    # Centre the lattice in its cells so no site sits exactly on the box boundary.
    return sites + 0.25 * a


def _min_image(d: np.ndarray, box: float) -> np.ndarray:
    return d - box * np.round(d / box)


def _impurity_sites(sites: np.ndarray, nn: float, n_imp: int, box: float, size_ratio: float,
                    rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray] | None:
    """Impurities on random sites (no impurity-impurity overlap); returns their positions
    and the mask of the sites left free for the fluid (those farther than the
    fluid-impurity contact distance from every impurity), or None when the sites run out."""
    dim = sites.shape[1]
    sig_fi = 0.5 * (1.0 + size_ratio)
    free = np.ones(len(sites), dtype=bool)
    imp_pos: list[np.ndarray] = []
    order = iter(rng.permutation(len(sites)))
    for _ in range(n_imp):
        for s in order:
            p = sites[s]
            if not free[s]:
                continue
            if imp_pos:
                dd = np.linalg.norm(_min_image(np.array(imp_pos) - p, box), axis=1)
                if dd.min() < size_ratio * (1 + 1e-9):
                    continue
            if sig_fi > nn:
                dd = np.linalg.norm(_min_image(sites - p, box), axis=1)
                free[dd < sig_fi * (1 + 1e-9)] = False
            free[s] = False
            imp_pos.append(p)
            break
        else:
            return None  # sites exhausted before every impurity found a place
    return np.array(imp_pos).reshape(-1, dim), free


class LatticePlan(NamedTuple):
    """A lattice start with impurities (see :func:`impurity_lattice`)."""

    name: str
    counts: tuple[int, ...]
    sites: np.ndarray       # (n_sites, dim)
    impurities: np.ndarray  # (n_imp, dim), on sites
    free: np.ndarray        # mask of the sites the fluid may take (at least n_fluid)


def impurity_lattice(dim: int, n_fluid: int, n_imp: int, box: float, size_ratio: float,
                     rng: np.random.Generator) -> LatticePlan | None:
    """The lattice a start with impurities uses. Ever denser lattices are tried until the
    impurities fit; None when no lattice without fluid-fluid overlaps can hold them."""
    for extra in range(0, 40):
        n_sites = int(math.ceil((n_fluid + n_imp) * (1.0 + 0.05 * extra))) + extra
        name, counts, nn = best_lattice(dim, n_sites, box)
        if nn < 1.0 * (1 + 1e-9):
            return None  # nearest neighbours would overlap: no denser lattice can work
        sites = lattice_sites(dim, name, counts, box)
        placed = _impurity_sites(sites, nn, n_imp, box, size_ratio, rng)
        if placed is not None and int(placed[1].sum()) >= n_fluid:
            return LatticePlan(name, counts, sites, *placed)
    return None


def initial_configuration(
    dim: int, n_fluid: int, n_imp: int, box: float, size_ratio: float, mass_ratio: float,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """Positions (n, dim) without overlaps and Maxwellian velocities at T = 1 (Eq. 2.17)
    with zero total momentum; impurities are the last ``n_imp`` rows."""
    pos = None
    plan = impurity_lattice(dim, n_fluid, n_imp, box, size_ratio, rng)
    if plan is not None:
        chosen = rng.choice(np.flatnonzero(plan.free), size=n_fluid, replace=False)
        pos = np.concatenate([plan.sites[np.sort(chosen)], plan.impurities])
    if pos is None:
        raise ValueError(
            "cannot build an overlap-free initial lattice for this scene "
            f"(dim={dim}, n={n_fluid}+{n_imp}, box={box:.4g}, size_ratio={size_ratio:g}); "
            "lower the packing fraction or the impurity size")
    n = n_fluid + n_imp
    mass = np.ones(n)
    mass[n_fluid:] = mass_ratio
    vel = rng.standard_normal((n, dim)) / np.sqrt(mass)[:, None]
    # Zero total momentum.
    vel -= (mass[:, None] * vel).sum(axis=0) / mass.sum()
    # Fluid temperature exactly 1 (impurities at the same temperature scale).
    T = (vel[:n_fluid] ** 2).sum() / (dim * n_fluid)
    vel /= math.sqrt(T)
    return pos, vel
