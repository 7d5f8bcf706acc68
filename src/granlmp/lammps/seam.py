"""The LAMMPS engine as the registry sees it (:class:`granlmp.engines.Engine`).

Soft spheres: a Hookean contact fitted to the restitution, so the engine adds the
``softness`` term to the error budget (:func:`granlmp.lammps.hard_sphere_limit.softness_term`)
and every result carries its hard-sphere limit.

>>> from granlmp.engines import get_engine
>>> get_engine("lammps").settings_field
'lammps'
"""

from __future__ import annotations

import os
from typing import Any

from granlmp.engines import CostInputs, CostProbe, SystematicTerm
from granlmp.scene import Scene
from granlmp.trajectory import Trajectory


class LammpsEngine:
    """Calibrated soft spheres in LAMMPS (:mod:`granlmp.lammps`)."""

    name = "lammps"
    settings_field: str | None = "lammps"
    hard_spheres = False
    # inside an mpi4py.futures worker mpi4py has bound its MPI library before LAMMPS loads
    # the wheel's libmpi, and a LAMMPS instance there hangs (mpi4py 4.1, mpich 5.0 wheel)
    runs_in_mpi_pool = False
    # two sizes, two sample densities and two packing fractions: the per-step, per-sample
    # and fixed costs separate in the fit
    cost_probes = (CostProbe(300, 0.1, 0.4, 0.02, 0.2), CostProbe(800, 0.1, 0.4, 0.02, 0.2),
                   CostProbe(800, 0.25, 0.8, 0.2, 0.2))

    def run(self, scene: Scene, replica: int = 0, progress: bool = False,
            checkpoint: Any = None) -> Trajectory:
        from granlmp.lammps.engine import run

        return run(scene, replica=replica, progress=progress, checkpoint=checkpoint)

    def default_workers(self) -> int:
        """Every core: one serial LAMMPS process per replica."""
        return os.cpu_count() or 1

    def check_scene(self, scene: Scene) -> None:
        """LammpsSettingsError (a SceneError) naming the ``lammps.*`` setting whose
        combination cannot give a faithful run
        (:func:`granlmp.lammps.run_design.check_settings`)."""
        from granlmp.lammps.run_design import check_settings

        check_settings(scene)

    def cost_inputs(self, scene: Scene) -> CostInputs:
        """Atom-steps per replica: the equilibration and production steps of
        :func:`granlmp.lammps.inputs.run_counts`."""
        from granlmp.lammps.inputs import run_counts
        from granlmp.lammps.run_design import design

        c = run_counts(design(scene))
        return CostInputs(work=float(scene.n_total * (c["nequil"] + c["nprod"])),
                          unit="atom-steps")

    def systematic_terms(self, scene: Scene) -> tuple[SystematicTerm, ...]:
        """``softness``: the leading-order soft-sphere bias of the raw D* and the error of
        its correction (docs/softness.md); not assessed for impurity Scenes."""
        from granlmp.lammps.hard_sphere_limit import softness_term

        term = softness_term(scene)
        if term is None:
            return (SystematicTerm("softness", None, "not assessed"),)
        return (SystematicTerm(
            "softness", abs(term[0]),
            "leading-order soft-sphere bias of the raw value; --hard-sphere-limit removes it",
            term[1], "error of the hard-sphere correction (results' hard_sphere_limit); the "
            f"raw value is off by {term[0]:+.2%} at the Scene's settings"),)

    def hard_sphere_limit(self, scene: Scene, results: Any, method: str = "correction",
                          out: Any = None, force: bool = False, progress: bool = False) -> Any:
        """:func:`granlmp.lammps.hard_sphere_limit.limit_for_run`: the leading-order
        correction, or ``richardson`` (a second, softer run in ``out``)."""
        from granlmp.lammps.hard_sphere_limit import limit_for_run

        return limit_for_run(scene, results, out, method, force=force, progress=progress,
                             engine=self.name)


ENGINE = LammpsEngine()
