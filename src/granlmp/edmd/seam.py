"""The event-driven engine as the registry sees it (:class:`granlmp.engines.Engine`).

Exact inelastic hard spheres/disks: no systematic term of its own in the error budget and
no hard-sphere limit to take.

>>> from granlmp.engines import get_engine
>>> get_engine("edmd").systematic_terms(None)
()
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from granlmp.engines import CostInputs, CostProbe, SystematicTerm
from granlmp.scene import Scene
from granlmp.trajectory import Trajectory


def collisions_per_unit_s(dim: int, packing_fraction: float) -> float:
    """Collisions per particle per unit s (Eq. 2.22): the Enskog frequency times l/v,
    2^(1/2) pi^((d-1)/2) chi / Gamma(d/2) (6.53 at packing 0.1 in 3D, as measured)."""
    import math

    from granlmp.theory.contact import enskog_frequency, mean_free_length

    # l/v with v = sqrt(2 T/m) at T0 = 1
    return enskog_frequency(dim, packing_fraction) * mean_free_length(dim, packing_fraction) \
        / math.sqrt(2.0)


#: cost of one cell crossing in pair tests, the engine's default (cpp/edmd/cell_grid.hpp
#: ``default_crossing_cost``, fitted there to bench_edmd.py)
CROSSING_COST = {3: 13.0, 2: 6.0}
#: cell walls crossed per unit path for cells of unit width, isotropic flights: d <|u_x|>
WALLS_PER_PATH = {3: 1.5, 2: 4.0 / math.pi}


@dataclass(frozen=True)
class CellWork:
    """The cell grid's work per collision at a Scene (docs/engine-internals.md, "Cell
    width"): the grid's cell width, the crossings per collision X = 2 l g_d / w (the two
    partners fly 2 l, l the Enskog mean free path) and the pair tests per collision, two
    full 3^d-cell scans and a 3^(d-1)-cell slab per crossing of n w^d particles a cell.

    >>> from granlmp.scene import Scene
    >>> w = cell_work(Scene(dim=3, n_particles=4000, alpha=0.9, packing_fraction=0.005))
    >>> round(w.width, 2), round(w.crossings, 1)
    (3.74, 18.7)
    """

    dim: int
    width: float
    crossings: float
    pair_tests: float

    @property
    def cost(self) -> float:
        """Pair-test equivalents per collision, R X + pair tests (R = CROSSING_COST)."""
        return CROSSING_COST[self.dim] * self.crossings + self.pair_tests


def _rule_width(dim: int, n: float, min_width: float, box: float, r: float) -> float:
    """The C++ ``dilute_cell_width``: the w >= min_width (at most box/3) that minimises
    R X(w) + 2 3^d n w^d + X(w) 3^(d-1) n w^d, by bisection on its increasing slope."""
    hi = box / 3.0 * (1.0 - 1e-12)
    if not (r > 0 and n > 0 and hi > min_width):
        return min_width
    phi = min(n * (math.pi / 6 if dim == 3 else math.pi / 4), 0.6)
    chi = ((1 - 0.5 * phi) / (1 - phi) ** 3 if dim == 3
           else (1 - 7 * phi / 16) / (1 - phi) ** 2)
    a = 2.0 * WALLS_PER_PATH[dim] / (math.sqrt(2.0) * (math.pi if dim == 3 else 2.0) * n * chi)
    s3 = 3.0 ** dim

    def slope(w: float) -> float:
        return (-r * a / w**2 + 2 * dim * s3 * n * w ** (dim - 1)
                + (dim - 1) * a * s3 / 3 * n * w ** (dim - 2))

    if slope(min_width) >= 0:
        return min_width
    if slope(hi) <= 0:
        return hi
    lo, up = min_width, hi
    for _ in range(60):
        mid = 0.5 * (lo + up)
        lo, up = (mid, up) if slope(mid) < 0 else (lo, mid)
    return 0.5 * (lo + up)


def cell_work(scene: Scene) -> CellWork:
    """:class:`CellWork` of the grid the engine builds for ``scene`` (cells one largest
    contact distance wide at least, widened by the rule, then box / floor(box / w))."""
    d, n, box = scene.dim, scene.number_density, scene.box_length
    dmax = max(1.0, 0.5 * (1.0 + scene.size_ratio), scene.size_ratio) \
        if scene.n_impurities else 1.0
    w = _rule_width(d, n, dmax, box, CROSSING_COST[d])
    w = box / math.floor(box / w)
    phi = min(scene.packing_fraction, 0.6)
    chi = ((1 - 0.5 * phi) / (1 - phi) ** 3 if d == 3
           else (1 - 7 * phi / 16) / (1 - phi) ** 2)
    path = 1.0 / (math.sqrt(2.0) * (math.pi if d == 3 else 2.0) * n * chi)
    x = 2.0 * path * WALLS_PER_PATH[d] / w
    per_cell = n * w**d
    return CellWork(d, w, x, (2 * 3**d + x * 3 ** (d - 1)) * per_cell)


class EdmdEngine:
    """Event-driven exact hard spheres (:mod:`granlmp.edmd`)."""

    name = "edmd"
    settings_field: str | None = "edmd"
    hard_spheres = True
    runs_in_mpi_pool = True
    # two sizes, two sample densities and four packing fractions: the per-collision,
    # per-pair-test (the dilute probes: crossings), per-sample and fixed costs separate;
    # runs of 18-36 units of s, so that a replica's collisions take tens of milliseconds
    cost_probes = (CostProbe(400, 0.1, 18.0, 0.06, 1.0), CostProbe(1200, 0.1, 18.0, 0.06, 1.0),
                   CostProbe(1200, 0.25, 18.0, 0.6, 1.0), CostProbe(400, 0.25, 36.0, 0.6, 1.0),
                   CostProbe(1200, 0.005, 18.0, 0.6, 1.0), CostProbe(400, 0.02, 36.0, 0.6, 1.0))

    def run(self, scene: Scene, replica: int = 0, progress: bool = False,
            checkpoint: Any = None, final_checkpoint: bool = True) -> Trajectory:
        """One replica (:func:`granlmp.edmd.engine.run`; ``final_checkpoint=False``: no
        checkpoint of the finished state, for a caller that writes the Trajectory)."""
        from granlmp.edmd.engine import run

        return run(scene, replica=replica, progress=progress, checkpoint=checkpoint,
                   final_checkpoint=final_checkpoint)

    def default_workers(self) -> int:
        """One: a replica takes seconds, so processes would cost more than they save."""
        return 1

    def check_scene(self, scene: Scene) -> None:
        """Nothing beyond the Scene: the ``[edmd]`` settings are range-checked on
        construction (:mod:`granlmp.settings`) and every combination runs."""

    def cost_inputs(self, scene: Scene) -> CostInputs:
        """Particle-collisions per replica (``melt_collisions`` elastic ones per particle,
        then :func:`collisions_per_unit_s` over ``s_equilibrate + s_max``) and the cell
        grid's work, collisions (half the particle-collisions) times
        :attr:`CellWork.cost` pair tests: in dilute fluids crossings, not collisions, are
        the work, so the CPU per collision grows as the density falls."""
        c_pp = float(scene.edmd.melt_collisions) + collisions_per_unit_s(
            scene.dim, scene.packing_fraction) * (scene.s_equilibrate + scene.s_max)
        work = scene.n_total * c_pp
        return CostInputs(work=work, unit="particle-collisions",
                          extra_work=(0.5 * work * cell_work(scene).cost,),
                          extra_units=("pair tests",))

    def systematic_terms(self, scene: Scene | None) -> tuple[SystematicTerm, ...]:
        """None: hard spheres have no softness."""
        return ()

    def hard_sphere_limit(self, scene: Scene, results: Any, method: str = "correction",
                          out: Any = None, force: bool = False,
                          progress: bool = False) -> None:
        """None: the results are already hard spheres."""
        return None


ENGINE = EdmdEngine()
