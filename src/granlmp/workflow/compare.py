"""Both engines on one Scene: one table, one set of plots, theory beside them."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from granlmp.analysis import DiffusionAnalysis
from granlmp.scene import Scene
from granlmp.trajectory import Trajectory
from granlmp.workflow.report import budget_summary, error_basis, pm, ratio
from granlmp.workflow.run import analyse_scene, trajectory_path


def difference_sigma(a: dict[str, Any], b: dict[str, Any], key: str) -> float | None:
    """(b - a) in units of the combined error of the two estimates."""
    ea, eb = a.get(f"{key}_err"), b.get(f"{key}_err")
    if a.get(key) is None or b.get(key) is None or ea is None or eb is None:
        return None
    comb = math.hypot(ea, eb)
    return (b[key] - a[key]) / comb if comb > 0 else None


def _homogeneous(res: dict[str, Any]) -> str:
    h = res.get("homogeneity", {})
    if h.get("homogeneous", True):
        return "yes"
    return "no (" + ", ".join(h.get("flags", [])) + ")"


def compare_scene(scene: Scene, out: Path, engines: list[str], force: bool = False,
                  progress: bool = True) -> tuple[dict[str, Any], str]:
    results, analyses = {}, {}
    for e in engines:
        results[e], analyses[e] = analyse_scene(scene, e, out, force=force, progress=progress)
        if analyses[e] is None:  # summary from the cache: the curves need the trajectories
            trajs = [Trajectory.load(trajectory_path(out, e, k))
                     for k in range(scene.n_replicas)]
            analyses[e] = DiffusionAnalysis(trajs).run().results
    first = results[engines[0]]
    from granlmp.workflow.plots import plot_observables

    plots = plot_observables(analyses, first["theory"], out, dim=scene.dim, prefix="compare_")
    lines = [f"| quantity | {' | '.join(engines)} | theory |", "|---" * (len(engines) + 2) + "|"]

    def row(label: str, vals: list[str], th: str) -> None:
        lines.append(f"| {label} | {' | '.join(vals)} | {th} |")

    row("D* Einstein", [pm(results[e]["D_einstein"], results[e]["D_einstein_err"])
                        for e in engines], pm(first["D_theory"], None))
    row("D* Green-Kubo", [pm(results[e]["D_green_kubo"], results[e]["D_green_kubo_err"])
                          for e in engines],
        pm(first.get("D_theory_sonine2"), None) + " (Sonine 2)")
    row("D_E / D_theory", [ratio(results[e]["D_einstein"], first["D_theory"]) for e in engines],
        "1")
    row("D_GK / D_theory", [ratio(results[e]["D_green_kubo"], first["D_theory"])
                            for e in engines], "1")
    row("phi", [pm(results[e]["phi_measured"], results[e].get("phi_measured_err"))
                for e in engines], pm(first["phi_theory"], None))
    row("zeta*", [pm(results[e]["zeta_measured"], results[e].get("zeta_measured_err"))
                  for e in engines], pm(first["zeta_theory"], None))
    row("omega1*", [pm(results[e]["omega1_fit"], results[e].get("omega1_fit_err"))
                    for e in engines], pm(first["omega1_theory"], None))
    row("cpu s", [f"{results[e]['cpu_s']:.3g}" for e in engines], "-")
    # D* of either engine means what the theory means only in a homogeneous window
    row("homogeneous", [_homogeneous(results[e]) for e in engines], "assumed")
    # The combined sigma below is only as good as these bars (README "Analysis")
    row("error bars from", [error_basis(results[e]) for e in engines], "-")
    # relative one-sigma budget on D*: total (dominant component)
    row("D_E error budget", [budget_summary(results[e].get("error_budget")) for e in engines],
        "-")
    row("D_GK error budget", [budget_summary(results[e].get("error_budget_green_kubo"))
                              for e in engines], "-")
    row("flags", [", ".join(results[e].get("flags", [])) or "-" for e in engines], "-")
    table: dict[str, Any] = {"engines": results, "plots": plots}
    if len(engines) == 2:
        a, b = results[engines[0]], results[engines[1]]
        for key in ("D_einstein", "D_green_kubo"):
            table[f"{key}_difference_sigma"] = difference_sigma(a, b, key)
        lines.append("")
        for key in ("D_einstein", "D_green_kubo"):
            dsig = table[f"{key}_difference_sigma"]
            lines.append(f"{engines[1]} - {engines[0]} ({key}): "
                         + ("-" if dsig is None else f"{dsig:+.2f} combined sigma"))
    return table, "\n".join(lines)
