"""Tables, figure and report of ``granlmp demo impurity`` (:mod:`.demo_impurity`).

Every number comes from a typed :class:`~granlmp.workflow.run_summary.RunSummary` (the
rows of the study) or a :class:`~granlmp.workflow.plan.Plan`; where a number must not be
quoted its cell holds the reason instead: the planner's refusal, ``theory_breakdown``
(the theory has no D0* there: an order is NaN or not positive) or
``non_diffusive_window`` (the fit window never became diffusive).

Example
-------
>>> cell_ratio(Quoted(0.11, 0.0011, None, False), 0.1)
'1.100 ± 0.011'
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from granlmp._version import __version__
from granlmp.analysis.budget import FLAG_NON_DIFFUSIVE, ErrorBudget
from granlmp.theory.tracer_limit import corrected
from granlmp.workflow.hard_sphere_limit import REL_UNCERTAINTY
from granlmp.workflow.report import pct, pm
from granlmp.workflow.run_summary import RunSummary, SweepRow

if TYPE_CHECKING:
    from granlmp.workflow.demo_impurity import State, StatePlan

#: the theory_table keys of D0* the study reads (by name here only): the first Sonine /
#: first cumulant D0* (Eq. 4.7), the second Sonine order with the fluid's a2, and the
#: converged solution of Eq. 4.22 (theory_table's converged reference)
FIRST_SONINE = "D"
SECOND_SONINE = "D_sonine2_a2"
CONVERGED = "D_enskog"
THEORY_LABELS = {FIRST_SONINE: "first Sonine, Eq. 4.7",
                 SECOND_SONINE: "second Sonine with a2",
                 CONVERGED: "Eq. 4.22 converged"}
#: the temperature ratio phi of the theory (Eq. 3.18)
PHI = "phi"
FLAG_THEORY = "theory_breakdown"
FIGURE = "D0_over_first_sonine.png"


@dataclass
class Study:
    """The planned, run study: plans (or refusals), rows by (state, engine), theory."""

    plans: list[StatePlan]
    rows: dict[tuple[State, str], SweepRow]
    theory: dict[State, dict[str, float]]
    engines: list[str]
    quick: bool
    #: the error each state was planned for, and the CPU the study may spend
    target: float
    cpu_budget_s: float
    #: the part of the budget the first engine may spend
    first_engine_share: float = 1.0

    @staticmethod
    def theory_keys() -> dict[str, str]:
        return {"first_sonine": FIRST_SONINE, "second_sonine": SECOND_SONINE,
                "converged": CONVERGED, "phi": PHI}

    def result(self, st: State, engine: str) -> RunSummary | None:
        row = self.rows.get((st, engine))
        return row.result if row is not None and row.ok else None


@dataclass(frozen=True)
class Quoted:
    """The value of a result to quote (a LAMMPS result's hard-sphere limit where it
    carries one), its statistical error and its total relative error budget."""

    value: float | None
    err: float | None
    total: float | None
    hard_sphere: bool


#: quoted key -> (tracer_limit key of the corrected value, of its factor, of its uncertainty)
TRACER_KEYS = {"D_einstein": ("D_einstein", "D_factor", "uncertainty"),
               "phi_measured": ("phi", "phi_factor", "phi_uncertainty")}


def quoted(r: RunSummary, key: str = "D_einstein") -> Quoted:
    """``key`` of ``r`` as docs/softness.md tells users to quote it: the
    ``hard_sphere_limit`` where the result carries one, the raw value otherwise, and for
    an impurity that value taken to the tracer limit (``tracer_limit``: its factor, its
    uncertainty added in quadrature); for D* the total budget with the softness term
    replaced by the correction's error."""
    lim = ((r.hard_sphere_limit or {}).get("limit") or {}).get(key) or {}
    hs = lim.get("value") is not None
    value = lim["value"] if hs else getattr(r, key)
    err = lim.get("err") if hs else getattr(r, f"{key}_err")
    tl, names = r.tracer_limit or {}, TRACER_KEYS.get(key)
    if names and tl.get(names[0]) is not None and value is not None:
        value, err = corrected(value, err or 0.0, float(tl[names[1]]), float(tl[names[2]]))
    total = None
    if key == "D_einstein" and r.error_budget:
        b = ErrorBudget.from_dict(r.error_budget)
        if hs and b.softness is not None:
            b = ErrorBudget(**{**vars(b), "softness": REL_UNCERTAINTY[key] * b.softness})
        total = b.total
    return Quoted(value, err, total, hs)


def theory_ok(th: dict[str, float], key: str) -> bool:
    v = th.get(key)
    return v is not None and math.isfinite(v) and v > 0


def cell_ratio(q: Quoted, ref: float) -> str:
    """'value/ref ± err/ref' (three decimals), '-' without a value."""
    if q.value is None:
        return "-"
    s = f"{q.value / ref:.3f}"
    return s + (f" ± {abs(q.err / ref):.3f}" if q.err is not None else "")


def d_flag(r: RunSummary, th: dict[str, float]) -> str | None:
    """Why D0* of ``r`` must not be set beside the theory, or None."""
    if FLAG_NON_DIFFUSIVE in r.flags or not r.diffusive:
        return FLAG_NON_DIFFUSIVE
    if FLAG_THEORY in r.flags or not theory_ok(th, CONVERGED):
        return FLAG_THEORY
    return None


def _missing(study: Study, sp: StatePlan, engine: str) -> str | None:
    """The reason a (state, engine) has no result, or None when it has one."""
    if sp.refusal:
        return "planner refused"
    row = study.rows.get((sp.state, engine))
    if row is None:
        return sp.skipped.get(engine, "not run")
    return None if row.ok else f"failed: {first_line(row.error)}"


def first_line(text: str | None) -> str:
    """The first line of an error message, fit for a Markdown table cell."""
    return (text or "").strip().splitlines()[0].replace("|", "/") if text else ""


def results_table(study: Study) -> str:
    """Per state and engine: the run, D0* and phi against the theory, budget, flags."""
    head = ["state", "engine", "N", "impurities", "replicas", "D0*",
            "D0*/first Sonine", "D0*/converged", "phi", "phi/Eq. 3.18", "budget on D0*",
            "flags"]
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for sp in study.plans:
        th = study.theory[sp.state]
        for e in study.engines:
            why = _missing(study, sp, e)
            r = study.result(sp.state, e)
            if why or r is None:
                lines.append(f"| {sp.state.name} | {e} | {why} |" + " |" * (len(head) - 3))
                continue
            sc = sp.scenes[e]
            d, phi = quoted(r), quoted(r, "phi_measured")
            flag = d_flag(r, th)
            label = " (hard-sphere limit)" if d.hard_sphere else ""
            if flag:
                dcells = [flag] * 3
            else:
                dcells = [pm(d.value, d.err) + label, cell_ratio(d, th[FIRST_SONINE]),
                          cell_ratio(d, th[CONVERGED])]
            lines.append("| " + " | ".join([
                sp.state.name, e, str(sc.n_particles), str(sc.n_impurities),
                str(sc.n_replicas), *dcells, pm(phi.value, phi.err),
                cell_ratio(phi, th[PHI]) if sc.n_impurities else "self",
                pct(d.total), ", ".join(r.flags) or "-"]) + " |")
    return "\n".join(lines)


def budget_table(study: Study) -> str:
    """Per state: the plan (or its refusal), and per engine the replicas run, the
    predicted and achieved error on D0* and the predicted and measured CPU."""
    head = ["state", "N", "impurities", "replicas planned", "s_max", "predicted",
            "floor"]
    for e in study.engines:
        head += [f"{e} replicas (predicted)", f"{e} achieved (dominant)",
                 f"{e} CPU s predicted / measured"]
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for sp in study.plans:
        p = sp.plan
        if p is None:
            lines.append(f"| {sp.state.name} | refused (Notes) |" + " |" * (len(head) - 2))
            continue
        sc = p.scene
        floor = p.best_reachable_error
        cells = [sp.state.name, str(sc.n_particles), str(sc.n_impurities),
                 str(sc.n_replicas), f"{sc.s_max:g}", pct(p.predicted_rel_error),
                 ("none (unstable)" if floor is None else pct(floor))
                 + ("" if p.reachable else " (target not reachable)")]
        for e in study.engines:
            b, pred = sp.cuts.get(e, (sp.scenes[e].n_replicas if e in sp.scenes else 0,
                                      p.predicted_rel_error))
            r = study.result(sp.state, e)
            bud = (r.error_budget if r else None) or {}
            cpu = sp.predicted_cpu_s.get(e)
            cells += [f"{b} ({pct(pred)})" if e in sp.scenes else "not run",
                      f"{pct(bud.get('total'))} ({bud.get('dominant') or '-'})",
                      ("-" if cpu is None else f"{cpu:.3g}") + " / "
                      + (f"{r.cpu_s:.3g}" if r else "-")]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def headline_table(study: Study) -> str:
    """One line per state family (packing, sigma0/sigma, alpha): per m0/m, D0* over the
    converged theory ± the statistical bar (* where the result carries a flag), the
    engines separated by ' / '."""
    masses = sorted({sp.state.mass_ratio for sp in study.plans})
    fams: dict[tuple[float, float, float], dict[float, StatePlan]] = {}
    for sp in study.plans:
        fams.setdefault(sp.state.family, {})[sp.state.mass_ratio] = sp
    lines = ["| packing, sigma0/sigma, alpha = alpha0 | "
             + " | ".join(f"m0/m = {m:g}" for m in masses) + " |",
             "|---" * (len(masses) + 1) + "|"]
    for (eta, s, a), by_m in fams.items():
        cells = []
        for m in masses:
            sp = by_m.get(m)
            cells.append("" if sp is None else _headline_cell(study, sp))
        lines.append(f"| {eta:g}, {s:g}, {a:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _headline_cell(study: Study, sp: StatePlan) -> str:
    if sp.refusal:
        return "planner refused"
    th = study.theory[sp.state]
    parts = []
    for e in study.engines:
        r = study.result(sp.state, e)
        if r is None:
            parts.append((_missing(study, sp, e) or "-").split(":")[0])
            continue
        flag = d_flag(r, th)
        parts.append(flag or cell_ratio(quoted(r), th[CONVERGED]) + (" *" if r.flags else ""))
    return " / ".join(parts)


def figure_points(study: Study, st: State, engine: str) -> tuple[float, float, float] | None:
    """(D0*/first Sonine, statistical bar, total bar) of one run, None where it has no
    value to set beside the theory."""
    r = study.result(st, engine)
    th = study.theory[st]
    if r is None or d_flag(r, th) or not theory_ok(th, FIRST_SONINE):
        return None
    q = quoted(r)
    if q.value is None:
        return None
    y = q.value / th[FIRST_SONINE]
    stat = abs(q.err / th[FIRST_SONINE]) if q.err is not None else math.nan
    return y, stat, abs(q.total * y) if q.total is not None else math.nan


def impurity_figure(study: Study, path: Path) -> Path:
    """D0* over the first-Sonine value against m0/m, one panel per (alpha, sigma0/sigma):
    the second Sonine (with a2) and the converged theory as lines, one colour per
    packing, the engines as points with their total (light) and statistical bars."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    alphas = sorted({sp.state.alpha for sp in study.plans}, reverse=True)
    sizes = sorted({sp.state.size_ratio for sp in study.plans})
    fig, axes = plt.subplots(len(alphas), len(sizes), figsize=(3.4 * max(2, len(sizes)),
                             2.6 * len(alphas) + 0.5), squeeze=False, sharex=True)
    colors = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    etas = sorted({sp.state.packing_fraction for sp in study.plans})
    masses = sorted({sp.state.mass_ratio for sp in study.plans})
    markers = dict(zip(study.engines, itertools.cycle("osD^v"), strict=False))
    for (i, a), (j, s) in itertools.product(enumerate(alphas), enumerate(sizes)):
        ax = axes[i][j]
        for k, eta in enumerate(etas):
            sts = sorted((sp.state for sp in study.plans if sp.state.family == (eta, s, a)),
                         key=lambda x: x.mass_ratio)
            _draw_family(ax, study, sts, colors[k % len(colors)], markers, f"{eta:g}", k)
        ax.axhline(1.0, color="k", lw=0.6)
        ax.set_xscale("log")
        ax.set_xticks(masses, [f"{m:g}" for m in masses])
        ax.minorticks_off()
        ax.set_title(f"alpha = alpha0 = {a:g}, sigma0/sigma = {s:g}", fontsize=8)
        ax.tick_params(labelsize=7)
        if i == len(alphas) - 1:
            ax.set_xlabel("m0/m", fontsize=8)
        if j == 0:
            ax.set_ylabel("D0* / first Sonine", fontsize=8)
    axes[0][0].legend(fontsize=6, loc="best")
    fig.suptitle("lines: Eq. 4.22 converged (solid), second Sonine with a2 (dashed)\n"
                 "bars: statistical (dark), total error budget (light)", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def _draw_family(ax: object, study: Study, sts: list[State], color: str,
                 markers: dict[str, str], eta: str, k: int) -> None:
    """One packing of one panel: the theory lines and each engine's points."""
    for key, ls in ((CONVERGED, "-"), (SECOND_SONINE, "--")):
        xy = [(st.mass_ratio, study.theory[st][key] / study.theory[st][FIRST_SONINE])
              for st in sts if theory_ok(study.theory[st], key)
              and theory_ok(study.theory[st], FIRST_SONINE)]
        if xy:
            ax.plot(*zip(*xy, strict=True), ls=ls, color=color, lw=1,  # type: ignore[attr-defined]
                    label=f"packing {eta}" if key == CONVERGED else None)
    for n, e in enumerate(study.engines):
        pts = [(st.mass_ratio, figure_points(study, st, e)) for st in sts]
        pts = [(m * (1 + 0.04 * (2 * n + k - 1)), p) for m, p in pts if p is not None]
        if not pts:
            continue
        x = [m for m, _ in pts]
        y = [p[0] for _, p in pts]
        ax.errorbar(x, y, yerr=[p[2] for _, p in pts], fmt="none", ecolor=color,  # type: ignore[attr-defined]
                    alpha=0.3, elinewidth=5)
        ax.errorbar(x, y, yerr=[p[1] for _, p in pts], fmt=markers[e], color=color,  # type: ignore[attr-defined]
                    ms=4, capsize=2, label=f"{e}, packing {eta}")


def report_text(study: Study, wall: float, cpu: float) -> str:
    """The Markdown report: what was run, the headline, the per-state tables, the figure,
    and every refusal and flag spelled out."""
    budget = study.cpu_budget_s
    lines = [
        "# granlmp demo impurity: impurity diffusion in a freely cooling granular gas (d = 3)",
        "",
        f"granlmp {__version__}; engines: {', '.join(study.engines)}; wall time {wall:.0f} s, "
        f"CPU {cpu:.0f} s (user + system, all processes)"
        + (" (quick study: a smoke test, not a measurement)" if study.quick else ""),
        "",
        "One impurity species (mass m0, diameter sigma0, restitution alpha0 = alpha with the "
        "fluid) in the homogeneous cooling state of smooth inelastic hard spheres, held at "
        "constant temperature by global rescaling. D0* is the Einstein slope of MSD*(s) "
        "(Eq. 3.13), phi = T0/T the impurity's temperature ratio; the theory is phi of "
        f"Eq. 3.18 and D0* in three orders: {THEORY_LABELS[FIRST_SONINE]} "
        f"(`{FIRST_SONINE}`), {THEORY_LABELS[SECOND_SONINE]} (`{SECOND_SONINE}`) and "
        f"{THEORY_LABELS[CONVERGED]} (`{CONVERGED}`, with the HCS cumulants of both "
        "species), keys of `granlmp.theory.theory_table`. m0/m = 1 at sigma0 = sigma is "
        "self-diffusion (every particle a tracer). Impurity values are taken to the "
        "tracer limit (`tracer_limit` of the results: one impurity in a pure fluid, the "
        "correction's uncertainty in the error); LAMMPS values are their "
        "`hard_sphere_limit` (marked), docs/softness.md.",
        "",
        f"Every state is planned (`granlmp plan`) for {pct(study.target)} on D0*; a state "
        f"the planner refuses shows its refusal. The runs share {budget:.0f} predicted CPU "
        f"s, {study.engines[0]} first (at most {study.first_engine_share:.0%} of them): "
        "an engine whose planned "
        "runs do not fit its part runs the states whose smallest run fits, cheapest "
        "first, each cut to the replicas its share pays for (the budget table gives the "
        "count and its predicted error; the others say 'not run' with their predicted "
        "cost).",
        "",
        "## Headline: D0* / converged theory",
        "",
        f"± the statistical and concentration error; engines {' / '.join(study.engines)}; "
        "* the result carries a flag (the results table names it: `not_dilute`, a "
        "homogeneity flag).",
        "",
        headline_table(study),
        "",
        f"![D0* over the first Sonine value]({FIGURE})",
        "",
        "## Results per state",
        "",
        results_table(study),
        "",
        "## Plan and error budget per state",
        "",
        "'predicted' is the plan's total at its replicas, 'floor' the error more replicas "
        "cannot reduce (the probe's fit-window drift, the box and concentration terms); an "
        "engine run with fewer replicas than planned shows that count and its predicted "
        "error.",
        "",
        budget_table(study),
        "",
    ]
    return "\n".join(lines + _notes(study)) + "\n"


def _notes(study: Study) -> list[str]:
    """Refusals (each text once, with its states), theory breakdowns and non-diffusive
    windows, one sentence each."""
    out = ["## Notes", ""]
    refusals: dict[str, list[str]] = {}
    for sp in study.plans:
        if sp.refusal:
            refusals.setdefault(sp.refusal, []).append(sp.state.name)
            continue
        th = study.theory[sp.state]
        if not theory_ok(th, CONVERGED):
            out.append(f"- {sp.state.name}: {FLAG_THEORY}: the converged D0* of Eq. 4.22 "
                       "does not exist here (no solution in the speed cut-off).")
        for e in study.engines:
            r = study.result(sp.state, e)
            if r is not None and d_flag(r, th) == FLAG_NON_DIFFUSIVE:
                out.append(f"- {sp.state.name}, {e}: {FLAG_NON_DIFFUSIVE}: MSD*(s) did not "
                           "reach its linear regime in the fit window; no D0* is quoted.")
    for e in study.engines:
        skipped = [f"{sp.state.name} ({sp.skipped[e].split(': ', 1)[-1]})"
                   for sp in study.plans if e in sp.skipped]
        if skipped:
            out.append(f"- {e} did not run {len(skipped)} state(s): {'; '.join(skipped)}.")
    failures: dict[str, list[str]] = {}
    for (st, e), row in study.rows.items():
        if not row.ok:
            failures.setdefault(f"{e}: {row.error}", []).append(st.name)
    for text, names in failures.items():
        out.append(f"- {len(names)} run(s) failed ({'; '.join(names)}): "
                   + " ".join(text.split()))
    for text, names in refusals.items():
        out.append(f"- the planner refused {len(names)} state(s) ({'; '.join(names)}): "
                   f"{text}")
    out += ["", "Per-state folders under `runs/` hold results_<engine>.json; "
            "`impurity.json` holds every state's plan or refusal, theory and results."]
    return out
