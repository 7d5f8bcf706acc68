"""Fast subset of benchmarks/stress.py: extremes either run cleanly or stop with a message."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from stress import run_point  # noqa: E402

POINTS = [
    ("edmd", {"alpha": 0.1, "packing_fraction": 0.4}),          # provoked collapse, TC model
    ("edmd", {"dim": 2, "packing_fraction": 0.69}),              # near the 2D limit
    ("edmd", {"packing_fraction": 0.49}),                        # near the 3D limit
    ("edmd", {"tracers": {"kind": "impurity", "count": 2, "mass_ratio": 100.0}}),
    ("edmd", {"n_particles": 300, "tracers": {"kind": "impurity", "count": 2,
                                              "size_ratio": 0.2}}),
    ("edmd", {"packing_fraction": 0.6}),                         # beyond freezing: refused
    ("lammps", {"lammps": {"tc_over_tau": 0.05}}),               # too soft: refused early
    ("lammps", {"lammps": {"dt_over_tc": 0.3}}),                 # step too long: refused
    ("lammps", {"tracers": {"kind": "impurity", "count": 2, "mass_ratio": 0.01}}),
]


@pytest.mark.parametrize("engine, change", POINTS)
def test_point_never_fails_silently(tmp_path, engine, change):
    row = run_point(engine, change, tmp_path)
    assert row["status"] in ("ok", "flagged", "refused"), row
    if row["status"] == "refused":
        assert row["message"].strip()
    if row["status"] in ("ok", "flagged") and engine == "edmd" and change.get("alpha") == 0.1:
        # the TC model kept the collapse-prone run going and says how often it acted
        assert row["tc_elastic"] is not None


@pytest.mark.slow
def test_long_rescaled_run_does_not_drift():
    """1e4 collisions per particle in rescaled mode: T held, momentum zero, zeta steady."""
    import numpy as np

    from granlmp.edmd import run
    from granlmp.scene import Scene

    sc = Scene.from_dict({"dim": 3, "n_particles": 500, "packing_fraction": 0.1, "alpha": 0.8,
                          "s_equilibrate": 0.0, "s_max": 1600.0, "sample_interval": 1.0,
                          "tracers": {"count": 50}}, warn=False)
    tr = run(sc)
    assert tr.collisions_per_particle[-1] > 1e4
    # between rescales (every 0.1 collisions per particle) T falls by at most ~2%
    assert 0.97 < tr.T.min() and tr.T.max() < 1.0 + 1e-9
    assert np.max(np.abs(tr.meta["final_momentum_per_particle"])) < 1e-12
    quarters = [-np.polyfit(tr.s[i:i + 400], tr.lnT_cooled[i:i + 400], 1)[0]
                for i in range(0, 1600, 400)]
    assert max(quarters) - min(quarters) < 0.02 * np.mean(quarters), quarters
