"""The leading-order soft-sphere bias of a LAMMPS impurity Scene, in the form the
hard-sphere limit reads (:class:`granlmp.theory.softness.SoftnessBias`).

Each pair's contact time, reduced mass, contact distance and restitution scatter are those
of the run itself (:func:`granlmp.lammps.run_design.design`, its ``active_pairs``), so a
per-pair contact time is followed as the design sets it; the bias is
:func:`granlmp.theory.softness_mixture.impurity_bias` (tracer limit, docs/softness.md
"The impurity in the tracer limit").

Example::

    >>> from granlmp.scene import Scene
    >>> sc = Scene.from_dict({"dim": 3, "n_particles": 500, "alpha": 0.9,
    ...     "packing_fraction": 0.1, "tracers": {"kind": "impurity", "mass_ratio": 5.0,
    ...     "count": 2}}, warn=False)
    >>> b = scene_impurity_bias(sc)
    >>> b.zeta < 0 < b.D_einstein and b.phi > 0
    True
"""

from __future__ import annotations

from functools import lru_cache

from granlmp.scene import Scene
from granlmp.theory.softness import SoftnessBias
from granlmp.theory.softness_mixture import ImpurityBias, impurity_bias

__all__ = ["scene_impurity_bias", "scene_impurity_terms"]


@lru_cache(maxsize=64)
def _variance(e_lammps: float, dt_over_tc: float) -> float:
    """Collision-to-collision variance of a stepped contact's restitution."""
    from granlmp.lammps.contact import verlet_collision

    return float(verlet_collision(e_lammps, dt_over_tc)[0].var())


def scene_impurity_terms(scene: Scene) -> ImpurityBias:
    """:class:`granlmp.theory.softness_mixture.ImpurityBias` at the contacts of the Scene's
    LAMMPS run (each pair's t_c and its restitution scatter at its dt/t_c)."""
    from granlmp.lammps.run_design import design

    ds = design(scene, placement="random")  # the pairs only: no lattice start is planned
    ff, f0 = ds.pairs[0], ds.pairs[1]
    return impurity_bias(scene.dim, scene.packing_fraction, scene.alpha, scene.alpha0,
                         float(scene.mass_ratio), float(scene.size_ratio), tc_ff=ff.tc,
                         tc_0f=f0.tc, var_ff=_variance(ff.e_lammps, ff.dt / ff.tc),
                         var_0f=_variance(f0.e_lammps, f0.dt / f0.tc))


def scene_impurity_bias(scene: Scene) -> SoftnessBias:
    """SoftnessBias of an impurity Scene's LAMMPS run: ``zeta`` the fluid's (= zeta0* in the
    HCS, Eq. 3.18), ``collisions_per_s`` the fluid's counted collisions, ``nu`` the
    impurity's velocity relaxation rate, ``D_einstein`` the impurity's D0* (Eq. 4.7),
    ``phi`` the temperature ratio (Eq. 3.16), ``structure`` delta ln g_0f(sigma_01)."""
    b = scene_impurity_terms(scene)
    fluid_count = b.structure_ff + b.ff.shortening - 0.5 * b.energy_ff
    return SoftnessBias(tc=b.ff.tc, zeta=b.zeta0, collisions_per_s=fluid_count, nu=b.gamma,
                        D_einstein=b.D0, structure=b.structure_0f, phi=b.phi)
