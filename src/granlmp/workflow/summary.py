"""From trajectories to the :class:`RunSummary` that results_<engine>.json and --json carry."""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from granlmp._version import __version__
from granlmp.analysis import DiffusionAnalysis
from granlmp.analysis.budget import FiniteSize, error_budget
from granlmp.analysis.homogeneity import homogeneity_report
from granlmp.engines import get_engine
from granlmp.io import finite_tree
from granlmp.scene import Scene
from granlmp.trajectory import Trajectory
from granlmp.workflow.run_summary import RunSummary

__all__ = ["RunSummary", "summarize", "scene_theory", "box_term", "softness_bias",
           "ANALYSIS_VERSION", "RESULT_KEYS"]

# Bumped whenever the analysis of unchanged trajectories would give other numbers, so
# cached results are re-analysed (from the kept trajectories, without a rerun).
ANALYSIS_VERSION = 13

# Keys scripts may rely on (documented in docs/analysis.md, "Results on disk").
RESULT_KEYS = (
    "engine", "D_einstein", "D_einstein_err", "D_green_kubo", "D_green_kubo_err",
    "D_theory", "D_theory_sonine2", "phi_measured", "zeta_measured", "omega1_fit",
    "collisions_per_particle", "wall_s", "cpu_s", "error_budget", "flags",
)


def scene_theory(scene: Scene) -> dict[str, float]:
    """The closed-form theory table (granlmp.theory) for a Scene's physics, a fresh dict
    (cached in the process and on disk, :mod:`granlmp.theory.table_cache`: the
    finite-element D* costs as much as a planned engine run)."""
    from granlmp.theory.table_cache import cached_theory_table

    return cached_theory_table(scene.dim, scene.packing_fraction, scene.alpha, scene.alpha0,
                               scene.mass_ratio, scene.size_ratio)


def softness_bias(scene: Scene, engine: str) -> float | None:
    """The raw D*'s leading-order soft-sphere bias of ``engine`` at the Scene's settings
    (LAMMPS: docs/softness.md), or None (hard spheres, or not derived)."""
    terms = {t.name: t for t in get_engine(engine).systematic_terms(scene)}
    return terms["softness"].raw if "softness" in terms else None


def _box_corrected(scene: Scene, D: float | None, D_err: float | None,
                   fit_range: list[float] | None) -> dict[str, float | None]:
    """D_einstein with the periodic box's term removed (elastic 3D; None otherwise)."""
    from granlmp.theory.finite_size import box_corrected

    bc = None
    if D is not None and fit_range is not None:
        try:
            err = D_err if D_err is not None and math.isfinite(D_err) else 0.0
            bc = box_corrected(scene, D, err, (fit_range[0], fit_range[1]))
        except ValueError:  # a window too short for the mode sum: not assessed
            bc = None
    if bc is None or not all(math.isfinite(x) for x in bc):
        return {"D_einstein_box_corrected": None, "D_einstein_box_corrected_err": None}
    return {"D_einstein_box_corrected": float(bc[0]), "D_einstein_box_corrected_err": float(bc[1])}


def box_term(scene: Scene, r: Any) -> float | None:
    """The error budget's finite_size component: |box term| / D* for the run's box and
    window (theory.finite_size, docs/finite-size.md); None where it is not assessed."""
    from granlmp.theory.finite_size import finite_size_term

    if r.D_einstein is None or not r.fit_range:
        return None
    try:
        term = finite_size_term(scene, D_star=r.D_einstein, D_star_err=r.D_einstein_err,
                                fit_range=(r.fit_range[0], r.fit_range[1]))
    except ValueError:  # a window too short for the mode sum
        return None
    return None if term is None or not math.isfinite(term[0]) else abs(float(term[0]))


def summarize(trajectories: list[Trajectory], engine: str,
              analysis: DiffusionAnalysis | None = None,
              zeta_reference: tuple[float, float] | None = None,
              finite_size: FiniteSize = box_term) -> RunSummary:
    """Analyse ``trajectories`` (replicas of one Scene) and set them beside the theory.

    ``error_budget`` (Einstein D*) and ``error_budget_green_kubo`` come from
    :func:`granlmp.analysis.budget.error_budget` with the engine's own systematic terms
    (``zeta_reference``: the pure fluid's measured cooling rate, ``finite_size``: its
    hook); impurity Scenes get ``tracer_limit``, the values corrected to one impurity in a
    pure fluid, which the budget is of; ``flags`` lists every reason a number should not
    be quoted (homogeneity flags, ``not_dilute``, ``non_diffusive_window``). Engines with
    a hard-sphere limit attach its leading-order estimate as ``hard_sphere_limit``.

    >>> res = summarize(trajectories, "edmd")              # doctest: +SKIP
    >>> res.D_einstein_over_theory, res.flags              # doctest: +SKIP
    """
    scene = trajectories[0].scene
    if analysis is None:
        analysis = DiffusionAnalysis(trajectories).run()
    r = analysis.results
    th = scene_theory(scene)
    measured = {k: finite_tree(v) for k, v in r.to_dict().items()}
    out = RunSummary(engine=engine, scene_key=scene.key(), code_version=__version__,
                     analysis_version=ANALYSIS_VERSION, **measured, **_theory_fields(th))
    bc = _box_corrected(scene, out.D_einstein, out.D_einstein_err, r.fit_range)
    out.D_einstein_box_corrected = bc["D_einstein_box_corrected"]
    out.D_einstein_box_corrected_err = bc["D_einstein_box_corrected_err"]
    # None when its observable is left out
    out.D_einstein_over_theory = _over(out.D_einstein, th["D"])
    out.D_green_kubo_over_theory = _over(out.D_green_kubo, th["D"])
    cpp = [float(t.collisions_per_particle[-1]) for t in trajectories]
    out.collisions_per_particle = float(np.mean(cpp))
    out.wall_s = float(sum(t.meta.get("wall_s", 0.0) for t in trajectories))
    out.cpu_s = float(sum(t.meta.get("cpu_s", 0.0) for t in trajectories))
    out.homogeneity = homogeneity_report(trajectories)
    out.theory = {k: finite_tree(v) for k, v in th.items()}
    out.engine_meta = trajectories[0].meta
    out.complete = all(t.complete for t in trajectories)
    # the box term and the engine's terms are on the Einstein D*: computed once, for both
    eng = get_engine(engine)
    fs = finite_size(scene, r) if callable(finite_size) else finite_size
    terms = eng.systematic_terms(scene)
    budgets = [error_budget(analysis, scene, engine, estimator=e, finite_size=fs,
                            terms=terms, zeta_reference=zeta_reference)
               for e in ("einstein", "green_kubo")]
    out.error_budget = finite_tree(budgets[0].to_dict()) if budgets[0] else None
    out.error_budget_green_kubo = finite_tree(budgets[1].to_dict()) if budgets[1] else None
    flags = out.homogeneity_flags
    for b in budgets:
        flags += [f for f in (b.flags if b else ()) if f not in flags]
    notes = _flag_notes(scene, th, out)
    out.flags = flags + [f for f in notes if f not in flags]
    out.flag_notes = notes or None
    out.zeta_reference = None if zeta_reference is None else list(zeta_reference)
    out.tracer_limit = _tracer_limit(scene, out)
    limit = eng.hard_sphere_limit(scene, out)  # leading order: costs nothing to attach
    if limit is not None:
        out.hard_sphere_limit = finite_tree(limit.to_dict())
    return out


def _flag_notes(scene: Scene, th: dict[str, float], out: RunSummary) -> dict[str, str]:
    """The sentences of the flags that need one: ``theory_breakdown`` where the theory
    has no answer for the impurity (:func:`granlmp.theory.breakdown`), and
    ``non_diffusive_window`` where the run is too short for the window [5/omega1*, s_max/3]
    (the Einstein D* then comes from a window that still holds the velocity relaxation)."""
    notes: dict[str, str] = {}
    if scene.tracers.kind == "impurity":
        why = _breakdown(scene.dim, scene.packing_fraction, scene.alpha, scene.alpha0,
                         scene.mass_ratio, scene.size_ratio)
        if why is not None:
            notes["theory_breakdown"] = why
    if out.fit_range and not out.diffusive:
        w1 = out.omega1_fit or th.get("omega1")  # the window's own omega1*, else theory's
        # diffusive when 5/omega1* <= 0.7 s_max/3 (DiffusionAnalysis._fit_window)
        need = f"; s_max >= {15.0 / 0.7 / w1:.3g} makes it diffusive" if w1 and w1 > 0 else ""
        notes["non_diffusive_window"] = (
            f"the fit window s in [{out.fit_range[0]:.3g}, {out.fit_range[1]:.3g}] starts "
            f"before the velocities have relaxed (5/omega1*, Eq. 4.6): the Einstein D* is "
            f"biased low and is no measurement of D*{need}")
    return notes


@functools.lru_cache(maxsize=256)
def _breakdown(dim: int, eta: float, alpha: float, alpha0: float, mass_ratio: float,
               size_ratio: float) -> str | None:
    from granlmp.theory import breakdown

    return breakdown(dim, eta, alpha, alpha0, mass_ratio, size_ratio)


def _tracer_limit(scene: Scene, out: RunSummary) -> dict[str, Any] | None:
    """Impurity Scenes: D*, its Green-Kubo form and phi corrected to the tracer limit
    (granlmp.theory.tracer_limit), the values the error budget is of; None otherwise."""
    from granlmp.theory.tracer_limit import box_free_D, to_tracer_limit, tracer_correction

    if scene.n_impurities == 0:
        return None
    D = box_free_D(scene, out.D_einstein, out.D_einstein_err, out.fit_range)
    c = tracer_correction(scene.dim, scene.packing_fraction, scene.alpha, scene.n_particles,
                          scene.n_impurities, scene.mass_ratio, scene.size_ratio,
                          scene.alpha0, scene.alpha00, D_measured=D)
    t = to_tracer_limit(c, out.D_einstein, out.D_einstein_err, out.D_green_kubo,
                        out.D_green_kubo_err, out.phi_measured, out.phi_measured_err,
                        out.D_theory)
    return finite_tree(t.to_dict())


def _over(value: float | None, theory: float) -> float | None:
    return value / theory if value is not None else None


def _theory_fields(th: dict[str, Any]) -> dict[str, Any]:
    """The theory's RunSummary fields (granlmp.theory.theory_table keys)."""
    return {"D_theory": th["D"], "D_theory_sonine2": finite_tree(th.get("D_sonine2")),
            "D_theory_enskog": finite_tree(th["D_enskog"]), "phi_theory": th["phi"],
            "zeta_theory": th["zeta"], "zeta_theory_a2": th["zeta_a2"],
            "omega1_theory": th["omega1"]}
