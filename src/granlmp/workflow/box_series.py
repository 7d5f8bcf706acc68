"""A box series: one state run at K box sizes, D* fitted to the box law.

``granlmp run SCENE.toml --box-series K`` runs the Scene at K particle numbers (the
Scene's own N and smaller boxes down to a few hundred particles, or to 0.3 L_shear in
the cooling state), analyses every box with one common fit window, and fits

    D*(L) = D*_inf + c * B(L)/B(L_0)

where B(L) is the box term of :mod:`granlmp.theory.finite_size` (Yeh-Hummer-like
1/L in 3D with the fit window's transient, the logarithm in 2D, the transverse-mode
sum in the cooling state).  ``c`` is free, so the fit measures the amplitude of the
box law instead of assuming it; ``D*_inf`` is the extrapolated value where a limit
exists (elastic, d = 3) and ``None`` otherwise.

Example
-------
>>> from granlmp.workflow.box_series import box_sizes
>>> box_sizes(3, 0.1, 1.0, 2000, 3)
[250, 707, 2000]
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from granlmp.scene import Scene

#: smallest box of a series (particles) in the elastic case
MIN_SERIES_N = 250


@dataclass(frozen=True)
class BoxPoint:
    """One box of a series: measured D* and the predicted box term."""

    n_particles: int
    box_length: float
    L_over_L_shear: float | None
    D: float
    D_err: float
    fit_range: tuple[float, float]
    box_term: float
    box_term_err: float
    transverse_ratio_mean: float | None = None
    cpu_s: float = 0.0


@dataclass(frozen=True)
class BoxSeries:
    """A fitted box series: the points, the law's amplitude and the corrected value."""

    points: list[BoxPoint]
    #: fitted D* in a box without the box term (None where no limit exists)
    D_inf: float | None
    D_inf_err: float | None
    #: measured amplitude of the box term over the predicted one (1 = theory)
    amplitude: float
    amplitude_err: float
    chi2_per_dof: float | None
    notes: dict[str, str] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def box_sizes(dim: int, packing_fraction: float, alpha: float, n_max: int, k: int,
              n_min: int | None = None) -> list[int]:
    """K particle numbers, geometrically spaced up to ``n_max``.

    The smallest is ``MIN_SERIES_N`` particles (elastic) or the box of 0.3 L_shear
    (cooling state), never below the 5-diameter minimum box.
    """
    if k < 2:
        raise ValueError(f"box-series: K must be >= 2, got {k}")
    from granlmp.theory import instability_lengths, number_density

    n = number_density(dim, packing_fraction)
    floor = math.ceil(n * 5.5**dim)
    if n_min is None:
        n_min = MIN_SERIES_N
        ls = instability_lengths(dim, packing_fraction, alpha)["shear"]
        if math.isfinite(ls):
            n_min = round(n * (0.3 * ls) ** dim)
    n_min = max(n_min, floor)
    if n_max <= n_min:
        raise ValueError(f"box-series: n_particles = {n_max} leaves no room for {k} boxes "
                         f"above the smallest ({n_min}); use more particles")
    return [int(round(x)) for x in np.geomspace(n_min, n_max, k)]


@dataclass(frozen=True)
class BoxMeasurement:
    """D* of one box, analysed over a given fit window."""

    scene: Scene
    D: float
    D_err: float
    fit_range: tuple[float, float]
    n_blocks: int
    transverse_ratio_mean: float | None
    cpu_s: float


def measure_box(scene: Scene, out_dir: str | Path, fit_range: tuple[float, float],
                engine: str = "edmd", progress: bool = False) -> BoxMeasurement:
    """Run (or reuse) every replica of ``scene`` and fit D* over ``fit_range``.

    Replica trajectories are cached in ``out_dir`` exactly as :func:`run_scene` caches
    them (same file names, same validity checks), so an interrupted series resumes; the
    analysed numbers are kept in ``box_<engine>.json`` for the same Scene, window and
    code version.
    """
    import json

    from granlmp import __version__
    from granlmp.analysis import DiffusionAnalysis
    from granlmp.io import atomic_write_text
    from granlmp.workflow.run import replica_trajectories
    from granlmp.workflow.summary import ANALYSIS_VERSION

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stamp = {"scene_key": scene.key(), "fit_range": [float(fit_range[0]), float(fit_range[1])],
             "code_version": __version__, "analysis_version": ANALYSIS_VERSION}
    cache = out / f"box_{engine}.json"
    try:
        old = json.loads(cache.read_text())
        if all(old.get(k) == v for k, v in stamp.items()):
            return BoxMeasurement(scene, old["D"], old["D_err"], tuple(old["fit_range"]),
                                  old["n_blocks"], old["transverse_ratio_mean"], old["cpu_s"])
    except (OSError, ValueError, KeyError, TypeError):
        pass  # absent or unusable: recompute
    trajs = replica_trajectories(scene, engine, out, progress=progress)
    r = DiffusionAnalysis(trajs, fit_range=fit_range).run().results
    tr_mean = None
    if "transverse_ratio" in trajs[0].monitors:
        tr_mean = float(np.mean([np.mean(t.monitors["transverse_ratio"]) for t in trajs]))
    m = BoxMeasurement(scene, float(r.D_einstein), float(r.D_einstein_err),
                       (float(fit_range[0]), float(fit_range[1])), int(r.n_blocks),
                       tr_mean, float(sum(t.meta.get("cpu_s", 0.0) for t in trajs)))
    atomic_write_text(cache, json.dumps({**stamp, "D": m.D, "D_err": m.D_err,
                                         "n_blocks": m.n_blocks,
                                         "transverse_ratio_mean": m.transverse_ratio_mean,
                                         "cpu_s": m.cpu_s}))
    return m


def fit_box_law(points: list[BoxPoint], has_limit: bool) -> BoxSeries:
    """Weighted least squares of D*_i = D*_inf + c b_i over the boxes (b_i = box_term).

    ``c`` is the measured amplitude of the predicted box law (1 when the theory is right);
    ``D_inf`` is reported only where an infinite-box limit exists (``has_limit``).
    """
    D = np.array([p.D for p in points])
    e = np.array([p.D_err for p in points])
    b = np.array([p.box_term for p in points])
    w = 1.0 / e**2
    A = np.stack([np.ones_like(b), b], axis=1)
    cov = np.linalg.inv(A.T @ (w[:, None] * A))
    d_inf, c = cov @ (A.T @ (w * D))
    res = D - (d_inf + c * b)
    dof = len(points) - 2
    chi2 = float(np.sum(w * res**2) / dof) if dof > 0 else None
    notes = {"law": "D*(L) = D*_inf + c box_term(L), weighted by the statistical errors"}
    if not has_limit:
        notes["D_inf"] = ("no infinite-box limit (cooling state or d = 2): the intercept is "
                          "not an observable and is not reported")
    return BoxSeries(points=points,
                     D_inf=float(d_inf) if has_limit else None,
                     D_inf_err=float(math.sqrt(cov[0, 0])) if has_limit else None,
                     amplitude=float(c), amplitude_err=float(math.sqrt(cov[1, 1])),
                     chi2_per_dof=chi2, notes=notes)


def _box_point(m: BoxMeasurement, D_ref: float, ds: float) -> BoxPoint:
    from granlmp.theory.finite_size import box_difference, box_term_uncertainty, hydro

    sc = m.scene
    L = sc.box_length
    h = hydro(sc.dim, sc.packing_fraction, sc.alpha, D_ref)
    ls = h.L_shear
    if sc.dim == 3:
        val, err = box_term_uncertainty(3, sc.packing_fraction, sc.alpha, D_ref, L,
                                        m.fit_range, ds, rel_D=m.D_err / m.D)
    else:  # d = 2: relative to a box of 10 sigma (only differences are defined)
        val, err = box_difference(h, L, 10.0, m.fit_range, ds), 0.0
    return BoxPoint(n_particles=sc.n_particles, box_length=L,
                    L_over_L_shear=L / ls if math.isfinite(ls) else None, D=m.D, D_err=m.D_err,
                    fit_range=m.fit_range, box_term=float(val), box_term_err=float(err),
                    transverse_ratio_mean=m.transverse_ratio_mean, cpu_s=m.cpu_s)


def run_box_series(scene: Scene, k: int, out_dir: str | Path, engine: str = "edmd",
                   progress: bool = False, max_replicas: int = 64) -> BoxSeries:
    """Run ``scene`` at ``k`` box sizes (:func:`box_sizes`, the Scene's N the largest) and
    fit the box law. Smaller boxes get more replicas, so that N x replicas (and the
    statistical error) stays about that of the Scene, up to ``max_replicas``. Every box is
    analysed over one window, the analysis default of the Scene ([5/omega1*, s_max/3]).
    """
    from granlmp.theory.finite_size import default_window, hydro

    h = hydro(scene.dim, scene.packing_fraction, scene.alpha, 0.1)
    n_max = scene.n_particles
    if math.isfinite(h.L_shear) and scene.box_length >= 0.95 * h.L_shear:
        n_max = int(scene.number_density * (0.95 * h.L_shear) ** scene.dim)
    sizes = box_sizes(scene.dim, scene.packing_fraction, scene.alpha, n_max, k)
    win = default_window(scene)
    budget = n_max * scene.n_replicas
    meas = []
    for n in sizes:
        reps = int(min(max_replicas, max(scene.n_replicas, math.ceil(budget / n))))
        count = scene.tracers.count
        changes: dict[str, Any] = {"n_particles": n, "n_replicas": reps}
        if scene.tracers.kind == "self" and count is not None:
            changes["tracers.count"] = min(count, n)
        sc = scene.replace(**changes)
        meas.append(measure_box(sc, Path(out_dir) / f"box_N{n}", win, engine, progress))
    D_ref = float(np.average([m.D for m in meas], weights=[1 / m.D_err**2 for m in meas]))
    pts = [_box_point(m, D_ref, scene.sample_interval) for m in meas]
    has_limit = scene.dim == 3 and scene.alpha == 1.0
    return fit_box_law(pts, has_limit)


def series_table(series: BoxSeries) -> str:
    """A Markdown table of a series and its fitted law."""
    rows = ["| N | L/sigma | L/L_shear | D* measured | box term (theory) | D* - box term |",
            "|---|---|---|---|---|---|"]
    for p in series.points:
        x = "-" if p.L_over_L_shear is None else f"{p.L_over_L_shear:.2f}"
        rows.append(f"| {p.n_particles} | {p.box_length:.2f} | {x} | {p.D:.5f} ± {p.D_err:.5f}"
                    f" | {p.box_term:+.5f} ± {p.box_term_err:.5f} | {p.D - p.box_term:.5f} |")
    s = series
    rows.append("")
    rows.append(f"fitted amplitude of the box law c = {s.amplitude:.3f} ± {s.amplitude_err:.3f}"
                " (theory: 1)" + ("" if s.chi2_per_dof is None
                                  else f", chi2/dof = {s.chi2_per_dof:.2f}"))
    if s.D_inf is not None:
        rows.append(f"D* without the box (fit) = {s.D_inf:.5f} ± {s.D_inf_err:.5f}")
    else:
        rows.append("D* without the box: none (" + s.notes.get("D_inf", "") + ")")
    return "\n".join(rows)
