"""MSD*(s), C_vv*(s) and D*(s) from engine-neutral trajectories, with error bars.

The analysis follows MDAnalysis' ``AnalysisBase`` habit: construct with the data,
``run()``, read ``.results``. It never looks at which engine produced the data.

* Einstein form (Eq. 3.13): D* = (1/2d) d/ds <|q*(s) - q*(0)|^2>; the slope of the
  origin-averaged MSD*(s) is fitted in its linear regime.
* Green-Kubo form (Eqs. 3.19-3.20): C_vv*(s) = <v*(s).v*(0)>/<v*^2> and
  D*(s) = (phi/2) int_0^s C_vv*(s') ds' with the measured temperature ratio
  phi = 2 <v*^2>/d (Eq. 3.15); D* is the mean of D*(s) over the same window as the
  Einstein fit, so that both forms measure the same thing. (D*(s) keeps rising slowly
  after C_vv* has decayed: correlated collision sequences give C_vv* a small positive
  long-time tail. Reading D*(s) at a fixed early s would miss it.)
* Initial decay rate omega1 (Eq. 4.3): -d ln C_vv*/ds fitted where C_vv* > 1/e.
* Cooling rate zeta* = -d ln T/ds (Eq. 2.25), from ``lnT_cooled``.

Error bars come from independent blocks: whole replicas when there are at least
``MIN_REPLICA_BLOCKS`` of them (the honest choice: tracers of one small box move
together through its long-wavelength modes, strongly so near the shear instability,
so tracer groups of one replica underestimate the error there); otherwise groups of
tracers when there are at least ``n_blocks`` of them; otherwise consecutive time
blocks. Each block gives its own estimate; the quoted error is the
standard error of the block mean scaled by the Student-t factor for a 68.3%
interval, so a one-sigma bar covers the true value 68% of the time.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from granlmp.analysis.correlate import autocorrelation
from granlmp.analysis.curves import block_means, per_tracer, tracer_curves
from granlmp.analysis.estimators import (
    Blocks,
    EinsteinEstimator,
    FitWindow,
    GreenKuboEstimator,
    fit_omega1,
    mean_err,
    t_factor,
)
from granlmp.analysis.results import Results
from granlmp.trajectory import Trajectory

__all__ = ["DiffusionAnalysis", "Results", "t_factor", "MIN_REPLICA_BLOCKS"]

if TYPE_CHECKING:
    from matplotlib.axes import Axes

MIN_REPLICA_BLOCKS = 4


class DiffusionAnalysis:
    """Diffusion of the tracers of one Scene from one or more replicas.

    Parameters
    ----------
    trajectories:
        Trajectories of the same Scene (replicas); any engine.
    fit_range:
        (s_lo, s_hi) window of the linear MSD fit in units of s. Default: from
        ``5/omega1`` (where C_vv* has decayed below 1%) to a third of the longest lag.
    plateau:
        (s_a, s_b) window over which the Green-Kubo D*(s) is averaged; default the
        Einstein fit window.
    n_blocks:
        number of independent blocks for the error bars.

    Example
    -------
    >>> import granlmp
    >>> scene = granlmp.Scene.from_dict({"dim": 3, "n_particles": 500,
    ...                                  "packing_fraction": 0.1, "alpha": 0.9,
    ...                                  "n_replicas": 4})
    >>> analysis = DiffusionAnalysis(granlmp.simulate(scene)).run()   # doctest: +SKIP
    >>> r = analysis.results                                           # doctest: +SKIP
    >>> r.D_einstein, r.D_einstein_err, r.block_kind                   # doctest: +SKIP
    >>> ax = analysis.plot("msd")                                      # doctest: +SKIP
    """

    def __init__(self, trajectories: Trajectory | list[Trajectory],
                 fit_range: tuple[float, float] | None = None,
                 plateau: tuple[float, float] | None = None, n_blocks: int = 8):
        if isinstance(trajectories, Trajectory):
            trajectories = [trajectories]
        if not trajectories:
            raise ValueError("trajectories: need at least one trajectory")
        m = min(tr.n_samples for tr in trajectories)
        if m < 8:
            raise ValueError(f"trajectories: need at least 8 samples, got {m}")
        s0 = trajectories[0].s[:m]
        ds = (s0[-1] - s0[0]) / (m - 1)
        # A time-stepped engine lands within a fraction of a step of the grid; 1% of the
        # sampling interval is far below anything the FFT estimators resolve.
        tol = 0.01 * ds
        if ds <= 0 or np.max(np.abs(s0 - s0[0] - ds * np.arange(m))) > tol:
            raise ValueError("trajectories: samples must lie on a uniform s grid")
        for tr in trajectories[1:]:
            if tr.scene.dim != trajectories[0].scene.dim or np.max(
                    np.abs(tr.s[:m] - s0)) > tol:
                raise ValueError("trajectories: replicas must share dim and the s grid")
        if n_blocks < 2:
            raise ValueError(f"n_blocks: must be >= 2, got {n_blocks}")
        self.trajectories = trajectories
        self.n_frames = m
        self.ds = float(ds)
        self.fit_range = fit_range
        self.plateau = plateau
        self.n_blocks = n_blocks
        self.results = Results()
        self._theory: dict[str, float] | None = None
        #: per-block MSD*(s) and Green-Kubo D*(s), shape (blocks, lags), after run()
        #: (None when not observed): the error budget's fit-window rule reads them
        self.block_msd: np.ndarray | None = None
        self.block_gk: np.ndarray | None = None
        #: the estimators of the last run() (EinsteinEstimator, GreenKuboEstimator)
        self.estimators: list[Any] = []

    # ------------------------------------------------------------------ run
    def run(self) -> DiffusionAnalysis:
        """Compute every curve and scalar the Scene observes into ``self.results``: the
        blocks, then each observed estimator (Einstein for "msd", Green-Kubo with phi and
        omega1 for "vacf") over one fit window, and zeta* for "cooling"."""
        scene = self.trajectories[0].scene
        blocks = self._blocks()
        self.estimators = [cls() for cls in (EinsteinEstimator, GreenKuboEstimator)
                           if cls.observable in scene.observables]
        for e in self.estimators:
            e.prepare(blocks)
        gk = self.estimator("green_kubo")
        # without C_vv*, the theory's omega1 places the fit window
        win = self._window(blocks.s, gk.omega1 if gk else _omega1_theory(scene))
        r = self.results = Results(s=blocks.s)
        for e in self.estimators:
            e.conclude(blocks, win, r)
        ein = self.estimator("einstein")
        self.block_msd = None if ein is None else ein.block_curves
        self.block_gk = None if gk is None else gk.block_curves
        if "cooling" in scene.observables:
            r.zeta_measured, r.zeta_measured_err = self._cooling_rate()
        r.fit_range, r.plateau = [float(win.s_lo), float(win.s_hi)], [float(win.s_a),
                                                                       float(win.s_b)]
        r.n_blocks, r.block_kind, r.diffusive = blocks.n, blocks.kind, bool(win.diffusive)
        r.n_tracers = int(self.trajectories[0].n_tracers * len(self.trajectories))
        r.n_replicas = len(self.trajectories)
        r.observables = list(scene.observables)
        return self

    def estimator(self, name: str) -> Any:
        """The estimator ``name`` ("einstein", "green_kubo") of the last :meth:`run`, or
        None when the Scene did not observe it."""
        return next((e for e in self.estimators if e.name == name), None)

    def _blocks(self) -> Blocks:
        """The independent blocks: whole replicas when there are MIN_REPLICA_BLOCKS, else
        groups of tracers when there are n_blocks of them, else time blocks."""
        scene = self.trajectories[0].scene
        if len(self.trajectories) >= MIN_REPLICA_BLOCKS:
            kind, blocks = "replicas", self._replica_blocks()
        else:
            kind, blocks = self._sample_blocks()
        lags = min(b[3] for b in blocks)
        w = np.array([b[4] for b in blocks], dtype=float)    # tracer-samples per block
        return Blocks(
            kind=kind, s=np.arange(lags) * self.ds, w=w / w.sum(),
            msd=None if blocks[0][0] is None else np.array([b[0][:lags] for b in blocks]),
            acf=None if blocks[0][1] is None else np.array([b[1][:lags] for b in blocks]),
            v2=None if blocks[0][2] is None else np.array([b[2] for b in blocks]),
            dim=scene.dim, ds=self.ds)

    def _sample_blocks(self) -> tuple[str, list[tuple]]:
        """Fewer replicas than MIN_REPLICA_BLOCKS: blocks of tracers or of time, from the
        samples (only what the Scene observes: positions for "msd", velocities for
        "vacf")."""
        m = self.n_frames
        scene = self.trajectories[0].scene
        if not all(tr.has_samples for tr in self.trajectories):
            raise ValueError(
                f"trajectories: {len(self.trajectories)} replicas, fewer than "
                f"{MIN_REPLICA_BLOCKS}, are analysed in blocks of tracers or time, which "
                "needs their samples; these were kept without them")
        q = [tr.reduced_positions()[:m] for tr in self.trajectories] \
            if "msd" in scene.observables else None
        v = [tr.reduced_velocities()[:m] for tr in self.trajectories] \
            if "vacf" in scene.observables else None
        n_tr = self.trajectories[0].n_tracers * len(self.trajectories)
        if n_tr >= self.n_blocks:
            return "tracers", self._tracer_blocks(q, v)
        return "time", self._time_blocks(q, v, self._n_time_blocks(v))

    def _n_time_blocks(self, v: list[np.ndarray] | None) -> int:
        """Few tracers: as many time blocks as keep each >= 30/omega1 long (the MSD fit
        needs lags from 5/omega1 to a third of the block), at least 2."""
        if v is not None:
            acf = np.concatenate([autocorrelation(x) for x in v], axis=1).mean(1)
            w0 = fit_omega1(np.arange(self.n_frames) * self.ds, acf / acf[0])
        else:
            w0 = _omega1_theory(self.trajectories[0].scene)
        nb = self.n_blocks
        if math.isfinite(w0) and w0 > 0:
            nb = int(min(self.n_blocks, max(2, (self.n_frames * self.ds * w0) // 30)))
        return nb

    def _window(self, s: np.ndarray, omega1: float) -> FitWindow:
        """The fit window (and plateau) with their lag masks, validated."""
        s_lo, s_hi, diffusive = self._fit_window(s, omega1)
        s_a, s_b = self.plateau if self.plateau is not None else (s_lo, s_hi)
        pl = (s >= s_a) & (s <= s_b)
        if pl.sum() < 1:
            raise ValueError(f"plateau: the window [{s_a:.3g}, {s_b:.3g}] holds no lag")
        mask = (s >= s_lo) & (s <= s_hi)
        if mask.sum() < 3:
            raise ValueError(
                f"fit_range: the window [{s_lo:.3g}, {s_hi:.3g}] holds fewer than 3 lags; "
                "run longer (s_max) or sample more often (sample_interval)")
        return FitWindow(s_lo, s_hi, diffusive, s_a, s_b, mask, pl)

    # ---------------------------------------------------------------- plot
    def theory(self) -> dict[str, float]:
        """:func:`granlmp.theory.theory_table` of the trajectories' Scene (computed once)."""
        if self._theory is None:
            from granlmp.theory import theory_table

            sc = self.trajectories[0].scene
            self._theory = theory_table(sc.dim, sc.packing_fraction, sc.alpha, sc.alpha0,
                                        sc.mass_ratio, sc.size_ratio)
        return self._theory

    def plot(self, kind: str = "msd", ax: Axes | None = None, theory: bool = True,
             label: str | None = None) -> Axes:
        """Draw one measured curve with its one-sigma band, and the theory beside it.

        ``kind``: ``"msd"`` (MSD*(s)), ``"cvv"`` (C_vv*(s), log scale) or ``"D_s"``
        (Green-Kubo D*(s), Eq. 3.20). With ``theory`` the first-cumulant curves of
        Eqs. 4.2-4.4 are drawn dashed, and for ``"D_s"`` the second-Sonine and
        Enskog-Lorentz D* as horizontal lines. Draws on ``ax`` (default: a new figure)
        and returns it. Call :meth:`run` first.

        Example
        -------
        >>> analysis = DiffusionAnalysis(trajectories).run()    # doctest: +SKIP
        >>> ax = analysis.plot("D_s")                            # doctest: +SKIP
        >>> ax.figure.savefig("D_s.png")                         # doctest: +SKIP
        """
        from granlmp.analysis import plotting

        plotting.spec(kind)
        r = self.results
        if r.s.size == 0:
            raise RuntimeError("plot: call run() first")
        ax = plotting.new_axes() if ax is None else ax
        plotting.plot_measured(ax, r, kind, label=label or self.trajectories[0].engine)
        s_max = float(r.s[-1])
        th = self.theory() if theory else None
        if th is not None:
            plotting.plot_theory(ax, kind, th, self.trajectories[0].scene.dim, s_max)
        omega1 = r.omega1_fit if th is None else th["omega1"]
        plotting.decorate(ax, kind, s_max, omega1)
        return ax

    # -------------------------------------------------------------- blocks
    # Each block is (MSD, <v*(s).v*(0)>, <v*^2>, lags, tracer-samples); the MSD entry is
    # None without positions, the velocity entries None without velocities
    # (granlmp.analysis.curves.block_means).
    def _tracer_blocks(self, q: list[np.ndarray] | None,
                       v: list[np.ndarray] | None) -> list[tuple]:
        ms, ac, v2 = per_tracer(q, v)  # (M, n) per tracer
        n = (ms if ms is not None else ac).shape[1]
        return [block_means(ms, ac, v2, g, self.n_frames)
                for g in np.array_split(np.arange(n), self.n_blocks)]

    def _replica_blocks(self) -> list[tuple]:
        """One block per replica, from its tracer curves (computed from its samples, or
        kept instead of them), cut to the common lag count."""
        blocks = []
        for tr in self.trajectories:  # a replica kept as curves cannot be cut (ValueError)
            c = tracer_curves(tr, self.n_frames)
            blocks.append((c.msd, c.acf, c.v2, self.n_frames, self.n_frames * c.n_tracers))
        return blocks

    def _time_blocks(self, q: list[np.ndarray] | None, v: list[np.ndarray] | None,
                     n_blocks: int) -> list[tuple]:
        length = self.n_frames // n_blocks
        if length < 8:
            raise ValueError(
                f"n_blocks: {n_blocks} time blocks of {length} samples are too short; "
                "use more tracers, replicas or samples")
        return [block_means(*per_tracer(q, v, slice(k * length, (k + 1) * length)),
                            slice(None), length)
                for k in range(n_blocks)]

    # -------------------------------------------------------------- windows
    def _fit_window(self, s: np.ndarray, omega1: float) -> tuple[float, float, bool]:
        """(s_lo, s_hi, whether the window is in the diffusive regime)."""
        if self.fit_range is not None:
            return (*self.fit_range, True)
        s_lo = 5.0 / omega1 if math.isfinite(omega1) and omega1 > 0 else s[-1] / 10
        s_hi = s[-1] / 3.0
        diffusive = s_lo <= 0.7 * s_hi
        if not diffusive:
            # Too short a run for the ideal window: fall back to the upper part of what
            # there is (the MSD is linear up to a term 2dD exp(-omega1 s)/omega1), and
            # say so in the results: D* is then biased low.
            s_lo = 0.5 * s_hi
        return float(s_lo), float(s_hi), diffusive

    def _cooling_rate(self) -> tuple[float, float]:
        """zeta* = -d ln T/ds (Eq. 2.25), one fit per replica or per time block."""
        fits = []
        trs = self.trajectories
        if len(trs) >= 2:
            for tr in trs:
                fits.append(-np.polyfit(tr.s, tr.lnT_cooled, 1)[0])
        else:
            tr = trs[0]
            # blocks of at least two samples, however many were asked for
            parts = np.array_split(np.arange(tr.n_samples),
                                   max(1, min(self.n_blocks, tr.n_samples // 2)))
            for p in parts:
                if len(p) >= 2:
                    fits.append(-np.polyfit(tr.s[p], tr.lnT_cooled[p], 1)[0])
        fits = np.array(fits)
        return mean_err(fits) if len(fits) >= 2 else (float(fits[0]), math.nan)


def _omega1_theory(scene: Any) -> float:
    """omega1* of Eq. (4.6) for the Scene: places the fit window when C_vv* is not observed."""
    from granlmp.theory import omega1_star

    return float(omega1_star(scene.dim, scene.packing_fraction, scene.alpha, scene.alpha0,
                             scene.mass_ratio, scene.size_ratio))
