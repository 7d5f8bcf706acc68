"""Replicas kept as their tracer curves: the curves are the origin-averaged MSD* and
<v*(s).v*(0)> by direct summation, the analysis of curves is the analysis of the samples
bit for bit, and ``granlmp run`` keeps curves by default and samples when asked."""

from __future__ import annotations

import json

import numpy as np
import pytest

from granlmp.analysis import DiffusionAnalysis, ornstein_uhlenbeck_trajectory
from granlmp.analysis.curves import tracer_curves, without_samples
from granlmp.trajectory import Trajectory

OU = {"dim": 3, "n_particles": 40, "packing_fraction": 0.1, "alpha": 0.9,
      "s_max": 12.0, "sample_interval": 0.05, "n_replicas": 6}
RUN = {"dim": 3, "n_particles": 60, "packing_fraction": 0.1, "alpha": 0.9,
       "s_equilibrate": 1.0, "s_max": 3.0, "sample_interval": 0.05, "n_replicas": 4}


def replicas(sc, n):
    return [ornstein_uhlenbeck_trajectory(sc, omega=1.5, phi=0.9, zeta=0.3, seed=k)
            for k in range(n)]


def test_curves_are_the_origin_averages_by_direct_summation(make_scene):
    sc = make_scene(OU, s_max=2.0, sample_interval=0.1, n_particles=30)
    tr = replicas(sc, 1)[0]
    c = tracer_curves(tr)
    q, v = tr.reduced_positions(), tr.reduced_velocities()
    m = tr.n_samples
    msd = [np.mean([((q[k + j] - q[k]) ** 2).sum(-1).mean() for k in range(m - j)])
           for j in range(m)]
    acf = [np.mean([(v[k + j] * v[k]).sum(-1).mean() for k in range(m - j)])
           for j in range(m)]
    assert c.n_tracers == 30 and c.n_lags == m
    assert np.allclose(c.msd, msd, rtol=1e-10, atol=1e-12)
    assert np.allclose(c.acf, acf, rtol=1e-10, atol=1e-12)
    assert c.v2 == pytest.approx((v ** 2).sum(-1).mean(), rel=1e-12)


def test_analysis_of_curves_is_the_analysis_of_samples(make_scene, tmp_path):
    sc = make_scene(OU)
    full = replicas(sc, sc.n_replicas)
    lean = []
    for tr in full:  # through the archive, as granlmp run keeps them
        without_samples(tr).save(tmp_path / f"r{tr.replica}.npz")
        lean.append(Trajectory.load(tmp_path / f"r{tr.replica}.npz"))
    assert not any(tr.has_samples for tr in lean)
    for window in (None, (2.0, 3.5)):
        a = DiffusionAnalysis(full, fit_range=window).run()
        b = DiffusionAnalysis(lean, fit_range=window).run()
        assert a.results.to_dict() == b.results.to_dict()
        assert a.block_msd.tobytes() == b.block_msd.tobytes()
        assert a.block_gk.tobytes() == b.block_gk.tobytes()


def test_curves_need_replica_blocks_and_cannot_be_cut(make_scene):
    sc = make_scene(OU)
    lean = [without_samples(tr) for tr in replicas(sc, 3)]
    with pytest.raises(ValueError, match="fewer than 4.*needs their samples"):
        DiffusionAnalysis(lean).run()
    short = make_scene(OU, s_max=10.0)
    mixed = lean + [ornstein_uhlenbeck_trajectory(short, omega=1.5, seed=9)]
    with pytest.raises(ValueError, match="cannot be cut"):
        DiffusionAnalysis(mixed).run()
    with pytest.raises(ValueError, match="kept without its samples"):
        lean[0].reduced_positions()


def test_granlmp_run_keeps_curves_unless_asked(make_scene, tmp_path):
    from granlmp.cli import main
    from granlmp.workflow.run import run_scene, trajectory_path

    sc = make_scene(RUN)
    out = tmp_path / "out"
    res = run_scene(sc, "edmd", out, progress=False)
    lean = [Trajectory.load(trajectory_path(out, "edmd", k)) for k in range(4)]
    assert not any(tr.has_samples for tr in lean)
    # asked for the samples: the replicas are run again (same seeds, same trajectories)
    sc.save(tmp_path / "s.toml")
    assert main(["run", str(tmp_path / "s.toml"), "--out", str(out), "--quiet",
                 "--allow-inhomogeneous", "--keep-trajectories"]) in (0, 1)
    full = [Trajectory.load(trajectory_path(out, "edmd", k)) for k in range(4)]
    assert all(tr.has_samples and tr.pos.shape == (sc.n_samples, 60, 3) for tr in full)
    again = json.loads((out / "results_edmd.json").read_text())
    assert again["D_einstein"] == res.D_einstein
    for a, b in zip(lean, full, strict=True):
        c = tracer_curves(b)
        assert a.curves.msd.tobytes() == c.msd.tobytes()
        assert a.curves.acf.tobytes() == c.acf.tobytes() and a.curves.v2 == c.v2
    # fewer replicas than the replica blocks need: the samples are kept anyway
    few = make_scene(RUN, n_replicas=2)
    run_scene(few, "edmd", tmp_path / "few", progress=False)
    assert all(Trajectory.load(trajectory_path(tmp_path / "few", "edmd", k)).has_samples
               for k in range(2))
