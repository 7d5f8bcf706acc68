"""The dilute limit of impurity diffusion: event-driven measurements against the theory.

As the packing fraction eta -> 0 the ring corrections vanish and the Enskog-Lorentz
equation (DBL Eq. 4.22) solved to convergence with the HCS distributions of both species
(``theory_table``'s ``D_enskog``, ``phi_cumulant``, ``omega1_cumulant``) is the exact
answer. For each grid point (m0/m, sigma0/sigma, alpha, alpha0) the script runs the
event-driven engine at two or three packings, measures

* phi = 2 <v0*^2>/d (Eq. 3.15), and its drift d ln phi/ds, so zeta0* = zeta* - d ln phi/ds
  (an impurity in the HCS cools with the fluid: the drift must vanish);
* omega1* = -d ln C_vv*/ds at s = 0 (quadratic fit of ln C_vv* over s < 0.3/omega1);
* D0* (Einstein, Eq. 3.13, window [6, 18]/omega1), and zeta* of the fluid,

extrapolates measured/theory linearly in eta to eta = 0 and prints it beside every theory:
Eq. 3.18, the cumulant-corrected phi (first Sonine HCS of the impurity) and its second
Sonine order; Eq. 4.6 and its cumulant form; the first Sonine
D* (Eq. 4.7), the second Sonine without and with the cumulants, and the converged D0*.

Units: a Scene's box holds the impurities' volume too, so its fluid is at
eta_f = eta/(1 + x0 S^d) (x0 = impurities per fluid particle) while s and l use eta.
Every rate is multiplied and D* divided by (1 + x0 S^d) to put it in the fluid's own
units, and the theory is evaluated at eta_f: an exact change of units. What is left of
the finite concentration is estimated (:func:`concentration_effect`: energy exchange with
the impurities, and the fraction of the impurity's collisions that are with impurities)
and kept below 3e-3 by the counts; one part of it is larger and is put into the
reference instead: a heavy impurity's collisions with the other impurities raise its
omega1* and lower its D0* by up to 1.2% (:func:`impurity_collisions`, measured by
``study_impurity_concentration.py``).

    python benchmarks/study_impurity_dilute.py [--points 3d-m2-s1-a0.9 ...] [--all]
        [--packings 0.005 0.02] [--packings-2d 0.005 0.01] [--replicas 64]
        [--n-fluid 4000] [--out runs/impurity] [--figure docs/impurity-dilute.png] [--json]

Rows are cached in --out (one JSON file per point, packing, N and replica count; the
cached row with the most replicas is reused whatever its N); a second call re-prints.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import time
import warnings
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from granlmp.analysis import DiffusionAnalysis
from granlmp.analysis.correlate import autocorrelation
from granlmp.analysis.estimators import fit_omega1
from granlmp.edmd import run
from granlmp.scene import Scene
from granlmp.theory import (
    breakdown,
    impurity_hcs,
    instability_lengths,
    ordering_parameter,
    sphere_volume,
    theory_table,
)
from granlmp.theory.mixture import cooling_shift, tracer_D
from granlmp.theory.tracer_limit import mixture_impurity


@dataclass(frozen=True)
class Point:
    """One impurity of the grid."""

    dim: int
    mass_ratio: float
    size_ratio: float
    alpha: float
    alpha0: float

    @property
    def name(self) -> str:
        a0 = "" if self.alpha0 == self.alpha else f"-b{self.alpha0:g}"
        return f"{self.dim}d-m{self.mass_ratio:g}-s{self.size_ratio:g}-a{self.alpha:g}{a0}"

    def args(self, eta: float) -> tuple[int, float, float, float, float, float]:
        return (self.dim, eta, self.alpha, self.alpha0, self.mass_ratio, self.size_ratio)


GRID = ([Point(3, m, s, a, a) for a in (0.9, 0.7) for m in (0.2, 0.5, 2.0, 5.0)
         for s in (0.5, 1.0, 2.0)]
        + [Point(3, 2.0, 1.0, 0.9, 0.7), Point(3, 0.5, 2.0, 0.7, 0.9)]
        + [Point(2, 0.5, 1.0, 0.9, 0.9), Point(2, 2.0, 1.0, 0.9, 0.9),
           Point(2, 5.0, 2.0, 0.7, 0.7), Point(2, 0.2, 0.5, 0.7, 0.7)])
#: the subset run by default (a few CPU minutes each on a 2-core machine)
DEFAULT = ("3d-m2-s1-a0.9", "3d-m0.5-s1-a0.9", "3d-m5-s2-a0.9", "3d-m0.2-s0.5-a0.7",
           "3d-m5-s1-a0.7", "3d-m2-s1-a0.9-b0.7", "2d-m2-s1-a0.9")
#: largest estimated effect of the finite impurity concentration left after the change of
#: units (energy exchange, granlmp.theory.mixture; impurity-impurity collisions)
MAX_CONCENTRATION = 3e-3
#: largest box side in units of the HCS shear-instability length
BOX_FRACTION = 0.4


@dataclass(frozen=True)
class Row:
    """One point at one packing: measured values in the fluid's own units (mean, error)."""

    point: str
    eta: float
    eta_fluid: float
    n_fluid: int
    count: int
    replicas: int
    s_max: float
    phi: tuple[float, float]
    dlnphi_ds: tuple[float, float]
    omega1: tuple[float, float]
    D: tuple[float, float]
    D_gk: tuple[float, float]
    zeta: tuple[float, float]
    exchange_estimate: float
    cpu_s: float


def load_row(path: Path) -> Row:
    """A cached row (JSON lists back to (mean, error) tuples)."""
    d = json.loads(path.read_text())
    return Row(**{k: tuple(v) if isinstance(v, list) else v for k, v in d.items()})


def _mean_err(x: np.ndarray) -> tuple[float, float]:
    x = np.asarray(x, dtype=float)
    return float(x.mean()), float(x.std(ddof=1) / math.sqrt(len(x)))


def concentration_effect(p: Point, eta: float, n_fluid: int, count: int) -> float:
    """Estimated relative effect of ``count`` impurities on the measured phi and D0* after
    the change of units: the larger of the changes of phi (Eq. 3.18) and D* (Eq. 4.7)
    when the bath's cooling rate carries the exchange shift (granlmp.theory.mixture), and
    the fraction of the impurity's collisions that are with other impurities."""
    from granlmp.theory.hcs import _phi_root, h, nu_star, zeta_star

    est = cooling_shift(p.dim, eta, p.alpha, n_fluid, count, p.mass_ratio, p.size_ratio,
                        p.alpha0)
    z = zeta_star(p.dim, eta, p.alpha)
    nu = nu_star(p.dim, eta, p.alpha0, p.mass_ratio, p.size_ratio)
    hh = h(p.alpha0, p.mass_ratio)
    phi0, phi1 = (_phi_root(hh, zz / (2 * nu)) for zz in (z, z * (1 + est.shift_exchange)))
    d0 = tracer_D(p.dim, eta, p.alpha0, p.mass_ratio, p.size_ratio, z)
    d1 = tracer_D(p.dim, eta, p.alpha0, p.mass_ratio, p.size_ratio,
                  z * (1 + est.shift_exchange))
    # impurity-impurity against impurity-fluid collision rates (Maxwellian, nominal density)
    x0, S = count / n_fluid, p.size_ratio
    f00 = x0 * S ** (p.dim - 1) * math.sqrt(2.0) / (
        (0.5 * (1 + S)) ** (p.dim - 1) * math.sqrt(1.0 + p.mass_ratio))
    return max(abs(phi1 / phi0 - 1), abs(d1 / d0 - 1), f00)


def impurity_count(p: Point, eta: float, n_fluid: int) -> tuple[int, float]:
    """The largest count (at most n_fluid/50) whose estimated concentration effect
    (:func:`concentration_effect`) stays below MAX_CONCENTRATION, and that estimate."""
    best = (1, concentration_effect(p, eta, n_fluid, 1))
    for count in range(2, max(1, n_fluid // 50) + 1):
        eff = concentration_effect(p, eta, n_fluid, count)
        if eff > MAX_CONCENTRATION:
            break
        best = (count, eff)
    return best


def omega1_initial(s: np.ndarray, cvv: np.ndarray, omega1_guess: float) -> float:
    """-d ln C/ds at s = 0 (:func:`granlmp.analysis.estimators.fit_omega1`: ln C = -omega1 s
    + b s^2 through the origin) over s <= 0.3/omega1, where C is still above 1/e."""
    n = int(np.searchsorted(s, 0.3 / omega1_guess, side="right"))
    return fit_omega1(s[:n], cvv[:n])


def measure(p: Point, eta: float, n_fluid: int, replicas: int, seed: int = 7,
            count: int | None = None, s_max: float | None = None) -> Row:
    """Run ``replicas`` event-driven replicas of the point at packing ``eta``; ``count``
    impurities (default :func:`impurity_count`) up to ``s_max`` (default twice the end
    of the D0* window)."""
    if count is None:
        count, exch = impurity_count(p, eta, n_fluid)
    else:
        exch = concentration_effect(p, eta, n_fluid, count)
    dil = 1.0 + count / n_fluid * p.size_ratio ** p.dim
    eta_f = eta / dil
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        om = theory_table(*p.args(eta_f))["omega1"] / dil   # per unit s of the Scene
    s_lo, s_hi = 6.0 / om, 18.0 / om
    s_max = 2.0 * s_hi if s_max is None else s_max
    ds = 0.04 / om
    sc = Scene.from_dict({
        "dim": p.dim, "n_particles": n_fluid, "packing_fraction": eta, "alpha": p.alpha,
        "s_equilibrate": 8.0 / om + 2.0, "s_max": s_max, "sample_interval": ds,
        "n_replicas": replicas, "seed": seed, "observables": ["msd", "vacf", "cooling"],
        "tracers": {"kind": "impurity", "count": count, "mass_ratio": p.mass_ratio,
                    "size_ratio": p.size_ratio, "alpha0": p.alpha0}}, warn=False)
    t0 = time.process_time()
    trs = [run(sc, replica=k) for k in range(replicas)]
    cpu = time.process_time() - t0
    # a run too short for the D0* window (omega1 and phi alone) fits zeta* over its end
    window = (s_lo, s_hi) if s_max >= s_hi else (0.3 * s_max, 0.9 * s_max)
    r = DiffusionAnalysis(trs, fit_range=window, plateau=window).run().results
    phis, drifts, oms = [], [], []
    for tr in trs:
        v = tr.reduced_velocities()
        phi_s = 2.0 * (v**2).sum(-1).mean(1) / p.dim
        phis.append(phi_s.mean())
        drifts.append(np.polyfit(tr.s, np.log(phi_s), 1)[0])
        acf = autocorrelation(v).mean(1)
        oms.append(omega1_initial(tr.s - tr.s[0], acf / acf[0], om))
    D = (r.D_einstein / dil, r.D_einstein_err / dil)
    Dg = (r.D_green_kubo / dil, r.D_green_kubo_err / dil)
    if s_max < s_hi:
        D = Dg = (math.nan, math.nan)
    zeta = (r.zeta_measured * dil, r.zeta_measured_err * dil)
    dr = _mean_err(np.array(drifts) * dil)
    omv = _mean_err(np.array(oms) * dil)
    return Row(point=p.name, eta=eta, eta_fluid=eta_f, n_fluid=n_fluid, count=count,
               replicas=replicas, s_max=s_max, phi=_mean_err(np.array(phis)),
               dlnphi_ds=dr, omega1=omv, D=D, D_gk=Dg, zeta=zeta,
               exchange_estimate=exch, cpu_s=cpu)


@functools.cache
def theory(p: Point, eta: float) -> dict[str, float]:
    """The theory columns at packing eta (the fluid's own)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        t = theory_table(*p.args(eta))
    return {"phi_318": t["phi"], "phi_cum": t["phi_cumulant"],
            "phi_cum3": impurity_hcs(*p.args(eta), order=3).phi, "omega1_46": t["omega1"],
            "omega1_cum": t["omega1_cumulant"], "D_1": t["D"], "D_2": t["D_sonine2"],
            "D_2a2": t["D_sonine2_a2"], "D_maxwell": t["D_enskog_maxwell"],
            "D_conv": t["D_enskog"], "zeta_a2": t["zeta_a2"]}


#: measured quantity -> the exact dilute-limit reference it is extrapolated against
REFERENCE = {"phi": "phi_cum", "omega1": "omega1_cum", "D": "D_conv", "zeta": "zeta_a2"}


#: uncertainty of the impurity-impurity term of omega1* as a fraction of itself: the
#: measured response of a heavy impurity's omega1* to five times the impurities is
#: 0.87 +- 0.11 of the Maxwellian mixture's (study_impurity_concentration.py)
IMPURITY_TERM_FRACTION = 0.25


@functools.cache  # every printed ratio asks for it twice (reference and its uncertainty)
def impurity_collisions(p: Point, r: Row) -> float:
    """omega1* of a tagged impurity with the row's other impurities as collision partners
    over omega1* without them (Maxwellian mixture HCS, omega1* = nu_eff* - zeta_f*/2,
    granlmp.theory.tracer_limit.mixture_impurity): for a heavy impurity a collision with
    another impurity decorrelates its velocity about (1 + m0/m)/2 times more than one
    with a fluid particle (+1.2% for 20 impurities of m0/m = 5 among 4000). D0* =
    phi/(2 omega1*) moves by its inverse."""
    m = mixture_impurity(p.dim, r.eta, p.alpha, r.n_fluid, r.count, p.mass_ratio,
                         p.size_ratio, p.alpha0)
    return m.omega1 / m.omega1_fluid_only


def reference(p: Point, r: Row, q: str) -> float:
    """The exact dilute-limit value of quantity ``q`` for row ``r``, with what the row's
    other impurities add: the fluid's cooling rate carries the energy it exchanges with
    them (the binary-mixture estimate, granlmp.theory.mixture: up to +0.7% for m0/m = 5,
    sigma0/sigma = 2), and omega1* and D0* their collisions (:func:`impurity_collisions`)."""
    value = theory(p, r.eta_fluid)[REFERENCE[q]]
    if q == "zeta":
        value *= 1.0 + cooling_shift(p.dim, r.eta, p.alpha, r.n_fluid, r.count,
                                     p.mass_ratio, p.size_ratio, p.alpha0).shift_exchange
    elif q == "omega1":
        value *= impurity_collisions(p, r)
    elif q == "D":
        value /= impurity_collisions(p, r)
    return value


def reference_uncertainty(p: Point, r: Row, q: str) -> float:
    """Relative one-sigma uncertainty of :func:`reference` from the impurity term."""
    if q not in ("omega1", "D"):
        return 0.0
    return IMPURITY_TERM_FRACTION * abs(impurity_collisions(p, r) - 1.0)


def over_reference(p: Point, r: Row, q: str, field: str | None = None
                   ) -> tuple[float, float]:
    """Row ``r``'s measured ``field`` (default ``q``) over the reference of ``q`` and its
    error, the reference's own uncertainty included."""
    value, err = getattr(r, field or q)
    ref = reference(p, r, q)
    y = value / ref
    return y, math.hypot(err / ref, reference_uncertainty(p, r, q) * y)


#: a point's own density slope is used where it departs from its group's pooled slope by
#: more than this many standard errors (of the difference); with 25 points and three
#: quantities a 2-sigma rule would pick several fluctuations
SLOPE_DEPARTS = 3.0


def departs(slope: float, err: float, pooled: tuple[float, ...]) -> bool:
    """Whether a point's own density slope departs from its group's pooled one (mean,
    error) by more than SLOPE_DEPARTS standard errors of the difference."""
    return abs(slope - pooled[0]) > SLOPE_DEPARTS * math.hypot(err, pooled[1])


def extrapolate(rows: list[Row], p: Point,
                pooled: dict[str, tuple[float, float]] | None = None
                ) -> dict[str, tuple[float, float]]:
    """measured/reference at eta -> 0, linear in eta (the ring corrections are of first
    order in the density): the point's rows shifted to eta = 0 by the ``pooled`` slope of
    its dimension and alpha (:func:`pooled_slopes`; its error included), or the weighted
    straight line through its own packings where its slope departs from the pooled one
    (SLOPE_DEPARTS) or there is none; one packing and no pooled slope give the row's own
    value. The drift d ln phi/ds is averaged over packings."""
    out: dict[str, tuple[float, float]] = {}
    for q in REFERENCE:
        x = np.array([r.eta_fluid for r in rows])
        y, e = np.array([over_reference(p, r, q) for r in rows]).T
        w = 1.0 / e**2
        if len(rows) >= 2:
            A = np.column_stack([np.ones_like(x), x]) * np.sqrt(w)[:, None]
            cov = np.linalg.inv(A.T @ A)
            b = cov @ A.T @ (y * np.sqrt(w))
            if not pooled or q not in pooled \
                    or departs(float(b[1]), math.sqrt(cov[1, 1]), pooled[q]):
                out[q] = (float(b[0]), float(math.sqrt(cov[0, 0])))
                continue
        if pooled and q in pooled:
            slope, slope_err = pooled[q]
            xm = float((w * x).sum() / w.sum())
            a = float((w * (y - slope * x)).sum() / w.sum())
            out[q] = (a, math.hypot(1.0 / math.sqrt(w.sum()), xm * slope_err))
        else:
            out[q] = (float(y[0]), float(e[0]))
    d = np.array([r.dlnphi_ds for r in rows])
    w = 1.0 / d[:, 1] ** 2
    out["dlnphi_ds"] = (float((w * d[:, 0]).sum() / w.sum()), float(1 / math.sqrt(w.sum())))
    return out


def _cache(out: Path, p: Point, eta: float, n: int, replicas: int) -> Path:
    return out / f"{p.name}-eta{eta:g}-n{n}-r{replicas}.json"


def fluid_count(p: Point, eta: float, n_fluid: int) -> int:
    """``n_fluid``, or fewer where the box would exceed BOX_FRACTION of the HCS shear
    length (granlmp.theory.instability_lengths): in 2D a dilute box of 4000 disks is
    beyond it (L/L_shear = 1.2 at packing 0.02)."""
    shear = instability_lengths(p.dim, eta, p.alpha)["shear"]
    return int(min(n_fluid, eta * (BOX_FRACTION * shear) ** p.dim / sphere_volume(p.dim)))


def rows_for(p: Point, packings: list[float], n_fluid: int, replicas: int,
             out: Path) -> list[Row]:
    rows = []
    for eta in packings:
        n = fluid_count(p, eta, n_fluid)
        path = _cache(out, p, eta, n, replicas)
        # a cached row of another box size or replica count is reused, the one with the
        # most replicas (the table prints N, L/L_shear and the replicas)
        found = sorted(out.glob(f"{p.name}-eta{eta:g}-n*-r*.json"),
                       key=lambda f: int(f.stem.rsplit("-r", 1)[1]))
        path = found[-1] if found else path
        if path.exists():
            rows.append(load_row(path))
            continue
        row = measure(p, eta, n, replicas)
        out.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(asdict(row)))
        rows.append(row)
    return rows


def summary(p: Point, rows: list[Row],
            pooled: dict[str, tuple[float, float]] | None = None) -> dict[str, Any]:
    """Extrapolated ratios measured/theory for every theory column at eta -> 0
    (:func:`extrapolate`)."""
    ex = extrapolate(rows, p, pooled)
    th = theory(p, 1e-9)   # the dilute limit of each theory column
    res: dict[str, Any] = {"point": p.name, "breakdown": breakdown(*p.args(1e-9)),
                           "cpu_s": sum(r.cpu_s for r in rows),
                           "packings": [r.eta for r in rows], "drift": ex["dlnphi_ds"],
                           "zeta_over_theory": ex["zeta"]}
    for q, cols in (("phi", ("phi_318", "phi_cum", "phi_cum3")),
                    ("omega1", ("omega1_46", "omega1_cum")),
                    ("D", ("D_1", "D_2", "D_2a2", "D_maxwell", "D_conv"))):
        ratio, err = ex[q]
        ref = th[REFERENCE[q]]
        res[q] = {c: (ratio * ref / th[c], err * ref / th[c]) for c in cols}
    return res


def density_slopes(measured: list[tuple[Point, list[Row]]], q: str
                   ) -> list[tuple[str, float, float]]:
    """(point, slope, its error) of measured/reference of ``q`` per unit packing between
    the lowest and the highest packing of each point measured at two or more."""
    out = []
    for p, rows in measured:
        if len(rows) < 2:
            continue
        lo, hi = min(rows, key=lambda r: r.eta), max(rows, key=lambda r: r.eta)
        (y0, e0), (y1, e1) = over_reference(p, lo, q), over_reference(p, hi, q)
        dx = hi.eta_fluid - lo.eta_fluid
        out.append((p.name, (y1 - y0) / dx, math.hypot(e0, e1) / dx))
    return out


def group(p: Point) -> str:
    """The points that share a pooled density slope: one dimension and fluid alpha."""
    return f"{p.dim}d-a{p.alpha:g}"


def pooled_slopes(measured: list[tuple[Point, list[Row]]]
                  ) -> dict[str, dict[str, tuple[float, float, float, int]]]:
    """group -> quantity -> (weighted mean slope, its error, chi^2 per degree of freedom
    of one common slope, points) over the points measured at two or more packings; the
    error is scaled by sqrt(chi^2/dof) where that exceeds 1 (the slopes scatter beyond
    their errors: the density dependence differs between the points)."""
    by = {p.name: p for p, _ in measured}
    out: dict[str, dict[str, tuple[float, float, float, int]]] = {}
    for q in ("phi", "omega1", "D"):
        groups: dict[str, list[tuple[float, float]]] = {}
        for name, b, e in density_slopes(measured, q):
            groups.setdefault(group(by[name]), []).append((b, e))
        for g, v in groups.items():
            b, e = np.array(v).T
            w = 1.0 / e**2
            mean = float((w * b).sum() / w.sum())
            chi2 = float((w * (b - mean) ** 2).sum() / max(1, len(b) - 1))
            # where one slope does not fit all (chi^2/dof > 1) the scatter sets its error
            err = math.sqrt(max(1.0, chi2) / w.sum())
            out.setdefault(g, {})[q] = (mean, err, chi2, len(b))
    return out


def print_density(measured: list[tuple[Point, list[Row]]],
                  pooled: dict[str, dict[str, tuple[float, float, float, int]]]) -> None:
    """The density dependence: per point, and ``pooled`` (:func:`pooled_slopes`: weighted
    mean, with chi^2 per degree of freedom of one common slope) over the points of each
    dimension and alpha."""
    print("| quantity | point | d(measured/reference)/d eta |")
    print("|---|---|---|")
    by = {p.name: p for p, _ in measured}
    for q in ("phi", "omega1", "D"):
        for name, b, e in density_slopes(measured, q):
            own = departs(b, e, pooled[group(by[name])][q])
            print(f"| {q} | {name} | {b:+.3f} ± {e:.3f}{' (own slope)' if own else ''} |")
        for g in sorted(pooled):
            if q in pooled[g]:
                b, e, chi2, n = pooled[g][q]
                print(f"| {q} | pooled {g} ({n} points, chi2/dof {chi2:.2f}) "
                      f"| {b:+.3f} ± {e:.3f} |")


def _fmt(v: tuple[float, float]) -> str:
    return f"{v[0]:.4f} ± {v[1]:.4f}"


def print_table(results: list[dict[str, Any]]) -> None:
    cols = [("phi", "phi_318"), ("phi", "phi_cum"), ("phi", "phi_cum3"), ("omega1", "omega1_46"),
            ("omega1", "omega1_cum"), ("D", "D_1"), ("D", "D_2"), ("D", "D_2a2"),
            ("D", "D_conv")]
    head = ["point", "d ln phi/ds", "zeta/zeta_a2"] + [f"{q}/{c}" for q, c in cols] \
        + ["CPU s"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for res in results:
        cells = [res["point"], _fmt(res["drift"]), _fmt(res["zeta_over_theory"])]
        cells += [_fmt(res[q][c]) for q, c in cols] + [f"{res['cpu_s']:.0f}"]
        print("| " + " | ".join(cells) + " |")


def print_rows(p: Point, rows: list[Row]) -> None:
    """One line per packing: measured/reference at that packing (the fluid's own)."""
    for r in rows:
        box = (r.n_fluid * sphere_volume(p.dim) / r.eta_fluid) ** (1 / p.dim)
        ratio = box / instability_lengths(p.dim, r.eta, p.alpha)["shear"]
        cells = [p.name, f"{r.eta:g}", f"{r.n_fluid}", f"{r.count}", f"{ratio:.2f}",
                 f"{r.replicas}"]
        cells += [_fmt(over_reference(p, r, q)) for q in ("phi", "omega1", "D", "zeta")]
        cells += [_fmt(over_reference(p, r, "D", "D_gk")), f"{r.cpu_s:.0f}"]
        print("| " + " | ".join(cells) + " |")


def figure(results: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(14, 3.8 + 0.04 * len(results)))
    x = np.arange(len(results))
    panels = ((axes[0], "phi", (("phi_318", "Eq. 3.18", "o"), ("phi_cum", "cumulant", "s"))),
              (axes[1], "omega1", (("omega1_46", "Eq. 4.6", "o"),
                                   ("omega1_cum", "cumulant", "s"))),
              (axes[2], "D", (("D_1", "first Sonine", "o"), ("D_2", "second Sonine", "^"),
                              ("D_2a2", "second Sonine + a2", "v"),
                              ("D_conv", "converged (a2)", "s"))))
    for ax, q, cols in panels:
        for k, (c, label, mk) in enumerate(cols):
            y = np.array([r[q][c] for r in results])
            ax.errorbar(x + 0.1 * (k - len(cols) / 2), y[:, 0], y[:, 1], fmt=mk,
                        label=f"measured / {label}", ms=4, capsize=2)
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set_xticks(x, [r["point"] for r in results], rotation=90, fontsize=6)
        ax.set_ylabel(f"{q} measured / theory (eta -> 0)")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--points", nargs="*", default=list(DEFAULT))
    ap.add_argument("--all", action="store_true", help="the full grid")
    ap.add_argument("--packings", nargs="*", type=float, default=[0.005, 0.02],
                    help="3D packings")
    ap.add_argument("--packings-2d", nargs="*", type=float, default=[0.005, 0.01],
                    help="2D packings (the box rule leaves about 3 impurities at 0.01)")
    ap.add_argument("--replicas", type=int, default=64)
    ap.add_argument("--n-fluid", type=int, default=4000)
    ap.add_argument("--out", type=Path, default=Path("runs/impurity"))
    ap.add_argument("--figure", type=Path, default=None)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    by_name = {p.name: p for p in GRID}
    names = [p.name for p in GRID] if a.all else a.points
    unknown = [n for n in names if n not in by_name]
    if unknown:
        raise SystemExit(f"--points: unknown {unknown}; choose from {sorted(by_name)}")
    results, measured = [], []
    for name in names:
        p = by_name[name]
        packings = a.packings if p.dim == 3 else a.packings_2d
        if ordering_parameter(*p.args(packings[0])) >= 1.0:
            # beyond the high-mass transition: omega1* ~ 0.1, windows of hundreds of s
            results.append({"point": name, "breakdown": breakdown(*p.args(1e-9))})
            continue
        measured.append((p, rows_for(p, packings, a.n_fluid, a.replicas, a.out)))
    pooled = pooled_slopes(measured)
    for p, rows in measured:
        slopes = {q: v[:2] for q, v in pooled.get(group(p), {}).items()}
        results.append(summary(p, rows, slopes))
    done = [r for r in results if "D" in r]
    if a.json:
        print(json.dumps(results, indent=1))
    else:
        print("| point | packing | N | impurities | L/L_shear | replicas | phi/phi_cum "
              "| omega1/omega1_cum | D/D_conv | zeta/zeta_a2 | D_GK/D_conv | CPU s |")
        print("|" + "---|" * 12)
        for p, rows in measured:
            print_rows(p, rows)
        print()
        print_table(done)
        if any(len(rows) > 1 for _, rows in measured):
            print()
            print_density(measured, pooled)
        for r in results:
            if "D" not in r:
                print(f"{r['point']}: not run, {r['breakdown']}")
            elif r["breakdown"]:
                print(f"{r['point']}: {r['breakdown']}")
    if a.figure is not None and done:
        figure(done, a.figure)


if __name__ == "__main__":
    main()
