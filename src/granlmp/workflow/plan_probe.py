"""The planner's probe: a short event-driven run at the planned state, and what a run of
B replicas of that state is predicted to give.

The probe (16 replicas by default, seed PROBE_SEED, never the planned run's seeds)
measures what the planner cannot predict: the relative spread sigma_1 of D* between
replicas, the fit window's late-minus-early drift and the probe's own error budget
(box, concentration and the engine's systematic terms). :func:`predicted_budget` scales
it to B replicas (statistical term t_B sigma_1/sqrt(B)); :func:`replicas_for` finds the
smallest B that meets a target; :func:`systematic_floor` is what no B removes. Probes
are cached per Scene and code version in the planner's cache (``probes/``).

Example
-------
>>> from granlmp.workflow.plan import base_scene
>>> probe = run_probe(base_scene(3, 0.1, 0.9))                    # doctest: +SKIP
>>> replicas_for(probe, 0.02, "edmd")                              # doctest: +SKIP
10
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, replace
from typing import Any

from granlmp.analysis.budget import BUDGET_TERMS, ErrorBudget
from granlmp.analysis.diffusion import t_factor
from granlmp.engines import get_engine
from granlmp.scene import Scene
from granlmp.workflow.cost_model import cache_dir
from granlmp.workflow.plan_rules import RULES, PlanRules

PROBE_SEED = 1_000_003


@dataclass(frozen=True)
class Probe:
    """What the probe run at the planned state measured."""

    n_replicas: int
    D_einstein: float
    #: relative standard deviation of D* (Einstein) between replicas, sigma_1
    rel_sd_replica: float
    #: the probe's own error budget (concentration and softness carry over to the plan)
    budget: ErrorBudget
    #: fit-window rule on the probe: (late - early half)/D* and its one-sigma block error
    drift: float
    drift_err: float
    fit_range: list[float]
    cpu_s: float
    seed: int

    def drift_resolved(self, sigmas: float = 2.0) -> bool:
        """Whether the probe resolves its own fit-window drift: |drift| > sigmas x error."""
        return abs(self.drift) > sigmas * self.drift_err

    def window_term(self, target: float | None = None, sigmas: float = 2.0,
                    replicas: int | None = None) -> float:
        """The fit-window term the plan counts for a run of ``replicas`` replicas (None:
        infinitely many, the floor). A drift the probe resolves counts in full. An
        unresolved one has the error e = drift_err sqrt(n/B) in the larger of the probe
        (n) and the run (B); it counts as none where sigmas x e <= target (the run's own
        rule, error_budget, then resolves any drift of the target's size and counts only a
        resolved one), else at e: the size that neither can exclude, not the probe's point
        estimate."""
        if self.drift_resolved(sigmas):
            return abs(self.drift)
        if replicas is None:
            return 0.0
        err = self.drift_err * math.sqrt(self.n_replicas / max(self.n_replicas, replicas))
        return 0.0 if target is not None and sigmas * err <= target else err


def _probe_key(scene: Scene) -> str:
    from granlmp import __version__
    from granlmp.workflow.summary import ANALYSIS_VERSION

    blob = json.dumps([scene.to_dict(), __version__, ANALYSIS_VERSION], sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _drift(analysis: Any) -> tuple[float, float]:
    """The fit-window rule's late-minus-early drift of the probe, relative, with its error
    (0, 0 when a half of the window is too short)."""
    from granlmp.analysis.budget import window_drift

    r = analysis.results
    wd = window_drift(r.s, r.msd, analysis.block_msd, (r.fit_range[0], r.fit_range[1]),
                      "einstein", analysis.trajectories[0].scene.dim)
    if wd is None:
        return 0.0, 0.0
    return wd.delta / r.D_einstein, wd.delta_err / abs(r.D_einstein)


def run_probe(scene: Scene, engine: str = "edmd", n_replicas: int = RULES.probe_replicas,
              use_cache: bool = True) -> Probe:
    """``n_replicas`` event-driven replicas of ``scene`` (seed PROBE_SEED), analysed as the
    planned run will be; cached by Scene and code version in the planner's cache. The
    replicas serve every engine; the budget gains the engine's own systematic terms at the
    Scene's settings (:meth:`granlmp.engines.Engine.systematic_terms`; LAMMPS: the error of
    the hard-sphere correction): the plan is for the corrected value that LAMMPS results
    carry in ``hard_sphere_limit``."""
    probe = _event_driven_probe(scene, n_replicas, use_cache)
    terms = get_engine(engine).systematic_terms(scene)
    if not terms:
        return probe
    # the plan is for the number to quote, the hard-sphere estimate: its error remains
    notes = {**probe.budget.notes, **{t.name: t.corrected_note for t in terms}}
    return replace(probe, budget=replace(probe.budget, notes=notes,
                                         **{t.name: t.corrected for t in terms}))


def _event_driven_probe(scene: Scene, n_replicas: int, use_cache: bool) -> Probe:
    import time

    from granlmp.analysis import DiffusionAnalysis
    from granlmp.engines import run_engine

    sc = scene.replace(n_replicas=n_replicas, seed=PROBE_SEED)
    # one file per probe: planners in parallel processes never drop each other's entries
    path = cache_dir() / "probes" / f"{_probe_key(sc)}.json"
    if use_cache:
        try:
            d = json.loads(path.read_text())
            d["budget"] = ErrorBudget.from_dict(d["budget"])
            return Probe(**d)
        except (OSError, ValueError, TypeError, KeyError):
            pass  # absent or unreadable: probe again and rewrite it
    c0 = time.process_time()
    trajs = [run_engine("edmd", sc, replica=k) for k in range(n_replicas)]
    from granlmp.analysis.budget import error_budget
    from granlmp.workflow.summary import box_term

    analysis = DiffusionAnalysis(trajs).run()
    res = analysis.results
    if res.D_einstein is None or not res.D_einstein > 0 or res.D_einstein_err is None:
        raise RuntimeError(f"plan: the probe at {scene.to_dict()} gave no D*")
    drift, drift_err = _drift(analysis)
    sd1 = res.D_einstein_err * math.sqrt(n_replicas) / t_factor(n_replicas) / res.D_einstein
    probe = Probe(n_replicas=n_replicas, D_einstein=float(res.D_einstein),
                  rel_sd_replica=float(sd1), budget=error_budget(analysis, sc, "edmd",
                                                         finite_size=box_term),
                  drift=float(drift), drift_err=float(drift_err),
                  fit_range=[float(x) for x in res.fit_range or []],
                  cpu_s=time.process_time() - c0, seed=PROBE_SEED)
    if use_cache:
        from granlmp.io import atomic_write_text

        d = asdict(probe)
        d["budget"] = probe.budget.to_dict()
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(path, json.dumps(d, indent=1, sort_keys=True))
    return probe


def predicted_budget(probe: Probe, b: int, engine: str,
                     target: float | None = None) -> ErrorBudget:
    """The error budget of B replicas of the probed Scene (fit-window term:
    :meth:`Probe.window_term` at ``target``)."""
    pb = probe.budget
    notes = dict(pb.notes)
    notes["statistical"] = (f"{b} replicas x sigma_1 = {probe.rel_sd_replica:.3g} per "
                            f"replica (probe of {probe.n_replicas} replicas), Student-t")
    fw = probe.window_term(target, RULES.drift_sigmas, b)
    state = ("resolved" if probe.drift_resolved(RULES.drift_sigmas) else
             f"not resolved, counted at its error scaled to {b} replicas" if fw else
             "not resolved; the probe resolves drifts of the target's size")
    notes["fit_window"] = (f"probe drift {probe.drift:+.2%} ± {probe.drift_err:.2%} "
                           f"(late - early half of the window; {state})")
    # the other systematic terms (box, concentration, the engine's) carry over unchanged
    carried = {t.name: getattr(pb, t.name) for t in BUDGET_TERMS
               if t.systematic and t.name != "fit_window"}
    return ErrorBudget(statistical=t_factor(b) * probe.rel_sd_replica / math.sqrt(b),
                       statistical_uncertainty=1 / math.sqrt(2 * (b - 1)),
                       fit_window=fw, **carried, notes=notes,
                       window_s=pb.window_s, window_collisions=pb.window_collisions)


def replicas_for(probe: Probe, target: float, engine: str,
                 rules: PlanRules = RULES, window_target: float | None = None) -> int | None:
    """The smallest B >= min_replicas whose predicted total is at most ``target`` (None
    when no B <= max_replicas reaches it); ``window_target`` (default ``target``) decides
    whether an unresolved drift counts (:meth:`Probe.window_term`)."""
    wt = target if window_target is None else window_target
    b = rules.min_replicas
    while b <= rules.max_replicas:
        tot = predicted_budget(probe, b, engine, wt).total
        if tot is not None and tot <= target:
            return b
        # jump close to the statistical answer, then step (t_B ~ 1 beyond B = 30)
        b = max(b + 1, int((probe.rel_sd_replica / target) ** 2 * 0.98))
    return None


def systematic_floor(probe: Probe, engine: str, target: float | None = None) -> float:
    """The total error of infinitely many replicas: the systematic terms of the budget
    (:data:`granlmp.analysis.budget.SYSTEMATIC`: the fit-window term of
    :meth:`Probe.window_term` at ``target``, a resolved drift; the box, concentration and
    the engine's terms) in quadrature. ``engine``: the probe's budget already holds that
    engine's terms (:func:`run_probe`)."""
    return _floor_budget(probe, target).systematic_floor()


def _floor_budget(probe: Probe, target: float | None = None) -> ErrorBudget:
    """The probe's budget with the fit-window term the floor counts."""
    return replace(probe.budget, fit_window=probe.window_term(target, RULES.drift_sigmas))
