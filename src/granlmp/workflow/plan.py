"""``granlmp plan``: the cheapest run whose predicted error budget on D* is at most a target.

The planner fixes what the physics fixes and measures what it cannot predict (the
numbers are the defaults of :class:`PlanRules`):

* N: at most the cap, the largest box at most 0.8 of the smaller of the HCS shear and
  clustering instability lengths (:func:`granlmp.theory.instability_lengths`), at most
  2000 particles and never below the validator's smallest box (:func:`particles_for`);
  in d = 3 the smallest box (at least the validator's and one with k_min lambda <= 0.5)
  whose theory box term (:func:`granlmp.theory.finite_size.finite_size_term`, no
  simulation) with its uncertainty is at most half the target, else the box with the
  smallest term (:mod:`granlmp.workflow.plan_box`: the CPU to reach a statistical error
  does not grow as the box shrinks, the box term decides); in d = 2 (no box term) the
  cap. The probe runs at the chosen N and the predicted budget carries its box term;
* ``sample_interval`` resolves the initial decay of C_vv* (at most 0.1/omega1*, Eq. 4.6),
  ``s_max`` = 40/omega1*, so that the default fit window [5/omega1*, s_max/3] is
  diffusive, doubled and quadrupled while the probed floor is not below the target (a
  longer window dilutes the approach of D*(s) to its plateau that the late-minus-early
  rule reads as drift); ``s_equilibrate`` = 3;
* impurities (when m0/m, sigma0/sigma or alpha0 differ from the fluid): as many as keep
  the uncertainty of the tracer-limit correction (:mod:`granlmp.theory.tracer_limit`, the
  budget's concentration term) within ``concentration_share`` of the target, at most
  N/10 (:func:`dilute_impurity_count`); many impurities per box buy statistics, the
  correction takes D0* and phi to the tracer limit;
* a probe: 16 event-driven replicas of that Scene (other seeds than the planned run)
  give the relative spread of D* between replicas, sigma_1, the fit-window drift (the
  error budget's late-minus-early rule) and the concentration term. The statistical
  term of B replicas is t_B sigma_1/sqrt(B) (t_B the Student factor the analysis
  applies); the fit-window term is the probe's drift where the probe resolves it (2
  sigma); an unresolved drift grows the probe until it resolves drifts of the target's
  size (at most 256 replicas) and otherwise counts only at its error scaled to the run
  (:meth:`Probe.window_term`), never as a floor at its point estimate. B is the smallest
  number >= 8 that keeps the total (quadrature) at most the target;
* the LAMMPS step is refined for the sample grid in every plan (:func:`lammps_step_for_grid`;
  the event-driven engine ignores it, and the planned Scene also runs in LAMMPS), but
  only the planned engine is validated: ``engine="lammps"`` checks the planned Scene
  (:func:`granlmp.lammps.run_design.check_settings`); for an event-driven plan a LAMMPS
  refusal is a note beside the LAMMPS CPU, never an error;
* CPU from :mod:`granlmp.workflow.cost_model` (calibrated on the machine it runs on,
  cached); a plan above ``cpu_cap_s`` (3600 CPU s) is reported as not reachable (a slowly
  relaxing impurity whose diffusive window, from 5/omega1*, costs more), and a state
  whose probe would cost more than ``probe_cpu_cap_s`` (300 CPU s) is not probed and
  quotes no error.

Where the target is not above the systematic floor (the drift, box and concentration terms,
which more replicas do not reduce), or no stable box exists, the plan says so
(``reachable = False``), gives the best reachable error and plans for the floor plus half
of it in statistics. Measurements behind the rules: docs/error-budget.md, "Planning a run".

Example
-------
>>> p = plan(3, 0.1, 0.9, target_error=0.03)                 # doctest: +SKIP
>>> p.scene.n_particles, p.scene.n_replicas, round(p.predicted_rel_error, 3)  # doctest: +SKIP
(281, 8, 0.016)
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import Any

from granlmp.analysis.budget import COMPONENTS, ErrorBudget
from granlmp.engines import engine_names, get_engine
from granlmp.scene import MIN_BOX_DIAMETERS, Scene, SceneError
from granlmp.theory import number_density
from granlmp.workflow.cost_model import CostPrediction, cost_model
from granlmp.workflow.plan_box import BoxChoice, box_for_target
from granlmp.workflow.plan_probe import (
    PROBE_SEED,
    Probe,
    predicted_budget,
    replicas_for,
    run_probe,
    systematic_floor,
)
from granlmp.workflow.plan_rules import RULES, PlanRules

__all__ = ["PROBE_SEED", "RULES", "Plan", "PlanRules", "Probe", "base_scene",
           "choose_particles", "dilute_impurity_count", "format_plan", "lammps_step_for_grid",
           "particles_for", "plan", "predicted_budget", "replicas_for", "run_probe",
           "sample_interval_for", "systematic_floor", "with_particles"]

_NICE_INTERVALS = (0.1, 0.05, 0.025, 0.02, 0.01, 0.005, 0.002, 0.001)




@dataclass(frozen=True)
class Plan:
    """A planned Scene with its predicted error budget and CPU cost per engine."""

    scene: Scene
    engine: str
    target_error: float
    predicted_rel_error: float
    error_budget: ErrorBudget
    #: predicted CPU seconds (engine + analysis) of the whole run, per engine
    predicted_cpu_s: dict[str, float]
    cost: dict[str, CostPrediction]
    reachable: bool
    #: the smallest total error this state allows (the systematic floor), None if unstable
    best_reachable_error: float | None
    probe: Probe | None
    notes: list[str] = field(default_factory=list)
    #: how N was chosen (None for a plan built without the box rule)
    box: BoxChoice | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON form; keys ``scene``, ``predicted_cpu_s``, ``predicted_rel_error``,
        ``error_budget`` and the rest of the plan."""
        return {
            "scene": self.scene.to_dict(), "engine": self.engine,
            "target_error": self.target_error,
            "predicted_rel_error": (self.predicted_rel_error if math.isfinite(
                self.predicted_rel_error) else None),  # None: no error quoted
            "error_budget": self.error_budget.to_dict(),
            "predicted_cpu_s": dict(self.predicted_cpu_s),
            "cost": {k: {**asdict(v), "total_s": v.total_s} for k, v in self.cost.items()},
            "reachable": self.reachable, "best_reachable_error": self.best_reachable_error,
            "probe": None if self.probe is None else {
                **{k: v for k, v in asdict(self.probe).items() if k != "budget"},
                "budget": self.probe.budget.to_dict()},
            "notes": list(self.notes),
            "box": None if self.box is None else asdict(self.box),
        }


# ------------------------------------------------------------------------ rules
def particles_for(dim: int, eta: float, alpha: float, rules: PlanRules = RULES,
                  size_ratio: float = 1.0) -> tuple[int, bool]:
    """(N, stable): the largest N <= n_max whose box side stays below box_fraction of the
    smaller HCS instability length, and never below the validator's smallest box;
    ``stable`` is False when even that smallest box exceeds the instability length."""
    from granlmp.theory import instability_lengths

    lengths = instability_lengths(dim, eta, alpha)
    lc = min(lengths.get("shear", math.inf), lengths.get("clustering", math.inf))
    n = rules.n_max
    nd = number_density(dim, eta)
    if math.isfinite(lc):
        n = min(n, int(nd * (rules.box_fraction * lc) ** dim))
    big = max(1.0, size_ratio)
    n_box = math.ceil(nd * (MIN_BOX_DIAMETERS * big) ** dim)
    return max(n, n_box), (MIN_BOX_DIAMETERS * big) < lc


def sample_interval_for(omega1: float) -> float:
    """The largest of 0.1, 0.05, 0.025, ... at most 0.1/omega1* (C_vv* resolved: the
    trapezoidal Green-Kubo integral is then exact to ~0.1%)."""
    for dt in _NICE_INTERVALS:
        if dt <= 0.1 / omega1:
            return dt
    return _NICE_INTERVALS[-1]


def dilute_impurity_count(scene: Scene, rules: PlanRules = RULES,
                          target: float | None = None) -> int:
    """The most impurities (at least 1, at most n_particles/10): with a ``target``, those
    whose tracer-limit correction (:func:`granlmp.theory.tracer_limit.largest_count`) is
    uncertain by at most ``concentration_share`` of it; without, those whose estimated
    shift of the fluid's cooling rate (granlmp.theory.mixture.cooling_shift, the HCS of
    the binary mixture) stays within ``max_cooling_shift``."""
    from granlmp.theory.mixture import cooling_shift

    if target is not None:
        from granlmp.theory.tracer_limit import largest_count

        return largest_count(scene.dim, scene.packing_fraction, scene.alpha,
                             scene.n_particles, rules.concentration_share * target,
                             scene.mass_ratio, scene.size_ratio, scene.alpha0,
                             scene.alpha00)

    def ok(k: int) -> bool:
        c = cooling_shift(scene.dim, scene.packing_fraction, scene.alpha, scene.n_particles,
                          k, scene.mass_ratio, scene.size_ratio, scene.alpha0,
                          scene.alpha00)
        return abs(c.shift) <= rules.max_cooling_shift

    lo, hi = 1, max(1, scene.n_particles // 10)
    if ok(hi):
        return hi
    while hi - lo > 1:  # the shift grows with the count: bisect
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def _check_args(target_error: float, engine: str) -> None:
    if isinstance(target_error, bool) or not isinstance(target_error, (int, float)) \
            or not math.isfinite(target_error) or not 0.0 < target_error < 1.0:
        raise SceneError("target_error", f"must be a relative error in (0, 1), got "
                         f"{target_error!r}")
    if engine not in engine_names():
        raise SceneError("engine", f"must be one of {engine_names()}, got {engine!r}")


def base_scene(dim: int, packing_fraction: float, alpha: float, alpha0: float | None = None,
               mass_ratio: float = 1.0, size_ratio: float = 1.0,
               rules: PlanRules = RULES) -> tuple[Scene, bool, list[str]]:
    """The planned Scene before the replica count and the box choice: N at the cap, s_max,
    sample_interval, impurities from the rules above (validated; a bad parameter raises
    SceneError naming it)."""
    from granlmp.theory import omega1_star

    impurity = mass_ratio != 1.0 or size_ratio != 1.0 or (alpha0 is not None
                                                          and alpha0 != alpha)
    tr: dict[str, Any] = {"kind": "impurity", "mass_ratio": mass_ratio,
                          "size_ratio": size_ratio} if impurity else {"kind": "self"}
    if impurity and alpha0 is not None:
        tr["alpha0"] = alpha0
    # validate the physics first (messages name the field) with a box that surely fits
    raw = {"dim": dim, "n_particles": 10**6, "packing_fraction": packing_fraction,
           "alpha": alpha, "tracers": tr}
    Scene.from_dict(raw, warn=False)
    notes = []
    n, stable = particles_for(dim, packing_fraction, alpha, rules, size_ratio)
    if not stable:
        notes.append("no box of at least 5 diameters stays below the HCS instability "
                     "length: the cooling state will not stay homogeneous")
    w1 = float(omega1_star(dim, packing_fraction, alpha, alpha0, mass_ratio, size_ratio))
    dt = sample_interval_for(w1)
    s_max = max(1.0, math.ceil(rules.s_max_omega1 / w1 / 0.5) * 0.5)
    scene = Scene.from_dict({**raw, "n_particles": n, "s_equilibrate": rules.s_equilibrate,
                             "s_max": s_max, "sample_interval": dt, "n_replicas": 1,
                             "tracers": tr}, warn=False)
    if impurity:
        scene = scene.replace(**{"tracers.count": dilute_impurity_count(scene, rules)})
    notes.append(f"cap N = {n}: box {scene.box_length:.3g} sigma, at most "
                 f"{rules.box_fraction} of the instability lengths and {rules.n_max} "
                 "particles; s_max = "
                 f"{s_max:g} = {rules.s_max_omega1:g}/omega1* (omega1* = {w1:.3g}), "
                 f"sample_interval {dt:g}")
    # the step is refined for every plan, so the planned Scene runs in LAMMPS too (the demo
    # runs both engines on it); only a LAMMPS plan checks the LAMMPS settings
    return lammps_step_for_grid(scene, notes), stable, notes


def lammps_step_for_grid(scene: Scene, notes: list[str]) -> Scene:
    """``scene`` with a LAMMPS step fine enough for the planned sample interval
    (:func:`granlmp.lammps.run_design.largest_dt_over_tc`), unchanged where the default is.

    With the contact in ``lammps.tc`` the contact is shortened (to two significant digits)
    at the same dt/t_c: the same steps as a finer dt_over_tc, with a smaller softness bias
    and the calibrated restitution scatter of the default dt/t_c. A Scene that names
    ``lammps.tc_over_tau`` keeps its contact and has ``dt_over_tc`` lowered.

    >>> sc = Scene.from_dict({"dim": 3, "n_particles": 600, "packing_fraction": 0.3,
    ...                       "alpha": 0.9, "sample_interval": 0.01}, warn=False)
    >>> fixed = lammps_step_for_grid(sc, [])
    >>> fixed.lammps.dt_over_tc, fixed.lammps.tc < sc.lammps.tc
    (0.1, True)
    """
    from granlmp.lammps.run_design import SAMPLE_GRID_STEPS, contact_time, largest_dt_over_tc

    st = scene.lammps
    top = largest_dt_over_tc(scene)
    if top >= st.dt_over_tc:
        return scene
    why = f"samples every {scene.sample_interval:g} need {SAMPLE_GRID_STEPS} steps between them"
    if st.tc_over_tau is None:
        tc = _two_digits_down(contact_time(scene) * top / st.dt_over_tc)
        notes.append(f"lammps.tc = {tc:.2g} (t_c {contact_time(scene):.3g} by default): {why}"
                     f"; a shorter contact at dt/t_c = {st.dt_over_tc:g} takes the steps of a "
                     "finer dt/t_c with a smaller softness bias")
        return scene.replace(**{"lammps.tc": tc})
    dt_tc = _two_digits_down(top)
    notes.append(f"lammps.dt_over_tc = {dt_tc:.2g} (default {st.dt_over_tc:g}): {why}")
    return scene.replace(**{"lammps.dt_over_tc": dt_tc})


def _two_digits_down(x: float) -> float:
    """``x`` rounded down to two significant digits (0.086, not 0.08600000000000001)."""
    unit = 10.0 ** (math.floor(math.log10(x)) - 1)
    return float(f"{math.floor(x / unit) * unit:.2g}")


# ------------------------------------------------------------------------- plan
def plan(dim: int, packing_fraction: float, alpha: float, alpha0: float | None = None,
         mass_ratio: float = 1.0, size_ratio: float = 1.0, *, target_error: float,
         engine: str = "edmd", rules: PlanRules = RULES, use_cache: bool = True) -> Plan:
    """The cheapest run whose predicted total error on D* (Einstein) is at most
    ``target_error`` (relative, one sigma), with its predicted CPU per engine.

    Raises SceneError naming the bad parameter. See the module docstring for the rules.
    """
    _check_args(target_error, engine)
    scene, stable, notes = base_scene(dim, packing_fraction, alpha, alpha0, mass_ratio,
                                      size_ratio, rules)
    too_dear = _probe_over_cap(scene, rules, rules.probe_replicas)
    if too_dear is not None:
        return _capped_plan(scene, engine, target_error, too_dear, notes)
    scene, probe, box = _longest_useful(scene, engine, target_error, rules, use_cache,
                                        notes)
    floor = systematic_floor(probe, engine, target_error)
    goal = _goal(target_error, floor)
    if goal > target_error:
        notes.append(f"target {target_error:.3g} is not above the systematic floor "
                     f"{floor:.3g} ({_floor_terms(probe, target_error)}); planned for "
                     f"{goal:.3g}")
    b = replicas_for(probe, goal, engine, rules, window_target=target_error)
    reachable = stable and floor < target_error and b is not None
    if b is None:
        b = rules.max_replicas
        notes.append(f"the target needs more than {b} replicas")
    scene = scene.replace(n_replicas=b)
    get_engine(engine).check_scene(scene)  # only the planned engine's settings (exit 2)
    budget = predicted_budget(probe, b, engine, target_error)
    cost, cpu = _costs(scene, engine, notes)
    if cpu.get(engine, 0.0) > rules.cpu_cap_s:
        reachable = False
        notes.append(f"the planned run is predicted at {cpu[engine]:.3g} CPU s, above the "
                     f"cap of {rules.cpu_cap_s:g} CPU s (PlanRules.cpu_cap_s)")
    return Plan(scene=scene, engine=engine, target_error=float(target_error),
                predicted_rel_error=float(budget.total or 0.0), error_budget=budget,
                predicted_cpu_s=cpu, cost=cost, reachable=reachable,
                best_reachable_error=floor if stable else None, probe=probe, notes=notes,
                box=box)


def _probe_over_cap(scene: Scene, rules: PlanRules, n: int) -> str | None:
    """Why a probe of ``n`` event-driven replicas of ``scene`` is not run (its predicted
    CPU above ``probe_cpu_cap_s``), or None. The window [5/omega1*, s_max/3] of a slowly relaxing
    impurity (small omega1*) needs a long s_max: this is where such a state stops."""
    try:
        cpu = cost_model("edmd", scene.dim).predict(scene.replace(n_replicas=n)).total_s
    except (ImportError, RuntimeError, OSError):  # no cost model: probe anyway
        return None
    if cpu <= rules.probe_cpu_cap_s:
        return None
    return (f"a diffusive window needs s_max = {scene.s_max:g} (the window starts at "
            f"5/omega1*); a probe of {n} event-driven replicas of N = {scene.n_particles} "
            f"is predicted at {cpu:.3g} CPU s, above the cap of {rules.probe_cpu_cap_s:g} "
            "CPU s (PlanRules.probe_cpu_cap_s): no error is quoted")


def _capped_plan(scene: Scene, engine: str, target: float, why: str,
                 notes: list[str]) -> Plan:
    """The plan of a state whose window cannot become diffusive within the CPU cap: not
    reachable, no error quoted (predicted_rel_error NaN), the reason in the notes."""
    notes.append(why)
    budget = ErrorBudget(notes={"statistical": "not probed: " + why})
    return Plan(scene=scene, engine=engine, target_error=float(target),
                predicted_rel_error=math.nan, error_budget=budget, predicted_cpu_s={},
                cost={}, reachable=False, best_reachable_error=None, probe=None,
                notes=notes, box=None)


def _resolving_probe(sc: Scene, engine: str, target: float, rules: PlanRules,
                     use_cache: bool, probe: Probe, notes: list[str]) -> Probe:
    """``probe``, or a larger probe of ``sc`` (up to ``max_probe_replicas``, within the
    memory and CPU caps) while its drift is unresolved and its resolution
    (drift_sigmas x error) is coarser than the target: an unresolved drift calls for a
    probe that resolves drifts of the target's size, not for a floor at its estimate."""
    k = rules.drift_sigmas
    while not probe.drift_resolved(k) and k * probe.drift_err > target \
            and probe.n_replicas < rules.max_probe_replicas:
        n0 = probe.n_replicas
        n = min(rules.max_probe_replicas,
                max(2 * n0, math.ceil(n0 * (k * probe.drift_err / target) ** 2)))
        if _probe_bytes(sc, n) > rules.probe_memory_bytes or _probe_over_cap(sc, rules, n):
            break
        probe = run_probe(sc, engine, n, use_cache)
    if not probe.drift_resolved(k) and k * probe.drift_err > target:
        notes.append(f"fit-window drift {probe.drift:+.2%} ± {probe.drift_err:.2%} not "
                     f"resolved by the probe of {probe.n_replicas} replicas, which resolves "
                     f"drifts above {k * probe.drift_err:.2%}: counted at its error scaled "
                     "to the planned replicas")
    return probe


def _probe_bytes(sc: Scene, n: int) -> int:
    """Bytes of positions and velocities a probe of ``n`` replicas holds."""
    return 2 * 8 * sc.dim * sc.n_tracers * sc.n_samples * n


def choose_particles(scene: Scene, target: float, rules: PlanRules = RULES) -> BoxChoice:
    """The box of ``scene`` (at the cap N, with its s_max and sample interval) for
    ``target``: :func:`granlmp.workflow.plan_box.box_for_target` with the rules' box
    fields (theory only, no simulation)."""
    return box_for_target(scene, scene.n_particles, target, rules.box_share,
                          rules.box_candidates, rules.max_kmin_lambda, rules.box_rule)


def with_particles(scene: Scene, n: int, rules: PlanRules = RULES,
                   target: float | None = None) -> Scene:
    """``scene`` with ``n`` particles (and, for impurities, the count of that box for
    ``target``: :func:`dilute_impurity_count`)."""
    if scene.tracers.kind != "impurity":
        return scene if n == scene.n_particles else scene.replace(n_particles=n)
    sc = scene.replace(n_particles=n, **{"tracers.count": 1})  # valid in any box
    return sc.replace(**{"tracers.count": dilute_impurity_count(sc, rules, target)})


def _longest_useful(scene: Scene, engine: str, target: float, rules: PlanRules,
                    use_cache: bool, notes: list[str]) -> tuple[Scene, Probe, BoxChoice]:
    """The first s_max of s_max x ``s_max_factors`` whose probed floor is below the target
    (the late-minus-early drift of a short window still holds the approach of D*(s) to
    its plateau, a longer window dilutes it), else the one with the lowest floor; the box
    is chosen for each s_max (the box term depends on the fit window). A candidate whose
    probe would hold more than ``probe_memory_bytes`` of samples or cost more than
    ``cpu_cap_s`` is skipped, and no longer window is tried once the probe's drift is not
    resolved (:func:`_resolving_probe` has grown that probe)."""
    best: tuple[float, Scene, Probe, BoxChoice] | None = None
    for f in rules.s_max_factors:
        sc = scene if f == 1 else scene.replace(s_max=scene.s_max * f)
        box = choose_particles(sc, target, rules)
        sc = with_particles(sc, box.n_particles, rules, target)
        mem = _probe_bytes(sc, rules.probe_replicas)
        if best is not None and mem > rules.probe_memory_bytes:
            notes.append(f"s_max = {sc.s_max:g} not probed: {mem / 1e9:.1f} GB of samples")
            break
        dear = None if best is None else _probe_over_cap(sc, rules, rules.probe_replicas)
        if dear is not None:
            notes.append(f"s_max = {sc.s_max:g} not probed: {dear}")
            break
        probe = run_probe(sc, engine, rules.probe_replicas, use_cache)
        probe = _resolving_probe(sc, engine, target, rules, use_cache, probe, notes)
        floor = systematic_floor(probe, engine, target)
        if best is None or floor < best[0]:
            best = (floor, sc, probe, box)
        if floor < target:
            break
        notes.append(f"s_max = {sc.s_max:g}, N = {sc.n_particles}: floor {floor:.3g} "
                     f"({_floor_terms(probe, target)})")
        if not probe.drift_resolved(rules.drift_sigmas):
            # a longer window dilutes a resolved approach to the plateau; an unresolved
            # drift's error only grows with it
            break
    assert best is not None
    notes.append(best[3].note())
    return best[1], best[2], best[3]


def _floor_terms(probe: Probe, target: float | None = None) -> str:
    """The systematic floor's parts, as a note: the fit-window term counted (with the
    drift and its error) and every other systematic term where assessed
    (:meth:`ErrorBudget.floor_text`)."""
    fw = probe.window_term(target, RULES.drift_sigmas)
    head = (f"fit window {fw:.2%} (drift {probe.drift:+.2%} ± {probe.drift_err:.2%}"
            + (")" if fw or probe.drift_resolved(RULES.drift_sigmas) else ", not resolved)"))
    rest = replace(probe.budget, fit_window=None).floor_text()
    return head + (f", {rest}" if rest else "")


def _goal(target: float, floor: float) -> float:
    """The total to plan for: the target, or below a systematic floor the floor plus half
    of it in statistics."""
    return target if floor < target else math.hypot(floor, 0.5 * floor)


def _costs(scene: Scene, engine: str, notes: list[str]
           ) -> tuple[dict[str, CostPrediction], dict[str, float]]:
    """Predicted CPU of the planned Scene per engine; where an engine other than the
    planned one would refuse the Scene, a note, not an error (a LAMMPS setting never blocks
    an event-driven plan)."""
    cost: dict[str, CostPrediction] = {}
    for e in engine_names():
        try:
            cost[e] = cost_model(e, scene.dim).predict(scene)
        except (ImportError, RuntimeError, OSError) as exc:  # e.g. no LAMMPS here
            notes.append(f"no {e} cost model: {exc}")
        except SceneError as exc:
            if e == engine:
                raise
            notes.append(f"no {e} cost: the Scene is not a valid {e} run ({exc})")
    return cost, {e: c.total_s for e, c in cost.items()}


def format_plan(p: Plan) -> str:
    """The plan as text: the Scene's chosen fields, the predicted budget and CPU."""
    sc, b = p.scene, p.error_budget

    def f(v: float | None) -> str:
        return "-" if v is None or not math.isfinite(v) else f"{100 * v:.2f}%"

    lines = [f"plan for d = {sc.dim}, packing fraction {sc.packing_fraction:g}, "
             f"alpha = {sc.alpha:g}, target {100 * p.target_error:.2g}% on D* "
             f"({'reachable' if p.reachable else 'NOT reachable'})",
             f"  n_particles {sc.n_particles}, n_replicas {sc.n_replicas}, s_max {sc.s_max:g}, "
             f"sample_interval {sc.sample_interval:g}, s_equilibrate {sc.s_equilibrate:g}"
             + (f", impurities {sc.n_impurities}" if sc.n_impurities else ""),
             *([f"  box: {p.box.note()}"] if p.box is not None else []),
             f"  predicted error {f(p.predicted_rel_error)}: " + ", ".join(
                 f"{k} {f(getattr(b, k))}" for k in
                 COMPONENTS)
             + f"; dominant {b.dominant}",
             "  best reachable: " + (f(p.best_reachable_error) if p.best_reachable_error
                                     is not None else "not probed" if p.probe is None
                                     else "none (unstable state)")]
    for e, c in p.cost.items():
        lines.append(f"  predicted CPU {e}: {c.total_s:.3g} s (engine {c.engine_s:.3g} s, "
                     f"analysis {c.analysis_s:.3g} s)")
    box_note = None if p.box is None else p.box.note()
    lines += [f"  note: {n}" for n in p.notes if n != box_note]  # the box line says it
    return "\n".join(lines)
