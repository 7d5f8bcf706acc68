"""The error budget of a quoted D*: every source of error, relative and one-sigma.

Each component is a relative one-sigma error on D* (``None`` where it does not apply or
was not assessed, with the reason in ``notes``); ``total`` adds the assessed components
in quadrature and ``dominant`` names the largest. :func:`error_budget` computes it for a
finished :class:`~granlmp.analysis.DiffusionAnalysis` (rules: docs/error-budget.md):

* ``statistical``: the block error bar over D*; ``statistical_uncertainty`` =
  1/sqrt(2(B - 1)), the relative uncertainty of that bar for B blocks;
* ``fit_window``: D* of the late half of the fit window minus D* of the early half, over
  D*, when that drift is resolved at two sigma of its own block error (else 0);
* ``finite_size``: from a caller's value or callable (None: "not assessed");
* ``concentration``: impurity Scenes; the budget is that of the tracer-limit value
  (``granlmp.theory.tracer_limit``: the measured D* times the binary-mixture correction),
  and the component is the uncertainty left after that correction, plus the effect on D*
  of a measured bath shift that departs from the mixture estimate beyond two sigma;
  ``not_dilute`` when it exceeds a third of the other components in quadrature. The
  raw bath shift (the fluid's measured cooling rate against Eq. 3.17 with a2, or a
  reference run) stays in the note;
* ``softness``: engines that are not exact hard spheres (LAMMPS), from the engine's
  :meth:`~granlmp.engines.Engine.systematic_terms` (None: "not assessed").

The components are data, :data:`BUDGET_TERMS` (name, systematic or not, when it applies):
the budget, its :func:`systematic_floor`, the planner's prediction and the reports read
that one list.

Example
-------
>>> b = ErrorBudget(statistical=0.004, fit_window=0.01)
>>> round(b.total, 5), b.dominant
(0.01077, 'fit_window')
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy import special  # stdtrit is scipy.stats.t.ppf, without importing scipy.stats

from granlmp.analysis.estimators import EinsteinEstimator, GreenKuboEstimator, t_factor
from granlmp.analysis.estimators import estimator as estimator_of

if TYPE_CHECKING:  # pragma: no cover
    from granlmp.analysis.diffusion import DiffusionAnalysis, Results
    from granlmp.engines import SystematicTerm
    from granlmp.scene import Scene


@dataclass(frozen=True)
class BudgetTerm:
    """One component of the error budget of D*."""

    #: the ErrorBudget field and JSON key
    name: str
    #: more replicas do not reduce it: part of the systematic floor
    systematic: bool
    #: when it applies, and who assesses it
    applies: str
    #: its name in a note ("box term" for finite_size)
    label: str
    #: an engine supplies it (Engine.systematic_terms); the note where the engine does not
    engine_note: str | None = None


#: the components, in the order they are reported
BUDGET_TERMS = (
    BudgetTerm("statistical", False, "always: the spread of independent blocks",
               "statistical"),
    BudgetTerm("fit_window", True, "always: the late-minus-early drift of the fit window, "
               "when resolved at two sigma", "fit-window drift"),
    BudgetTerm("finite_size", True, "where the caller assesses the periodic box's term "
               "(elastic 3D: granlmp.theory.finite_size)", "box term"),
    BudgetTerm("concentration", True, "impurity Scenes: the uncertainty of the "
               "tracer-limit correction (theory.tracer_limit)", "concentration"),
    BudgetTerm("softness", True, "engines that are not exact hard spheres (LAMMPS), from "
               "the engine's systematic_terms", "softness",
               engine_note="does not apply: hard spheres"),
)
#: the component names, in order (JSON keys scripts may rely on)
COMPONENTS = tuple(t.name for t in BUDGET_TERMS)
#: the components more replicas do not reduce
SYSTEMATIC = tuple(t.name for t in BUDGET_TERMS if t.systematic)
#: a cooling-rate shift below this is never called not dilute (relative); also the
#: not_dilute limit of the concentration term where no other component is assessed
DILUTE_SHIFT_FLOOR = 0.005
#: not_dilute: the concentration term beyond this fraction of the other components
DILUTE_FRACTION = 1.0 / 3.0
#: ... nor one within this many of its own standard errors
DILUTE_SHIFT_SIGMAS = 2.0
#: two-sided probability of the fit-window drift test (the 2-sigma level)
DRIFT_LEVEL = 0.9545

FLAG_NOT_DILUTE = "not_dilute"
FLAG_NON_DIFFUSIVE = "non_diffusive_window"


@dataclass(frozen=True)
class ErrorBudget:
    """Relative one-sigma errors on D*; ``None`` where a component does not apply."""

    #: spread of independent blocks (replicas by default)
    statistical: float | None = None
    #: relative uncertainty of the statistical bar itself, about 1/sqrt(2(B-1))
    statistical_uncertainty: float | None = None
    #: how far D* moves over defensible fit windows
    fit_window: float | None = None
    #: the periodic box's effect on D*
    finite_size: float | None = None
    #: the impurities' effect on the bath (tracer limit)
    concentration: float | None = None
    #: soft-sphere bias against hard spheres (LAMMPS only)
    softness: float | None = None
    #: why a component is None, or how it was assessed
    notes: dict[str, str] = field(default_factory=dict)
    #: the fit window, in s and in collisions per particle
    window_s: tuple[float, float] | None = None
    window_collisions: tuple[float, float] | None = None
    #: reasons this D* should not be quoted as the theory's ("not_dilute", ...)
    flags: tuple[str, ...] = ()

    @property
    def total(self) -> float | None:
        """The assessed components added in quadrature (None if none is assessed)."""
        vals = [v for v in (getattr(self, c) for c in COMPONENTS) if v is not None]
        return math.sqrt(sum(v * v for v in vals)) if vals else None

    @property
    def dominant(self) -> str | None:
        """The name of the largest assessed component."""
        vals = [(getattr(self, c), c) for c in COMPONENTS if getattr(self, c) is not None]
        return max(vals)[1] if vals else None

    def to_dict(self) -> dict[str, Any]:
        """JSON form: the components, ``statistical_uncertainty``, ``total``, ``dominant``,
        ``notes``, the window (``window_s``, ``window_collisions``) and ``flags``."""
        out: dict[str, Any] = {c: getattr(self, c) for c in COMPONENTS}
        out["statistical_uncertainty"] = self.statistical_uncertainty
        out["total"] = self.total
        out["dominant"] = self.dominant
        out["notes"] = dict(self.notes)
        out["window_s"] = None if self.window_s is None else list(self.window_s)
        out["window_collisions"] = None if self.window_collisions is None \
            else list(self.window_collisions)
        out["flags"] = list(self.flags)
        return out

    def systematic_floor(self) -> float:
        """The systematic components (:data:`SYSTEMATIC`) in quadrature: the total error of
        infinitely many replicas (0 when none is assessed)."""
        return math.sqrt(sum(v * v for v in (getattr(self, c) for c in SYSTEMATIC)
                             if v is not None))

    def floor_text(self) -> str:
        """The assessed systematic components as a note, e.g. 'fit-window drift 1.2%, box
        term 0.40%'."""
        return ", ".join(f"{t.label} {getattr(self, t.name):.2%}" for t in BUDGET_TERMS
                         if t.systematic and getattr(self, t.name) is not None)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ErrorBudget:
        """The inverse of :meth:`to_dict` (``total`` and ``dominant`` are derived again)."""

        def pair(v: Any) -> tuple[float, float] | None:
            return None if v is None else (float(v[0]), float(v[1]))

        return cls(**{c: d.get(c) for c in COMPONENTS},
                   statistical_uncertainty=d.get("statistical_uncertainty"),
                   notes=dict(d.get("notes") or {}), window_s=pair(d.get("window_s")),
                   window_collisions=pair(d.get("window_collisions")),
                   flags=tuple(d.get("flags") or ()))


# ------------------------------------------------------------------------ fit window
@dataclass(frozen=True)
class WindowDrift:
    """D* of the early and late halves of the fit window (the fit-window rule)."""

    early: float
    late: float
    #: late - early, and its one-sigma block error (Student-t scaled)
    delta: float
    delta_err: float
    #: |delta| beyond the two-sided DRIFT_LEVEL quantile of its block spread
    resolved: bool


def window_drift(s: np.ndarray, curve: np.ndarray, blocks: np.ndarray,
                 window: tuple[float, float], kind: Any, dim: int) -> WindowDrift | None:
    """Early-against-late halves of ``window`` for the Einstein (``kind = "einstein"`` or
    an EinsteinEstimator: MSD slope / 2d, Eq. 3.13) or Green-Kubo (mean of D*(s),
    Eq. 3.20) estimate (:meth:`~granlmp.analysis.estimators.EinsteinEstimator.estimate`).

    ``curve`` is the block-weighted curve the quoted D* comes from, ``blocks`` the
    per-block curves (B, lags). None when a half holds fewer than 3 lags.

    >>> s = np.arange(200) * 0.1
    >>> msd = 6 * 0.1 * s                                  # D* = 0.1 exactly: no drift
    >>> blk = msd + np.array([[0.0], [1e-3], [-1e-3]]) * s
    >>> w = window_drift(s, msd, blk, (2.0, 18.0), "einstein", 3)
    >>> abs(w.delta) < 1e-12, w.resolved
    (True, False)
    """
    lo, hi = window
    mid = 0.5 * (lo + hi)
    halves = [(s >= lo) & (s <= mid), (s >= mid) & (s <= hi)]
    if min(int(h.sum()) for h in halves) < 3:
        return None

    name = getattr(kind, "name", kind)
    estimate = (EinsteinEstimator if name == "einstein" else GreenKuboEstimator).estimate

    def est(c: np.ndarray, h: np.ndarray) -> float:
        return estimate(s, c, h, dim)

    early, late = est(curve, halves[0]), est(curve, halves[1])
    d_b = np.array([est(b, halves[1]) - est(b, halves[0]) for b in blocks])
    nb = len(d_b)
    sd = float(d_b.std(ddof=1)) / math.sqrt(nb) if nb >= 2 else math.nan
    t68 = t_factor(nb)
    t_lim = float(special.stdtrit(max(nb - 1, 1), 0.5 + DRIFT_LEVEL / 2))
    delta = late - early
    # (a drift at round-off level is no drift, however small the block spread)
    resolved = bool(math.isfinite(sd) and abs(delta) > t_lim * sd
                    and abs(delta) > 1e-9 * max(abs(early), abs(late)))
    return WindowDrift(early=early, late=late, delta=delta, delta_err=t68 * sd,
                       resolved=resolved)


# --------------------------------------------------------------------- concentration
@dataclass(frozen=True)
class ConcentrationCheck:
    """The fluid's measured cooling rate against the pure fluid's."""

    zeta: float
    zeta_err: float
    zeta_pure: float
    #: where zeta_pure comes from: "theory (Eq. 3.17, a2)" or "reference run"
    reference: str
    #: the tested shift and its one-sigma error: zeta/zeta_pure - 1 (for an elastic
    #: fluid, where zeta_pure = 0, the shift of the tracer-limit D* instead)
    shift: float
    shift_err: float
    threshold: float
    not_dilute: bool
    #: relative change of the tracer-limit impurity D* (Eq. 4.7) that the shift causes
    D_shift: float


def concentration_check(scene: Scene, zeta: float, zeta_err: float | None,
                        reference: tuple[float, float] | None = None) -> ConcentrationCheck:
    """Test the fluid's measured cooling rate ``zeta`` (Eq. 2.25) of an impurity Scene.

    The pure fluid cools at zeta*(1 + 3 a2/16) (Eq. 3.17, van Noije & Ernst), or at a
    ``reference`` (value, error) measured in a pure-fluid run. ``not_dilute`` when
    |shift| > max(DILUTE_SHIFT_FLOOR, DILUTE_SHIFT_SIGMAS sigma).
    """
    from granlmp.theory import zeta_star, zeta_star_a2
    from granlmp.theory.mixture import tracer_D

    d, eta = scene.dim, scene.packing_fraction
    if reference is None:
        z_ref, z_ref_err, label = zeta_star_a2(d, eta, scene.alpha), 0.0, \
            "theory (Eq. 3.17 with a2)"
    else:
        z_ref, z_ref_err, label = float(reference[0]), float(reference[1]), "reference run"
    err = 0.0 if zeta_err is None or not math.isfinite(zeta_err) else float(zeta_err)
    z_th = zeta_star(d, eta, scene.alpha)   # the bath of the Maxwellian D* theory

    def d_of(z: float) -> float:
        return tracer_D(d, eta, scene.alpha0, scene.mass_ratio, scene.size_ratio, z)

    if z_ref > 0:
        shift = zeta / z_ref - 1.0
        shift_err = math.hypot(err, z_ref_err * zeta / z_ref) / z_ref
        d_shift = d_of(z_th * (1.0 + shift)) / d_of(z_th) - 1.0
    else:  # elastic fluid: only the impurities cool it; test the D* it implies
        d0 = d_of(0.0)
        d_shift = d_of(zeta - z_ref) / d0 - 1.0
        shift = d_shift
        shift_err = abs(d_of(math.hypot(err, z_ref_err)) / d0 - 1.0)
    threshold = max(DILUTE_SHIFT_FLOOR, DILUTE_SHIFT_SIGMAS * shift_err)
    return ConcentrationCheck(zeta=float(zeta), zeta_err=err, zeta_pure=z_ref,
                              reference=label, shift=shift, shift_err=shift_err,
                              threshold=threshold, not_dilute=abs(shift) > threshold,
                              D_shift=d_shift)


def reference_scene(scene: Scene) -> Scene | None:
    """The pure-fluid Scene whose measured cooling rate is the ``not_dilute`` reference of
    an impurity Scene (None for self-diffusion or when the cooling is not observed): the
    same fluid, box rule and settings without the impurities, 8 tagged fluid particles,
    half the replicas (at least 2)."""
    if scene.n_impurities == 0 or "cooling" not in scene.observables:
        return None
    return scene.replace(tracers={"kind": "self", "count": min(8, scene.n_particles)},
                         observables=["msd", "cooling"],
                         n_replicas=max(2, scene.n_replicas // 2))


# ------------------------------------------------------------------------ the budget
FiniteSize = float | Callable[["Scene", "Results"], float | None] | None


def _collisions_per_s(analysis: DiffusionAnalysis) -> float | None:
    rates = [float(tr.collisions_per_particle[-1] / tr.s[-1])
             for tr in analysis.trajectories if tr.s[-1] > 0]
    return float(np.mean(rates)) if rates else None


def _statistical(r: Results, value: float, err: float | None,
                 notes: dict[str, str]) -> tuple[float | None, float | None]:
    nb = r.n_blocks
    if err is None or not math.isfinite(err) or value == 0 or nb < 2:
        notes["statistical"] = "not assessed: fewer than 2 blocks"
        return None, None
    kind = {"replicas": "replicas", "tracers": "tracer groups",
            "time": "time blocks"}.get(r.block_kind, r.block_kind)
    notes["statistical"] = f"{nb} {kind}"
    if r.block_kind != "replicas":
        notes["statistical"] += (
            f" of {r.n_replicas} replica(s): warning, tracers of one box share its "
            "collective modes, so this bar can be too small; use n_replicas >= 4")
    return abs(err / value), 1.0 / math.sqrt(2.0 * (nb - 1))


def _fit_window(analysis: DiffusionAnalysis, est: Any, value: float,
                notes: dict[str, str]) -> float | None:
    r = analysis.results
    ran = analysis.estimator(est.name)  # the run's estimator holds the block curves
    curve, blocks = (None, None) if ran is None else (ran.curve, ran.block_curves)
    if blocks is None or r.fit_range is None:
        notes["fit_window"] = "not assessed: no block curves"
        return None
    win = est.window(r)
    wd = window_drift(r.s, curve, blocks, (win[0], win[1]), est,
                      analysis.trajectories[0].scene.dim)
    if wd is None:
        notes["fit_window"] = "not assessed: a half of the window holds fewer than 3 lags"
        return None
    rel, rel_err = wd.delta / value, wd.delta_err / abs(value)
    if wd.resolved:
        notes["fit_window"] = (f"late - early half of the window: {rel:+.2%} ± {rel_err:.2%}"
                               f" of D* (early {wd.early:.5g}, late {wd.late:.5g})")
        return abs(rel)
    notes["fit_window"] = (f"no drift resolved: late - early half {rel:+.2%} ± {rel_err:.2%}"
                           " of D*, within 2 sigma")
    return 0.0


def _concentration(analysis: DiffusionAnalysis, scene: Scene,
                   reference: tuple[float, float] | None, value: float,
                   notes: dict[str, str]) -> float | None:
    """The concentration component: the tracer-limit correction's uncertainty, plus the
    effect on D* of a bath shift measured against a reference run beyond two sigma of
    the mixture estimate (docs/error-budget.md, "The concentration correction")."""
    from granlmp.theory.tracer_limit import box_free_D, tracer_correction

    r = analysis.results
    if scene.n_impurities == 0:
        notes["concentration"] = "does not apply: self-diffusion, no impurities"
        return None
    D = box_free_D(scene, value, r.D_einstein_err, r.fit_range)
    c = tracer_correction(scene.dim, scene.packing_fraction, scene.alpha, scene.n_particles,
                          scene.n_impurities, scene.mass_ratio, scene.size_ratio,
                          scene.alpha0, scene.alpha00, D_measured=D)
    term, note = c.uncertainty, (
        f"tracer-limit correction x{c.D_factor:.4f} on D*, x{c.phi_factor:.4f} on phi "
        f"(bath shift {c.bath_shift:+.2%}, impurity-impurity collisions "
        f"{c.impurity_share:.1%} of the impurity's), uncertainty {c.uncertainty:.2%} "
        f"({c.fraction:.0%} of the correction)")
    if r.zeta_measured is None or not math.isfinite(r.zeta_measured):
        notes["concentration"] = note + "; raw bath shift not measured (no 'cooling')"
        return term
    k = concentration_check(scene, r.zeta_measured, r.zeta_measured_err, reference)
    what = "zeta*" if k.zeta_pure > 0 else "tracer D* (elastic fluid)"
    note += (f"; raw: fluid zeta* {k.zeta:.5g} ± {k.zeta_err:.2g} against pure "
             f"{k.zeta_pure:.5g} ({k.reference}): {what} shift {k.shift:+.2%} ± "
             f"{k.shift_err:.2%}, uncorrected tracer-limit D* moves {k.D_shift:+.2%}")
    model = c.bath_shift if k.zeta_pure > 0 else None
    if reference is not None and model is not None \
            and abs(k.shift - model) > DILUTE_SHIFT_SIGMAS * k.shift_err:
        # the measured bath departs from the estimate: its effect on D* is not corrected
        extra = abs(_bath_effect(scene, k.shift) - _bath_effect(scene, model))
        term = math.hypot(term, extra)
        note += (f"; departs from the estimate {model:+.2%} beyond 2 sigma: "
                 f"{extra:.2%} on D* added")
    notes["concentration"] = note
    return term


def _bath_effect(scene: Scene, shift: float) -> float:
    """Relative change of the tracer-limit D* (Eq. 4.7) in a bath whose cooling rate is
    shifted by ``shift``."""
    from granlmp.theory import zeta_star
    from granlmp.theory.mixture import tracer_D

    z = zeta_star(scene.dim, scene.packing_fraction, scene.alpha)
    args = (scene.dim, scene.packing_fraction, scene.alpha0, scene.mass_ratio,
            scene.size_ratio)
    return tracer_D(*args, z * (1.0 + shift)) / tracer_D(*args, z) - 1.0


def _not_dilute(conc: float | None, others: Sequence[float | None],
                notes: dict[str, str]) -> bool:
    """The concentration term is not small against the rest of the quoted error."""
    if conc is None:
        return False
    rest = math.sqrt(sum(v * v for v in others if v is not None))
    limit = DILUTE_FRACTION * rest if rest > 0 else DILUTE_SHIFT_FLOOR
    if conc > limit:
        notes["concentration"] += (f"; NOT DILUTE: {conc:.2%} beyond {limit:.2%} "
                                   "(a third of the other components)")
        return True
    return False


def _legacy_terms(engine: str | None, softness: float | None) -> tuple[SystematicTerm, ...]:
    """The engine terms of a caller that gives ``softness`` by value (or not at all): a
    registered engine that is not exact hard spheres gets it, assessed or not."""
    from granlmp.engines import SystematicTerm, find_engine

    eng = find_engine(engine)
    if eng is None or eng.hard_spheres:
        return ()
    return (SystematicTerm("softness", softness, "not assessed" if softness is None else
                           "leading-order soft-sphere bias of the raw value; "
                           "--hard-sphere-limit removes it"),)


def _engine_terms(terms: Sequence[SystematicTerm], notes: dict[str, str]) -> dict[str, Any]:
    """The engine-supplied components (BudgetTerm.engine_note set) from ``terms``."""
    given = {t.name: t for t in terms}
    out: dict[str, Any] = {}
    for bt in BUDGET_TERMS:
        if bt.engine_note is None:
            continue
        t = given.get(bt.name)
        out[bt.name] = None if t is None else t.raw
        notes[bt.name] = bt.engine_note if t is None else t.raw_note
    return out


def error_budget(analysis: DiffusionAnalysis, scene: Scene | None = None,
                 engine: str | None = None, *, estimator: Any = "einstein",
                 finite_size: FiniteSize = None, softness: float | None = None,
                 zeta_reference: tuple[float, float] | None = None,
                 terms: Sequence[SystematicTerm] | None = None) -> ErrorBudget | None:
    """The error budget of the D* of ``estimator`` (an
    :class:`~granlmp.analysis.estimators.EinsteinEstimator` or GreenKuboEstimator, or its
    name "einstein" / "green_kubo") of a finished analysis (None when that D* was not
    measured).

    ``scene`` and ``engine`` default to the trajectories'. Hooks for terms assessed
    elsewhere: ``finite_size`` (a relative error, or a callable (scene, results) -> it),
    ``terms`` (the engine's :meth:`~granlmp.engines.Engine.systematic_terms` at the run's
    settings; without it, ``softness`` gives that term's value for an engine that is not
    exact hard spheres), ``zeta_reference`` (the pure fluid's measured (zeta*, error),
    instead of the a2 theory).

    Example
    -------
    >>> from granlmp.analysis import DiffusionAnalysis                  # doctest: +SKIP
    >>> a = DiffusionAnalysis(trajectories).run()                       # doctest: +SKIP
    >>> error_budget(a).to_dict()["dominant"]                           # doctest: +SKIP
    'fit_window'
    """
    est = estimator_of(estimator)
    r = analysis.results
    tr0 = analysis.trajectories[0]
    scene = tr0.scene if scene is None else scene
    engine = tr0.engine if engine is None else engine
    value, err = getattr(r, est.value), getattr(r, est.value + "_err")
    if value is None or not math.isfinite(value):
        return None
    notes: dict[str, str] = {}
    stat, stat_u = _statistical(r, value, err, notes)
    fw = _fit_window(analysis, est, value, notes)
    fs = finite_size(scene, r) if callable(finite_size) else finite_size
    notes["finite_size"] = "not assessed" if fs is None else (
        "size of the periodic box's term on D* (docs/finite-size.md)")
    conc = _concentration(analysis, scene, zeta_reference, value, notes)
    eng_terms = _engine_terms(_legacy_terms(engine, softness) if terms is None else terms,
                              notes)
    not_dilute = _not_dilute(conc, [stat, fw, fs, *eng_terms.values()], notes)
    flags = ([FLAG_NOT_DILUTE] if not_dilute else []) \
        + ([] if r.diffusive else [FLAG_NON_DIFFUSIVE])
    rate = _collisions_per_s(analysis)
    win = tuple(r.fit_range) if r.fit_range else None
    return ErrorBudget(
        statistical=stat, statistical_uncertainty=stat_u, fit_window=fw, finite_size=fs,
        concentration=conc, **eng_terms, notes=notes,
        window_s=None if win is None else (float(win[0]), float(win[1])),
        window_collisions=None if win is None or rate is None
        else (float(win[0] * rate), float(win[1] * rate)),
        flags=tuple(flags))
