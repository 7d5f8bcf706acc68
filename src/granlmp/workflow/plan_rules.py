"""The planner's fixed choices (:class:`PlanRules`), one frozen dataclass whose defaults are
the documented rules of ``granlmp plan`` (docs/error-budget.md, "Planning a run").

Example
-------
>>> from granlmp.workflow.plan_rules import RULES, PlanRules
>>> RULES.probe_replicas, PlanRules(probe_replicas=8).probe_replicas
(16, 8)
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PlanRules:
    """The planner's fixed choices (the defaults are the documented rules)."""

    #: box side at most this fraction of min(L_shear, L_clustering)
    box_fraction: float = 0.8
    #: particles at most (alpha = 1 has no instability length)
    n_max: int = 2000
    #: replicas at least: the bar of B replicas is itself uncertain by 1/sqrt(2(B - 1)),
    #: 27% at 8
    min_replicas: int = 8
    #: replicas at most (beyond, the target counts as not reachable)
    max_replicas: int = 1024
    #: replicas of the probe: sigma_1 known to 1/sqrt(2 * 15) = 18%
    probe_replicas: int = 16
    #: s_max = s_max_omega1/omega1*: the default window [5/omega1*, s_max/3] is diffusive
    #: (5 <= 0.7 s_max omega1*/3) from 21.4
    s_max_omega1: float = 40.0
    s_equilibrate: float = 3.0
    #: longer runs tried, in this order, while the floor is not below the target
    s_max_factors: tuple[float, ...] = (1.0, 2.0, 4.0)
    #: a probe holds at most this many bytes of positions and velocities
    probe_memory_bytes: float = 1.5e9
    #: impurities: the estimated cooling shift of the fluid at most this (half the
    #: not_dilute threshold of the error budget)
    max_cooling_shift: float = 0.0025
    #: impurities, once the target is known: the tracer-limit correction's uncertainty at
    #: most this fraction of the target (a third: the concentration term stays below a
    #: third of the statistics it buys)
    concentration_share: float = 1.0 / 3.0
    #: how N is chosen below the cap: "term" (the smallest box whose theory box term is
    #: within box_share of the target, granlmp.workflow.plan_box) or "cap" (the cap)
    box_rule: str = "term"
    #: the box term (with its uncertainty) at most this fraction of the target: the
    #: statistics and the other terms keep sqrt(1 - 0.5^2) = 87% of it in quadrature
    box_share: float = 0.5
    #: boxes evaluated from the smallest to the cap, geometric in the side (~10 ms each)
    box_candidates: int = 16
    #: the smallest box has k_min lambda at most this: beyond, the box term's Navier-Stokes
    #: mode rates fail (measured/predicted 2.0-2.5 at k_min lambda 0.6-0.9)
    max_kmin_lambda: float = 0.5
    #: an unresolved probe drift (|drift| < drift_sigmas x its error) counts as none only
    #: where the probe resolves drifts of the target's size (drift_sigmas x error <= target);
    #: else the probe grows (at most max_probe_replicas) and what stays unresolved counts
    #: at its one-sigma error
    drift_sigmas: float = 2.0
    max_probe_replicas: int = 256
    #: predicted CPU seconds (engine and analysis) of the planned run at most this, and of
    #: a probe at most probe_cpu_cap_s: a state whose diffusive window costs more is
    #: reported, not quoted
    cpu_cap_s: float = 3600.0
    probe_cpu_cap_s: float = 300.0


RULES = PlanRules()
