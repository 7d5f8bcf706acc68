"""``granlmp demo``: the default study and a Markdown report a physicist can read.

Self-diffusion in 3D at two packing fractions and alpha in {1, 0.9, 0.7, 0.5}, with
both engines. Each state gets a box below the predicted shear-instability length
(so that the HCS stays homogeneous and D* means what the theory means), capped at
``N_MAX`` particles to keep the whole study within minutes on two cores, and never
below the smallest box the Scene validator allows (where that is still above the
instability length, the homogeneity monitor says so in the report).
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import tomli_w

from granlmp import __version__
from granlmp.io import atomic_write_text
from granlmp.scene import MIN_BOX_DIAMETERS
from granlmp.theory import number_density
from granlmp.workflow.report import pm
from granlmp.workflow.sweep import run_sweep

N_MAX = 600
BOX_FRACTION = 0.8  # box side as a fraction of the shear-instability length


def particles_for(dim: int, eta: float, alpha: float, n_max: int = N_MAX) -> int:
    """The largest N <= n_max whose box stays below BOX_FRACTION of L_shear."""
    from granlmp.theory import instability_lengths

    n = n_max
    try:
        lc = instability_lengths(dim, eta, alpha).get("shear", math.inf)
    except Exception:  # noqa: BLE001 - without a length, keep the cap
        lc = math.inf
    if math.isfinite(lc):
        n_lc = int(number_density(dim, eta) * (BOX_FRACTION * lc) ** dim)
        n = min(n, n_lc)
    # never below the validator's smallest box (MIN_BOX_DIAMETERS wide)
    n_box = math.ceil(number_density(dim, eta) * MIN_BOX_DIAMETERS**dim)
    return max(n, n_box)


def demo_spec(quick: bool, engines: list[str]) -> dict[str, Any]:
    if quick:
        etas, alphas = [0.1], [1.0, 0.7]
        base = {"s_equilibrate": 1.0, "s_max": 4.0, "n_replicas": 1,
                "lammps": {"tc_over_tau": 5e-3}}
    else:
        etas, alphas = [0.1, 0.25], [1.0, 0.9, 0.7, 0.5]
        # four replicas: independent blocks for the error bars (small boxes near L_shear
        # correlate the tracers of one replica)
        base = {"s_equilibrate": 3.0, "s_max": 10.0, "n_replicas": 4}
    points = []
    for eta in etas:
        for a in alphas:
            n = particles_for(3, eta, a, n_max=200 if quick else N_MAX)
            points.append({"packing_fraction": eta, "alpha": a, "n_particles": n})
    return {"engines": engines, "base": base, "points": points}


def run_demo(out: Path, quick: bool = False, engines: list[str] | None = None,
             workers: int | None = None, force: bool = False, progress: bool = True) -> Path:
    """Run the default study (resumable) and write ``out/report.md``."""
    engines = engines or ["edmd", "lammps"]
    spec = demo_spec(quick, engines)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    first = spec["points"][0]
    sweep = {"engines": engines,
             "base": {"dim": 3, "sample_interval": 0.02, **first, **spec["base"]},
             "points": spec["points"]}
    spec_path = out / "demo_sweep.toml"
    atomic_write_text(spec_path, tomli_w.dumps(sweep))
    rows, text = run_sweep(spec_path, out=out / "runs", workers=workers, force=force,
                           progress=progress)
    report = out / "report.md"
    table = "\n".join(line for line in text.splitlines() if line.startswith("|"))
    atomic_write_text(report, _report(rows, table, engines, time.time() - t0, quick))
    return report


def _report(rows: list[dict[str, Any]], table: str, engines: list[str], wall: float,
            quick: bool) -> str:
    ok = [r for r in rows if "error" not in r]
    lines = [
        "# granlmp demo: self-diffusion in a freely cooling granular gas (d = 3)",
        "",
        f"granlmp {__version__}; engines: {', '.join(engines)}; wall time {wall:.0f} s"
        + (" (quick study)" if quick else ""),
        "",
        "Each state is a homogeneous cooling state of smooth inelastic hard spheres "
        "(event-driven engine) or stiff Hookean soft spheres (LAMMPS), held at constant "
        "temperature by global rescaling, which for hard spheres is exactly the paper's "
        "stationary representation in the collision number s. D* is the Einstein slope of "
        "MSD*(s) (Eq. 3.13) and the Green-Kubo D*(s) (Eq. 3.20) averaged over the same "
        "window; the theory is "
        "the first-cumulant / first-Sonine result Eq. 5.1, with the second Sonine correction "
        "beside it. Error bars: one standard error from independent tracer blocks.",
        "",
        "## Results",
        "",
        table,
        "",
        "![D*/D*_theory](runs/D_over_theory.png)",
        "",
        "## Reading the table",
        "",
    ]
    for r in ok:
        h = r.get("homogeneity", {})
        if not h.get("homogeneous", True):
            lines.append(f"- {r['engine']} at {r['point']}: window flagged "
                         f"{', '.join(h['flags'])}; its D* is biased (box too large).")
    dev = [(abs(r["D_einstein"] / r["D_theory"] - 1), r) for r in ok if r.get("D_einstein")]
    if dev:
        worst = max(dev, key=lambda x: x[0])[1]
        lines.append(f"- Largest departure from Eq. 5.1: {worst['engine']} at {worst['point']}: "
                     f"D* = {pm(worst['D_einstein'], worst['D_einstein_err'])} against "
                     f"{worst['D_theory']:.4g}. Kinetic theory is expected to be good at low "
                     "density and to miss velocity correlations at high density and strong "
                     "dissipation (companion simulation paper).")
    lines.append("")
    lines.append("Per-state folders under `runs/` hold results_<engine>.json, the "
                 "trajectories (.npz) and plots of MSD*(s), C_vv*(s) and D*(s).")
    return "\n".join(lines) + "\n"
