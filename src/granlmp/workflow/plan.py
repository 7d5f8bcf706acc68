"""``granlmp plan``: the cheapest run whose predicted error budget on D* is at most a target.

The planner fixes what the physics fixes and measures what it cannot predict:

* N: the largest box at most ``BOX_FRACTION`` of the smaller of the HCS shear and
  clustering instability lengths (:func:`granlmp.theory.instability_lengths`), capped at
  ``N_MAX`` particles and never below the validator's smallest box (``particles_for``);
* ``sample_interval`` resolves the initial decay of C_vv* (at most 0.1/omega1*, Eq. 4.6),
  ``s_max`` = ``S_MAX_OMEGA1``/omega1*, so that the default fit window [5/omega1*, s_max/3]
  is diffusive; ``s_equilibrate`` = ``S_EQUILIBRATE``;
* impurities (when m0/m, sigma0/sigma or alpha0 differ from the fluid): as many as keep
  them dilute by :func:`dilute_impurity_count`;
* a probe: ``PROBE_REPLICAS`` event-driven replicas of that Scene (other seeds than the
  planned run) give the relative spread of D* per replica, ``sigma_1``, and the systematic
  terms of the error budget. The statistical term of B replicas is t_B sigma_1/sqrt(B)
  (t_B the Student factor the analysis applies); B is the smallest number >= ``MIN_REPLICAS``
  that keeps the total (quadrature) at most the target. With the default window rule,
  sigma_1 does not depend on s_max (measured; docs/error-budget.md, "Planning a run"),
  so s_max stays at its minimum and only B grows;
* CPU from :mod:`granlmp.workflow.cost_model` (calibrated on this machine, cached).

Where the target is below the floor of the systematic terms, or no stable box exists, the
plan says so (``reachable = False``) and gives the best reachable error.

Example
-------
>>> p = plan(3, 0.1, 0.9, target_error=0.03)                 # doctest: +SKIP
>>> p.scene.n_particles, p.scene.n_replicas, round(p.predicted_rel_error, 3)  # doctest: +SKIP
(2000, 8, 0.012)
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field
from typing import Any

from granlmp.analysis.budget import ErrorBudget
from granlmp.scene import MIN_BOX_DIAMETERS, Scene, SceneError
from granlmp.theory import number_density
from granlmp.workflow.cost_model import CostPrediction, cache_dir, cost_model

#: box side at most this fraction of min(L_shear, L_clustering)
BOX_FRACTION = 0.8
#: particles at most (alpha = 1 has no instability length)
N_MAX = 2000
#: particles at least when the planner shrinks the box for a modest target
N_MIN_PLAN = 250
#: replicas at least: the bar of B replicas is itself uncertain by 1/sqrt(2(B - 1)), 27% at 8
MIN_REPLICAS = 8
#: replicas at most (beyond, the plan is reported as not reachable in practice)
MAX_REPLICAS = 1024
#: replicas of the probe: sigma_1 known to 1/sqrt(2 * 15) = 18%
PROBE_REPLICAS = 16
PROBE_SEED = 1_000_003
S_MAX_OMEGA1 = 40.0
S_EQUILIBRATE = 3.0
#: impurity count rule (see dilute_impurity_count)
MAX_IMPURITY_VOLUME_FRACTION = 0.01
ENGINES = ("edmd", "lammps")
_NICE_INTERVALS = (0.1, 0.05, 0.025, 0.02, 0.01, 0.005, 0.002, 0.001)


@dataclass(frozen=True)
class Probe:
    """What the probe run at the planned state measured."""

    n_replicas: int
    D_einstein: float
    #: relative standard deviation of D* (Einstein) between replicas, sigma_1
    rel_sd_replica: float
    #: the probe's own error budget (its systematic terms carry over to the plan)
    budget: ErrorBudget
    fit_range: list[float]
    cpu_s: float
    seed: int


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

    def to_dict(self) -> dict[str, Any]:
        """JSON form; keys ``scene``, ``predicted_cpu_s``, ``predicted_rel_error``,
        ``error_budget`` and the rest of the plan."""
        return {
            "scene": self.scene.to_dict(), "engine": self.engine,
            "target_error": self.target_error,
            "predicted_rel_error": self.predicted_rel_error,
            "error_budget": self.error_budget.to_dict(),
            "predicted_cpu_s": dict(self.predicted_cpu_s),
            "cost": {k: {**asdict(v), "total_s": v.total_s} for k, v in self.cost.items()},
            "reachable": self.reachable, "best_reachable_error": self.best_reachable_error,
            "probe": None if self.probe is None else {
                **{k: v for k, v in asdict(self.probe).items() if k != "budget"},
                "budget": self.probe.budget.to_dict()},
            "notes": list(self.notes),
        }


# ------------------------------------------------------------------------ rules
def particles_for(dim: int, eta: float, alpha: float, n_max: int = N_MAX,
                  size_ratio: float = 1.0) -> tuple[int, bool]:
    """(N, stable): the largest N <= n_max whose box side stays below BOX_FRACTION of the
    smaller HCS instability length, and never below the validator's smallest box;
    ``stable`` is False when even that smallest box exceeds the instability length."""
    from granlmp.theory import instability_lengths

    lengths = instability_lengths(dim, eta, alpha)
    lc = min(lengths.get("shear", math.inf), lengths.get("clustering", math.inf))
    n = n_max
    nd = number_density(dim, eta)
    if math.isfinite(lc):
        n = min(n, int(nd * (BOX_FRACTION * lc) ** dim))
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


def dilute_impurity_count(n_particles: int, size_ratio: float, dim: int) -> int:
    """Impurities whose volume is at most MAX_IMPURITY_VOLUME_FRACTION of the fluid's:
    count (sigma0/sigma)^d <= 0.01 N, at least 1 (the tracer limit of the theory)."""
    return max(1, int(MAX_IMPURITY_VOLUME_FRACTION * n_particles / size_ratio**dim))


def _check_args(target_error: float, engine: str) -> None:
    if isinstance(target_error, bool) or not isinstance(target_error, (int, float)) \
            or not math.isfinite(target_error) or not 0.0 < target_error < 1.0:
        raise SceneError("target_error", f"must be a relative error in (0, 1), got "
                         f"{target_error!r}")
    if engine not in ENGINES:
        raise SceneError("engine", f"must be one of {ENGINES}, got {engine!r}")


def base_scene(dim: int, packing_fraction: float, alpha: float, alpha0: float | None = None,
               mass_ratio: float = 1.0, size_ratio: float = 1.0) -> tuple[Scene, bool, list[str]]:
    """The planned Scene before the replica count: N, s_max, sample_interval, impurities
    from the rules above (validated; a bad parameter raises SceneError naming it)."""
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
    n, stable = particles_for(dim, packing_fraction, alpha, size_ratio=size_ratio)
    if not stable:
        notes.append("no box of at least 5 diameters stays below the HCS instability "
                     "length: the cooling state will not stay homogeneous")
    w1 = float(omega1_star(dim, packing_fraction, alpha, alpha0, mass_ratio, size_ratio))
    dt = sample_interval_for(w1)
    s_max = max(1.0, math.ceil(S_MAX_OMEGA1 / w1 / 0.5) * 0.5)
    if impurity:
        tr["count"] = dilute_impurity_count(n, size_ratio, dim)
    scene = Scene.from_dict({**raw, "n_particles": n, "s_equilibrate": S_EQUILIBRATE,
                             "s_max": s_max, "sample_interval": dt, "n_replicas": 1,
                             "tracers": tr}, warn=False)
    notes.append(f"N = {n}: box {scene.box_length:.3g} sigma, at most {BOX_FRACTION} of "
                 f"the instability lengths and {N_MAX} particles; s_max = {s_max:g} = "
                 f"{S_MAX_OMEGA1:g}/omega1* (omega1* = {w1:.3g}), sample_interval {dt:g}")
    return scene, stable, notes


# ------------------------------------------------------------------------ probe
def _student(b: int) -> float:
    """The Student-t factor of a 68.27% interval from b blocks (as the analysis applies)."""
    from scipy import stats

    return float(stats.t.ppf(0.5 + 0.6827 / 2, max(b - 1, 1)))


def _probe_key(scene: Scene) -> str:
    from granlmp import __version__
    from granlmp.workflow.summary import ANALYSIS_VERSION

    blob = json.dumps([scene.to_dict(), __version__, ANALYSIS_VERSION], sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _budget_from_dict(d: dict[str, Any]) -> ErrorBudget:
    from granlmp.analysis.budget import COMPONENTS

    return ErrorBudget(**{c: d.get(c) for c in COMPONENTS},
                       statistical_uncertainty=d.get("statistical_uncertainty"),
                       notes=dict(d.get("notes") or {}))


def probe_budget(trajs: list[Any], results: Any, engine: str) -> ErrorBudget:
    """The error budget of the probe's combined run (its systematic terms carry over)."""
    notes = {"fit_window": "not assessed by the probe",
             "finite_size": "not assessed; the box is kept below the instability lengths"}
    stat = results.D_einstein_err / results.D_einstein
    return ErrorBudget(statistical=stat, notes=notes)


def run_probe(scene: Scene, engine: str = "edmd", n_replicas: int = PROBE_REPLICAS,
              use_cache: bool = True) -> Probe:
    """``n_replicas`` event-driven replicas of ``scene`` (seed PROBE_SEED), analysed as the
    planned run will be; cached by Scene and code version in the planner's cache."""
    import time

    from granlmp.analysis import DiffusionAnalysis
    from granlmp.engines import run_engine

    sc = scene.replace(n_replicas=n_replicas, seed=PROBE_SEED)
    key = _probe_key(sc) + ("" if engine == "edmd" else f"-{engine}")
    path = cache_dir() / "probes.json"
    cache: dict[str, Any] = {}
    if use_cache:
        try:
            cache = json.loads(path.read_text())
        except (OSError, ValueError):
            cache = {}
        if isinstance(cache, dict) and key in cache:
            d = dict(cache[key])
            d["budget"] = _budget_from_dict(d["budget"])
            return Probe(**d)
    c0 = time.process_time()
    trajs = [run_engine("edmd", sc, replica=k) for k in range(n_replicas)]
    res = DiffusionAnalysis(trajs).run().results
    if res.D_einstein is None or not res.D_einstein > 0 or res.D_einstein_err is None:
        raise RuntimeError(f"plan: the probe at {scene.to_dict()} gave no D*")
    sd1 = res.D_einstein_err * math.sqrt(n_replicas) / _student(n_replicas) / res.D_einstein
    probe = Probe(n_replicas=n_replicas, D_einstein=float(res.D_einstein),
                  rel_sd_replica=float(sd1), budget=probe_budget(trajs, res, engine),
                  fit_range=[float(x) for x in res.fit_range or []],
                  cpu_s=time.process_time() - c0, seed=PROBE_SEED)
    if use_cache:
        from granlmp.io import atomic_write_text

        d = asdict(probe)
        d["budget"] = probe.budget.to_dict()
        cache = cache if isinstance(cache, dict) else {}
        cache[key] = d
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(path, json.dumps(cache, indent=1, sort_keys=True))
    return probe


# ------------------------------------------------------------------------- plan
def replicas_for(rel_sd_replica: float, stat_target: float) -> int:
    """The smallest B >= MIN_REPLICAS with t_B sigma_1 / sqrt(B) <= stat_target (at most
    MAX_REPLICAS)."""
    b = MIN_REPLICAS
    while b < MAX_REPLICAS and _student(b) * rel_sd_replica / math.sqrt(b) > stat_target:
        # jump close to the answer, then step (t_B is within 1% of 1 beyond B = 30)
        b = max(b + 1, int((rel_sd_replica / stat_target) ** 2 * 0.98))
    return min(b, MAX_REPLICAS)


def _systematic(budget: ErrorBudget, engine: str) -> dict[str, float | None]:
    """The probe's systematic components that carry over to the planned run."""
    out = {"fit_window": budget.fit_window, "finite_size": budget.finite_size,
           "concentration": budget.concentration}
    out["softness"] = budget.softness if engine == "lammps" else None
    return out


def plan(dim: int, packing_fraction: float, alpha: float, alpha0: float | None = None,
         mass_ratio: float = 1.0, size_ratio: float = 1.0, *, target_error: float,
         engine: str = "edmd", use_cache: bool = True) -> Plan:
    """The cheapest run whose predicted total error on D* (Einstein) is at most
    ``target_error`` (relative, one sigma), with its predicted CPU per engine.

    Raises SceneError naming the bad parameter. See the module docstring for the rules.
    """
    _check_args(target_error, engine)
    scene, stable, notes = base_scene(dim, packing_fraction, alpha, alpha0, mass_ratio,
                                      size_ratio)
    probe = run_probe(scene, engine, use_cache=use_cache)
    sys_terms = _systematic(probe.budget, engine)
    floor = math.sqrt(sum(v * v for v in sys_terms.values() if v is not None))
    reachable = stable and floor < target_error
    if floor < target_error:
        stat_target = math.sqrt(target_error**2 - floor**2)
    else:  # below the floor: plan for the floor plus half of it in statistics
        stat_target = max(0.5 * floor, 1e-6)
        notes.append(f"target {target_error:g} is below the systematic floor {floor:.3g} "
                     f"({_dominant(sys_terms)}); planned for a total of "
                     f"{math.hypot(floor, stat_target):.3g}")
    b = replicas_for(probe.rel_sd_replica, stat_target)
    n_less = _fewer_particles(scene, probe.rel_sd_replica, b, stat_target)
    if n_less is not None:  # MIN_REPLICAS of a smaller box suffice: cheaper
        scene = scene.replace(n_particles=n_less, **_impurities(scene, n_less))
        probe = run_probe(scene, engine, use_cache=use_cache)
        b = replicas_for(probe.rel_sd_replica, stat_target)
        notes.append(f"N lowered to {n_less}: {MIN_REPLICAS} replicas of the largest box "
                     "would beat the target (sigma_1 ~ N^(-1/2), measured)")
    if b >= MAX_REPLICAS and _student(b) * probe.rel_sd_replica / math.sqrt(b) > stat_target:
        reachable = False
        notes.append(f"the statistical target needs more than {MAX_REPLICAS} replicas")
    scene = scene.replace(n_replicas=b)
    stat = _student(b) * probe.rel_sd_replica / math.sqrt(b)
    bnotes = dict(probe.budget.notes)
    bnotes["statistical"] = (f"{b} replicas x sigma_1 = {probe.rel_sd_replica:.3g} per "
                             f"replica (probe of {probe.n_replicas} replicas)")
    budget = ErrorBudget(statistical=stat, statistical_uncertainty=1 / math.sqrt(2 * (b - 1)),
                         notes=bnotes, **sys_terms)
    cost, cpu = _costs(scene, notes)
    best = floor if stable else None
    return Plan(scene=scene, engine=engine, target_error=float(target_error),
                predicted_rel_error=float(budget.total or stat), error_budget=budget,
                predicted_cpu_s=cpu, cost=cost, reachable=reachable,
                best_reachable_error=best, probe=probe, notes=notes)


def _fewer_particles(scene: Scene, sd1: float, b: int, stat_target: float) -> int | None:
    """A smaller N for which MIN_REPLICAS replicas still meet ``stat_target``, from
    sigma_1 ~ N^(-1/2) with a 20% margin; None when the box is already as small as
    useful (N_MIN_PLAN, or the validator's smallest box)."""
    if b > MIN_REPLICAS:
        return None
    n0 = scene.n_particles
    need = (_student(b) * sd1 / math.sqrt(b) / stat_target) ** 2 * n0 * 1.2
    big = max(1.0, scene.size_ratio)
    n_box = math.ceil(scene.number_density * (MIN_BOX_DIAMETERS * big) ** scene.dim)
    n = max(int(math.ceil(need)), N_MIN_PLAN, n_box)
    return n if n < 0.8 * n0 else None


def _impurities(scene: Scene, n: int) -> dict[str, Any]:
    if scene.tracers.kind != "impurity":
        return {}
    return {"tracers.count": dilute_impurity_count(n, scene.size_ratio, scene.dim)}


def _dominant(terms: dict[str, float | None]) -> str:
    vals = [(v, k) for k, v in terms.items() if v is not None]
    return max(vals)[1] if vals else "none"


def _costs(scene: Scene, notes: list[str]) -> tuple[dict[str, CostPrediction],
                                                    dict[str, float]]:
    cost: dict[str, CostPrediction] = {}
    for e in ENGINES:
        try:
            cost[e] = cost_model(e, scene.dim).predict(scene)
        except (ImportError, RuntimeError, OSError) as exc:  # e.g. no LAMMPS here
            notes.append(f"no {e} cost model: {exc}")
    return cost, {e: c.total_s for e, c in cost.items()}


def format_plan(p: Plan) -> str:
    """The plan as text: the Scene's chosen fields, the predicted budget and CPU."""
    sc, b = p.scene, p.error_budget

    def f(v: float | None) -> str:
        return "-" if v is None else f"{100 * v:.2f}%"

    lines = [f"plan for d = {sc.dim}, packing fraction {sc.packing_fraction:g}, "
             f"alpha = {sc.alpha:g}, target {100 * p.target_error:.2g}% on D* "
             f"({'reachable' if p.reachable else 'NOT reachable'})",
             f"  n_particles {sc.n_particles}, n_replicas {sc.n_replicas}, s_max {sc.s_max:g}, "
             f"sample_interval {sc.sample_interval:g}, s_equilibrate {sc.s_equilibrate:g}"
             + (f", impurities {sc.n_impurities}" if sc.n_impurities else ""),
             f"  predicted error {f(p.predicted_rel_error)}: " + ", ".join(
                 f"{k} {f(getattr(b, k))}" for k in
                 ("statistical", "fit_window", "finite_size", "concentration", "softness"))
             + f"; dominant {b.dominant}",
             "  best reachable: " + (f(p.best_reachable_error) if p.best_reachable_error
                                     is not None else "none (unstable state)")]
    for e, c in p.cost.items():
        lines.append(f"  predicted CPU {e}: {c.total_s:.3g} s (engine {c.engine_s:.3g} s, "
                     f"analysis {c.analysis_s:.3g} s)")
    lines += [f"  note: {n}" for n in p.notes]
    return "\n".join(lines)
