"""``granlmp demo impurity``: impurity diffusion against m0/m, planned, run and reported.

D0* and phi of one impurity species (Eqs. 3.18, 4.6, 4.7) in 3D against the mass ratio
m0/m at sigma0/sigma in {1, 2}, alpha = alpha0 in {0.9, 0.7}, at packing 0.1 and in the
dilute limit (packing 0.01), with both engines. Every state is planned by
:func:`granlmp.workflow.plan.plan` for ``TARGET`` on D0*; a state the planner refuses
keeps its refusal, which the report prints. The runs share ``CPU_BUDGET_S`` (predicted
CPU of all runs): the event-driven engine may take ``FIRST_ENGINE_SHARE`` of it, LAMMPS
the rest; an engine whose plans do not fit its part runs the cheapest states it can pay
for, each cut to the replicas its share pays for, with the predicted error of that count
beside it (:func:`allocate`). m0/m = 1 at sigma0 = sigma is self-diffusion (every
particle a tracer). Rendering: :mod:`granlmp.workflow.demo_impurity_report`.

Example
-------
>>> [s.name for s in study_states(quick=True)][:1]
['packing 0.1, sigma0/sigma 1, alpha 0.9, m0/m 0.5']
>>> report = run_impurity_demo(Path("out"), quick=True)        # doctest: +SKIP
"""

from __future__ import annotations

import json
import math
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from granlmp.io import atomic_write_text, finite_tree
from granlmp.progress import progress_bar
from granlmp.scene import Scene, SceneError
from granlmp.workflow.plan import Plan, PlanRules, plan, predicted_budget
from granlmp.workflow.run_summary import SweepRow
from granlmp.workflow.sweep import run_points

#: the planned relative error on D0* (one sigma)
TARGET = 0.02
#: predicted CPU seconds of all runs (both engines, engine + analysis): 10 minutes on 2
#: cores (1200 CPU s) less the planning of a fresh cache (about 250 CPU s), over the
#: measured ratio of the study's CPU after planning to its predicted runs (951 s for 650
#: predicted, 1.46: the per-run start-up, theory and analysis of 73 runs, and LAMMPS
#: engines 26% above their prediction), with a fifth kept for the runs' uneven lengths
CPU_BUDGET_S = 420.0
#: the grid of the full study (m0/m = 1 at sigma0 = sigma is the tagged-particle case)
MASS_RATIOS = (0.25, 0.5, 1.0, 2.0, 5.0, 10.0)
SIZE_RATIOS = (1.0, 2.0)
ALPHAS = (0.9, 0.7)
#: packing 0.1 and the dilute limit
PACKINGS = (0.1, 0.01)
#: the full study: boxes of at most 600 particles, one window length (as ``granlmp demo``),
#: probes of at most 20 CPU s and 64 replicas (uncapped, the planning of the slowly
#: relaxing heavy impurities alone takes minutes; a drift the capped probe leaves
#: unresolved is counted at its error in the plan)
RULES = PlanRules(n_max=600, s_max_factors=(1.0,), probe_cpu_cap_s=20.0,
                  max_probe_replicas=64)
#: the first engine (the event-driven reference) may spend this part of the budget
FIRST_ENGINE_SHARE = 0.6
#: LAMMPS runs keep at least this many replicas when cut to their CPU share
MIN_CUT_REPLICAS = 4
#: the quick study (CI): a tiny grid, small boxes and probes, a smoke test
QUICK_TARGET = 0.2
QUICK_MASS_RATIOS = (0.5, 1.0, 2.0)
QUICK_RULES = PlanRules(n_max=200, min_replicas=2, probe_replicas=4, s_max_omega1=25.0,
                        s_equilibrate=1.0, s_max_factors=(1.0,))
QUICK_CPU_BUDGET_S = 8.0


@dataclass(frozen=True)
class State:
    """One impurity state of the study (alpha0 = alpha, d = 3)."""

    packing_fraction: float
    size_ratio: float
    alpha: float
    mass_ratio: float

    @property
    def family(self) -> tuple[float, float, float]:
        """(packing, sigma0/sigma, alpha): the states of one line of the headline table."""
        return (self.packing_fraction, self.size_ratio, self.alpha)

    @property
    def name(self) -> str:
        return (f"packing {self.packing_fraction:g}, sigma0/sigma {self.size_ratio:g}, "
                f"alpha {self.alpha:g}, m0/m {self.mass_ratio:g}")

    def point(self) -> dict[str, float]:
        """The sweep point naming this state's run folder and rows."""
        return {"packing_fraction": self.packing_fraction, "size_ratio": self.size_ratio,
                "alpha": self.alpha, "mass_ratio": self.mass_ratio}


@dataclass
class StatePlan:
    """A state, its plan (or the planner's refusal) and the Scene each engine runs."""

    state: State
    plan: Plan | None = None
    refusal: str | None = None
    #: engine -> the Scene it runs (the plan's, or LAMMPS cut to its CPU share)
    scenes: dict[str, Scene] = field(default_factory=dict)
    #: engine -> (replicas, predicted total error) where the run is cut below the plan
    cuts: dict[str, tuple[int, float | None]] = field(default_factory=dict)
    #: engine -> predicted CPU s of the run as it is run
    predicted_cpu_s: dict[str, float] = field(default_factory=dict)
    #: engine -> why it does not run this state (the study's CPU budget)
    skipped: dict[str, str] = field(default_factory=dict)



def study_states(quick: bool) -> list[State]:
    """Every state of the study, by family then mass ratio."""
    if quick:
        return [State(0.1, 1.0, 0.9, m) for m in QUICK_MASS_RATIOS] + [
            State(0.01, 1.0, 0.9, 2.0)]
    return [State(eta, s, a, m) for eta in PACKINGS for s in SIZE_RATIOS for a in ALPHAS
            for m in MASS_RATIOS]


def plan_state(state: State, target: float, rules: PlanRules) -> StatePlan:
    """The state's plan for ``target`` on D0*, or the planner's refusal as a sentence."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the theory's own warnings: the report says
            p = plan(3, state.packing_fraction, state.alpha, alpha0=state.alpha,
                     mass_ratio=state.mass_ratio, size_ratio=state.size_ratio,
                     target_error=target, rules=rules)
    except (SceneError, ValueError, RuntimeError) as exc:
        return StatePlan(state, refusal=f"{type(exc).__name__}: {exc}")
    return StatePlan(state, plan=p)


def allocate(plans: list[StatePlan], engines: list[str], budget_s: float,
             min_replicas: int = MIN_CUT_REPLICAS) -> None:
    """Fill each plan's ``scenes`` within ``budget_s`` predicted CPU s: in the order of
    ``engines``, each engine may spend FIRST_ENGINE_SHARE of what is left (the last one
    all of it); one whose planned runs fit runs them as planned, the others run what
    their part pays for (:func:`_share`)."""
    left = budget_s
    for k, e in enumerate(engines):
        ok = [sp for sp in plans if sp.plan is not None and e in sp.plan.cost]
        for sp in plans:
            if sp.plan is not None and e not in sp.plan.cost:  # a capped plan: nothing to run
                sp.skipped[e] = "not run: " + (sp.plan.notes[-1] if sp.plan.notes else
                                               f"no {e} cost")
        part = left if k == len(engines) - 1 else FIRST_ENGINE_SHARE * left
        need = sum(sp.plan.predicted_cpu_s.get(e, 0.0) for sp in ok)  # type: ignore[union-attr]
        if need <= part:
            for sp in ok:
                assert sp.plan is not None
                sp.scenes[e] = sp.plan.scene
                sp.predicted_cpu_s[e] = sp.plan.predicted_cpu_s.get(e, 0.0)
            left -= need
        else:
            left -= _share(ok, e, max(0.0, part), min_replicas)


def _run_cost(sp: StatePlan, engine: str, b: int) -> float:
    """Predicted CPU s of ``engine`` on ``sp`` with ``b`` replicas (the plan's cost model:
    engine CPU per replica, analysis apart)."""
    assert sp.plan is not None
    c = sp.plan.cost[engine]
    return c.engine_s / sp.plan.scene.n_replicas * b + c.analysis_s


def _share(plans: list[StatePlan], engine: str, budget_s: float, min_replicas: int
           ) -> float:
    """``engine`` on as many states as ``budget_s`` pays for at ``min_replicas`` each,
    cheapest first (each other state gets its reason in ``skipped``); the budget is then
    shared by water-filling: a state whose planned run costs less than an equal share
    runs as planned, one whose smallest run costs more runs that, and the others split
    the rest equally, each cut to the replicas its share pays for. Returns the predicted
    CPU s spent."""
    smallest = {id(sp): min(min_replicas, sp.plan.scene.n_replicas)  # type: ignore[union-attr]
                for sp in plans}
    least = {id(sp): _run_cost(sp, engine, smallest[id(sp)]) for sp in plans}
    most = {id(sp): _run_cost(sp, engine, sp.plan.scene.n_replicas)  # type: ignore[union-attr]
            for sp in plans}
    chosen, spent = [], 0.0
    for sp in sorted(plans, key=lambda sp: least[id(sp)]):
        if spent + least[id(sp)] <= budget_s:
            chosen.append(sp)
            spent += least[id(sp)]
        else:
            sp.skipped[engine] = (f"not run: {smallest[id(sp)]} replicas are predicted at "
                                  f"{least[id(sp)]:.3g} CPU s, beyond the study's CPU budget")
    # water-filling: every run between its smallest and its planned cost, the rest shared
    fixed: dict[int, float] = {}
    share = budget_s
    while len(fixed) < len(chosen):
        rest = [id(sp) for sp in chosen if id(sp) not in fixed]
        share = (budget_s - sum(fixed.values())) / len(rest)
        settled = ({i: most[i] for i in rest if most[i] <= share}
                   or {i: least[i] for i in rest if least[i] >= share})
        if not settled:
            break
        fixed.update(settled)
    for sp in chosen:
        _cut(sp, engine, fixed.get(id(sp), share), min_replicas)
    return sum(sp.predicted_cpu_s[engine] for sp in chosen)


def _cut(sp: StatePlan, engine: str, share: float, min_replicas: int) -> None:
    """Run ``engine`` on ``sp`` with the replicas ``share`` CPU seconds pay for."""
    p = sp.plan
    assert p is not None
    cost = p.cost[engine]  # allocate passes only plans with this engine's cost
    b_plan = p.scene.n_replicas
    per_replica = cost.engine_s / b_plan
    b = b_plan
    if per_replica > 0 and math.isfinite(share):
        b = int(max(0.0, share - cost.analysis_s) / per_replica + 1e-9)  # exact shares
    b = min(b_plan, max(min_replicas, b))
    sp.scenes[engine] = p.scene.replace(n_replicas=b)
    sp.predicted_cpu_s[engine] = per_replica * b + cost.analysis_s
    if b < b_plan and p.probe is not None:
        sp.cuts[engine] = (b, predicted_budget(p.probe, b, engine).total)


def plan_study(quick: bool, engines: list[str], progress: bool = True,
               workers: int | None = None) -> list[StatePlan]:
    """Every state planned (in ``workers`` processes, default one per core) and allocated
    to the engines within the CPU budget."""
    import concurrent.futures as cf
    import os

    from granlmp.engines import engine_names
    from granlmp.workflow.cost_model import cost_model

    states = study_states(quick)
    target, rules = (QUICK_TARGET, QUICK_RULES) if quick else (TARGET, RULES)
    for e in engine_names():  # calibrated before the workers start: all plans read one model
        try:
            cost_model(e, 3)
        except (ImportError, RuntimeError, OSError):
            pass  # the plans note the missing model
    n = max(1, min(workers or os.cpu_count() or 1, len(states)))
    plans: dict[State, StatePlan] = {}
    with progress_bar(len(states), desc="plan", enabled=progress) as bar, \
            cf.ProcessPoolExecutor(max_workers=n) as ex:
        futs = {ex.submit(plan_state, st, target, rules): st for st in states}
        for f in cf.as_completed(futs):
            sp = plans[futs[f]] = f.result()
            bar.update(1, note=f"{sp.state.name}: " + ("refused" if sp.refusal else "planned"))
    ordered = [plans[st] for st in states]
    if quick:
        allocate(ordered, engines, QUICK_CPU_BUDGET_S, QUICK_RULES.min_replicas)
    else:
        allocate(ordered, engines, CPU_BUDGET_S)
    return ordered


def run_study(plans: list[StatePlan], engines: list[str], root: Path,
              workers: int | None = None, force: bool = False,
              progress: bool = True) -> dict[tuple[State, str], SweepRow]:
    """Run every allocated (state, engine); the rows by (state, engine)."""
    rows: dict[tuple[State, str], SweepRow] = {}
    by_point = {json.dumps(sp.state.point(), sort_keys=True): sp.state for sp in plans}
    for e in engines:
        jobs = [(sp.state.point(), sp.scenes[e]) for sp in plans if e in sp.scenes]
        if not jobs:
            continue
        for row in run_points(jobs, [e], root, workers=workers, force=force,
                              progress=progress):
            rows[(by_point[json.dumps(row.point, sort_keys=True)], e)] = row
    return rows


def theory_values(states: list[State]) -> dict[State, dict[str, float]]:
    """``granlmp.theory.theory_table`` at every state (warnings muted: a NaN is the
    theory's breakdown, which the report flags), from the cache the runs' summaries
    filled (:mod:`granlmp.theory.table_cache`)."""
    from granlmp.theory.table_cache import cached_theory_table

    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for st in states:
            out[st] = cached_theory_table(3, st.packing_fraction, st.alpha, st.alpha,
                                          st.mass_ratio, st.size_ratio)
    return out


def run_impurity_demo(out: Path, quick: bool = False, engines: list[str] | None = None,
                      workers: int | None = None, force: bool = False,
                      progress: bool = True) -> Path:
    """Plan, run and report the impurity study: ``out/report.md``, ``out/impurity.json``
    (every state's plan or refusal, theory and rows) and ``out/D0_over_first_sonine.png``."""
    from granlmp.workflow import demo_impurity_report as rep

    engines = engines or ["edmd", "lammps"]
    out.mkdir(parents=True, exist_ok=True)
    t0, c0 = time.time(), cpu_seconds()
    plans = plan_study(quick, engines, progress, workers)
    rows = run_study(plans, engines, out / "runs", workers, force, progress)
    theory = theory_values([sp.state for sp in plans])
    study = rep.Study(plans, rows, theory, engines, quick, QUICK_TARGET if quick else TARGET,
                      QUICK_CPU_BUDGET_S if quick else CPU_BUDGET_S, FIRST_ENGINE_SHARE)
    rep.impurity_figure(study, out / rep.FIGURE)
    atomic_write_text(out / "impurity.json", json.dumps(study_json(study), indent=1,
                                                        allow_nan=False))
    cpu = cpu_seconds() - c0
    report = out / "report.md"
    atomic_write_text(report, rep.report_text(study, time.time() - t0, cpu))
    return report


def cpu_seconds() -> float:
    """User + system CPU of this process and its finished children (the sweep's worker
    processes are joined when each engine's runs end)."""
    import resource

    me, kids = (resource.getrusage(w) for w in (resource.RUSAGE_SELF,
                                                 resource.RUSAGE_CHILDREN))
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def study_json(study: Any) -> dict[str, Any]:
    """The study as JSON: per state its point, plan (or refusal), theory and rows."""
    states = []
    for sp in study.plans:
        st = sp.state
        states.append({
            "point": st.point(),
            "refusal": sp.refusal,
            "plan": None if sp.plan is None else sp.plan.to_dict(),
            "cuts": {e: {"n_replicas": b, "predicted_rel_error": err}
                     for e, (b, err) in sp.cuts.items()},
            "predicted_cpu_s": sp.predicted_cpu_s,
            "skipped": sp.skipped,
            "theory": dict(study.theory[st]),
            "rows": {e: study.rows[(st, e)].to_dict() for e in study.engines
                     if (st, e) in study.rows},
        })
    return finite_tree({"quick": study.quick, "engines": study.engines, "target": study.target,
            "theory_keys": study.theory_keys(), "states": states})
