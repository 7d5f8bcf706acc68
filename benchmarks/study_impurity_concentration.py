"""How a tagged impurity's omega1* and phi move with the number of impurities in the box.

A dilute-limit point of ``study_impurity_dilute.py`` holds several impurities per box to
gather statistics. The tagged impurity then also collides with the other impurities, and
for a heavy impurity such a collision decorrelates its velocity about (1 + m0/m)/2 times
more than one with a fluid particle: with 20 impurities of m0/m = 5 among 4000 fluid
particles the Maxwellian binary-mixture estimate
(:func:`granlmp.theory.tracer_limit.mixture_impurity`, omega1* = nu_eff* - zeta_f*/2)
raises omega1* by about 1.1%, while the fraction of the impurity's collisions that are
with impurities is 0.3%. This script measures omega1* and phi of one point at two
impurity counts (short runs: the initial decay of C_vv* and phi need no diffusive window)
and prints the measured ratio beside the estimate's.

    python benchmarks/study_impurity_concentration.py [--point 3d-m5-s1-a0.9]
        [--counts 20 100] [--replicas 256] [--eta 0.005] [--n-fluid 4000] [--s-max 15]
        [--out runs/impurity-concentration] [--grid-row ROW.json]

``--grid-row``: a row of ``study_impurity_dilute.py`` of the same point at the first
count (a long run); its omega1* is averaged with the short run's (inverse variances).

Rows are cached in --out, one JSON file per count and replica number.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import asdict
from pathlib import Path

from study_impurity_dilute import GRID, Point, Row, load_row, measure

from granlmp.theory.tracer_limit import mixture_impurity


def predicted(p: Point, eta: float, n_fluid: int, count: int) -> tuple[float, float]:
    """(omega1*, phi) of a tagged impurity among ``count`` (Maxwellian mixture HCS), in
    the Scene's units."""
    m = mixture_impurity(p.dim, eta, p.alpha, n_fluid, count, p.mass_ratio, p.size_ratio,
                         p.alpha0)
    return m.omega1, m.phi


def row(p: Point, eta: float, n_fluid: int, count: int, replicas: int, s_max: float,
        out: Path) -> Row:
    path = out / f"{p.name}-eta{eta:g}-n{n_fluid}-c{count}-r{replicas}-s{s_max:g}.json"
    if path.exists():
        return load_row(path)
    r = measure(p, eta, n_fluid, replicas, count=count, s_max=s_max)
    out.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(asdict(r)))
    return r


def scene_units(p: Point, r: Row) -> tuple[tuple[float, float], tuple[float, float]]:
    """(omega1*, its error), (phi, its error) back in the Scene's units (the rows carry
    the fluid's own units, rates times 1 + x0 S^d)."""
    dil = 1.0 + r.count / r.n_fluid * p.size_ratio ** p.dim
    return (r.omega1[0] / dil, r.omega1[1] / dil), r.phi


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--point", default="3d-m5-s1-a0.9")
    ap.add_argument("--counts", nargs=2, type=int, default=[20, 100])
    ap.add_argument("--replicas", type=int, default=256)
    ap.add_argument("--eta", type=float, default=0.005)
    ap.add_argument("--n-fluid", type=int, default=4000)
    ap.add_argument("--s-max", type=float, default=15.0)
    ap.add_argument("--out", type=Path, default=Path("runs/impurity-concentration"))
    ap.add_argument("--grid-row", type=Path, default=None)
    a = ap.parse_args()
    by_name = {p.name: p for p in GRID}
    if a.point not in by_name:
        raise SystemExit(f"--point: unknown {a.point}; choose from {sorted(by_name)}")
    p = by_name[a.point]
    rows = [row(p, a.eta, a.n_fluid, c, a.replicas, a.s_max, a.out) for c in a.counts]
    (om_a, ph_a), (om_b, ph_b) = (scene_units(p, r) for r in rows)
    if a.grid_row is not None:
        grid = load_row(a.grid_row)
        if (grid.point, grid.count, grid.n_fluid) != (p.name, a.counts[0], a.n_fluid):
            raise SystemExit(f"--grid-row: {a.grid_row} is not {p.name} with "
                             f"{a.counts[0]} impurities among {a.n_fluid}")
        g = scene_units(p, grid)[0]
        w = (1 / om_a[1] ** 2, 1 / g[1] ** 2)
        om_a = ((w[0] * om_a[0] + w[1] * g[0]) / sum(w), 1 / math.sqrt(sum(w)))
    (pom_a, pph_a), (pom_b, pph_b) = (predicted(p, a.eta, a.n_fluid, c) for c in a.counts)
    print(f"| quantity | count {a.counts[0]} | count {a.counts[1]} | measured ratio "
          "| Maxwellian mixture ratio | measured change / mixture's | CPU s |")
    print("|---|---|---|---|---|---|---|")
    cpu = sum(r.cpu_s for r in rows)
    for name, x, y, px, py in (("omega1*", om_a, om_b, pom_a, pom_b),
                               ("phi", ph_a, ph_b, pph_a, pph_b)):
        ratio = y[0] / x[0]
        err = ratio * math.hypot(x[1] / x[0], y[1] / y[0])
        print(f"| {name} | {x[0]:.5f} ± {x[1]:.5f} | {y[0]:.5f} ± {y[1]:.5f} "
              f"| {ratio:.4f} ± {err:.4f} | {py / px:.4f} "
              f"| {_response(ratio, err, py / px)} | {cpu:.0f} |")


def _response(ratio: float, err: float, model: float) -> str:
    """The measured change over the model's, where the model's is not negligible."""
    change = model - 1.0
    if abs(change) < 3e-3:
        return "-"
    return f"{(ratio - 1.0) / change:.2f} ± {err / abs(change):.2f}"


if __name__ == "__main__":
    main()
