"""Replica error bars of a real event-driven scene cover the seed-to-seed spread as claimed.

Many seeds of one small self-diffusion scene (3D, packing 0.1, alpha = 0.9, N = 200),
each analysed with 4 replicas as blocks: the one-sigma bar of D* must cover the grand
mean in 68.3% of the seeds (binomial tolerance), and the bar itself must scatter over
seeds by about the claimed statistical_uncertainty 1/sqrt(2(B-1)).
"""

import math

import numpy as np
import pytest

from granlmp.analysis import DiffusionAnalysis
from granlmp.analysis.budget import error_budget
from granlmp.edmd import run
from granlmp.scene import Scene

SEEDS, REPLICAS = 48, 4


@pytest.fixture(scope="module")
def estimates():
    sc = Scene.from_dict(dict(dim=3, n_particles=200, packing_fraction=0.1, alpha=0.9,
                              s_equilibrate=2.0, s_max=20.0, sample_interval=0.1,
                              tracers=dict(kind="self"), observables=["msd", "vacf"],
                              n_replicas=REPLICAS), warn=False)
    out = {"einstein": [], "green_kubo": []}
    for seed in range(SEEDS):
        a = DiffusionAnalysis([run(sc.replace(seed=500 + seed), replica=k)
                               for k in range(REPLICAS)]).run()
        assert a.results.block_kind == "replicas"
        for est in out:
            b = error_budget(a, estimator=est)
            d = a.results.D_einstein if est == "einstein" else a.results.D_green_kubo
            out[est].append((d, b.statistical * d, b.statistical_uncertainty))
    return {k: np.array(v) for k, v in out.items()}


@pytest.mark.parametrize("est", ["einstein", "green_kubo"])
def test_replica_bars_cover_the_seed_spread(estimates, est):
    d, e, _ = estimates[est].T
    k = len(d)
    # the grand mean stands in for the truth; D_k - mean has variance sigma^2 (1 - 1/k)
    covered = np.abs(d - d.mean()) < e * math.sqrt(1 - 1 / k)
    p, sd = 0.6827, math.sqrt(0.6827 * 0.3173 / k)
    assert abs(covered.mean() - p) < 3 * sd, (covered.mean(), p, sd)


@pytest.mark.parametrize("est", ["einstein", "green_kubo"])
def test_bar_scatters_as_its_claimed_uncertainty(estimates, est):
    _, e, claimed = estimates[est].T
    rel_sd = e.std(ddof=1) / e.mean()
    # the sampling error of rel_sd itself, by bootstrap over seeds (fixed stream)
    rng = np.random.default_rng(0)
    boot = [(x.std(ddof=1) / x.mean()) for x in
            (e[rng.integers(0, len(e), len(e))] for _ in range(400))]
    assert abs(rel_sd - claimed[0]) < 3 * np.std(boot), (rel_sd, claimed[0], np.std(boot))
