"""Hard-sphere estimates from the LAMMPS (soft-sphere) route, with errors, and the
LAMMPS engine's ``softness`` term of the error budget (:func:`softness_term`).

Two routes to the t_c -> 0 limit of a quantity Q (D*, zeta*, phi):

* ``correction``: Q_HS = Q/(1 + b) with b the leading-order soft-sphere bias of
  :func:`granlmp.theory.softness.predicted_bias` at the Scene's contact time (one run).
  The error adds, in quadrature to the statistical one, the uncertainty of b itself:
  REL_UNCERTAINTY[quantity] times b, what the measured table of docs/softness.md allows
  (the formula's misfit there, one sigma).
* ``richardson``: Q is linear in x = t_c/tau to first order, so two runs at x1 < x2 give
  Q_HS = (x2 Q1 - x1 Q2)/(x2 - x1), error sqrt(x2^2 e1^2 + x1^2 e2^2)/(x2 - x1). The
  neglected second-order term is not in that error: it is stated as ``truncation``,
  b2 x1 x2 with b2 estimated as the first-order slope over the larger x (|slope|/x2), the
  size the second-order term would have if the series went on as it started.

Example::

    >>> q0, e0 = richardson(1e-2, 1.02, 0.002, 3e-2, 1.06, 0.002)
    >>> round(q0, 6), round(e0, 5)
    (1.0, 0.00316)
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from functools import lru_cache
from typing import Any

from granlmp.lammps.run_design import contact_over_tau, contact_time
from granlmp.scene import Scene
from granlmp.theory.softness import predicted_bias

__all__ = ["Estimate", "HardSphereLimit", "richardson", "corrected", "softness_term",
           "scene_bias", "limit_rows", "limit_for_run", "hard_sphere_limit",
           "REL_UNCERTAINTY", "QUANTITIES", "RICHARDSON_FACTOR"]

#: One-sigma relative uncertainty of the predicted bias b per SoftnessBias attribute: the
#: spread of (measured - predicted)/predicted over the matched self-diffusion points of
#: docs/softness.md (maximum likelihood with each point's error, rounded up: 0.18, 0.13,
#: 0.29 for zeta*, the collision count, D*); phi: the impurity's temperature ratio, the
#: same 0.2 (docs/softness.md, "The impurity in the tracer limit", measured there).
REL_UNCERTAINTY = {"zeta": 0.2, "collisions_per_s": 0.15, "D_einstein": 0.3, "phi": 0.2}
#: The second, softer run of the Richardson route: tc_over_tau times this factor (a softer
#: spring needs fewer steps, so the second run costs 1/RICHARDSON_FACTOR of the first).
RICHARDSON_FACTOR = 3.0
#: result key -> attribute of SoftnessBias; phi is the impurity temperature ratio (Eq. 3.15)
QUANTITIES = {"D_einstein": "D_einstein", "zeta_measured": "zeta", "phi_measured": "phi"}


@dataclass(frozen=True)
class Estimate:
    """A value with its one-sigma error (None where not available)."""

    value: float | None
    err: float | None


@dataclass(frozen=True)
class HardSphereLimit:
    """Raw LAMMPS values and their hard-sphere estimates, by result key."""

    method: str
    tc_over_tau: tuple[float, ...]
    raw: dict[str, Estimate]
    limit: dict[str, Estimate]
    truncation: dict[str, float | None]

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def richardson(x1: float, q1: float, e1: float, x2: float, q2: float,
               e2: float) -> tuple[float, float]:
    """First-order extrapolation to x = 0 from (x1, q1 ± e1) and (x2, q2 ± e2), x1 != x2."""
    if not (x1 > 0 and x2 > 0) or x1 == x2:
        raise ValueError(f"richardson: need two distinct positive x, got {x1!r}, {x2!r}")
    q0 = (x2 * q1 - x1 * q2) / (x2 - x1)
    err = math.hypot(x2 * e1, x1 * e2) / abs(x2 - x1)
    return q0, err


def corrected(value: float, err: float | None, bias: float,
              bias_err: float) -> tuple[float, float | None]:
    """Q/(1 + b) and its error (statistical and the error of b in quadrature)."""
    q = value / (1.0 + bias)
    if err is None or not math.isfinite(err):
        return q, None
    return q, math.hypot(err / (1.0 + bias), q * bias_err / (1.0 + bias))


def scene_bias(scene: Scene) -> Any:
    """:class:`granlmp.theory.softness.SoftnessBias` at the Scene's LAMMPS settings (with the
    restitution scatter of its dt/t_c); for impurity scenes the tracer-limit bias of
    :mod:`granlmp.lammps.impurity_softness`."""
    st = scene.lammps
    if scene.tracers.kind != "self":
        from granlmp.lammps.impurity_softness import scene_impurity_bias

        return scene_impurity_bias(scene)  # docs/softness.md, "The impurity in the tracer limit"
    return predicted_bias(scene.dim, scene.packing_fraction, scene.alpha,
                          tc=contact_time(scene),
                          var_e=restitution_variance(scene.alpha, float(st.dt_over_tc)))


@lru_cache(maxsize=64)
def restitution_variance(alpha: float, dt_over_tc: float) -> float:
    """Collision-to-collision variance of the stepped contact's restitution at the damping
    fitted to ``alpha`` (cached: a summary's budget and its hard-sphere limit both ask)."""
    from granlmp.lammps.contact import fit_damping_restitution, verlet_collision

    e_in = fit_damping_restitution(alpha, dt_over_tc) if alpha < 1.0 else 1.0
    return float(verlet_collision(e_in, dt_over_tc)[0].var())


def softness_term(scene: Scene) -> tuple[float, float] | None:
    """(relative bias of the raw LAMMPS D*, one-sigma error of that bias) at the Scene's
    LAMMPS settings, for the error budget's ``softness`` component (for an impurity Scene
    the impurity's D0*). After :func:`corrected` only the error remains.

    >>> from granlmp.scene import Scene
    >>> sc = Scene(dim=3, n_particles=500, alpha=0.9, packing_fraction=0.1).validate()
    >>> b, e = softness_term(sc)
    >>> 0 < e < b < 0.02                 # +1.39% at the default contact (docs/softness.md)
    True
    """
    b = scene_bias(scene)
    if b is None:
        return None
    return float(b.D_einstein), abs(float(b.D_einstein)) * REL_UNCERTAINTY["D_einstein"]


def hard_sphere_limit(scene: Scene, res: Any,
                      softer: tuple[Scene, Any] | None = None) -> HardSphereLimit:
    """Hard-sphere estimates of D*, zeta* and phi from LAMMPS results ``res`` of ``scene``.

    Without ``softer``: the leading-order correction. With ``softer`` (a second Scene at
    another tc_over_tau and its results): Richardson extrapolation of the two.
    """
    raw = {k: Estimate(res.get(k), res.get(f"{k}_err")) for k in QUANTITIES}
    x1 = contact_over_tau(scene)  # t_c/tau: Richardson is linear in t_c at fixed density
    limit: dict[str, Estimate] = {}
    trunc: dict[str, float | None] = {}
    if softer is None:
        b = scene_bias(scene)
        for key, attr in QUANTITIES.items():
            est = raw[key]
            bias = None if b is None else getattr(b, attr)
            if est.value is None or bias is None:
                limit[key], trunc[key] = Estimate(None, None), None
                continue
            q, e = corrected(est.value, est.err, bias, abs(bias) * REL_UNCERTAINTY[attr])
            limit[key] = Estimate(q, e)
            # second order: the first-order term times the first-order relative bias
            trunc[key] = abs(q * bias * bias)
        return HardSphereLimit("correction", (x1,), raw, limit, trunc)
    sc2, res2 = softer
    x2 = contact_over_tau(sc2)
    for key in QUANTITIES:
        q1, e1 = res.get(key), res.get(f"{key}_err")
        q2, e2 = res2.get(key), res2.get(f"{key}_err")
        if None in (q1, e1, q2, e2):
            limit[key], trunc[key] = Estimate(None, None), None
            continue
        q0, err = richardson(x1, q1, e1, x2, q2, e2)
        slope = (q2 - q1) / (x2 - x1)
        limit[key] = Estimate(q0, err)
        trunc[key] = abs(slope) / max(x1, x2) * x1 * x2
    return HardSphereLimit("richardson", (x1, x2), raw, limit, trunc)


def limit_rows(h: HardSphereLimit) -> list[tuple[str, str]]:
    """Rows 'quantity: raw | hard-sphere limit' for a text table."""
    from granlmp.workflow.report import pm

    rows = [("hard-sphere limit", f"{h.method}, tc_over_tau = "
             + ", ".join(f"{x:g}" for x in h.tc_over_tau))]
    for key in h.raw:
        r, lim = h.raw[key], h.limit[key]
        if r.value is None:
            continue
        rows.append((f"{key} raw -> limit", f"{pm(r.value, r.err)} -> {pm(lim.value, lim.err)}"))
    return rows


def limit_for_run(scene: Scene, res: Any, out: Any, method: str = "correction",
                  force: bool = False, progress: bool = False,
                  engine: str = "lammps") -> HardSphereLimit:
    """The hard-sphere limit of a finished LAMMPS run (``granlmp run/compare
    --hard-sphere-limit``). ``richardson`` runs the Scene once more with ``engine`` at
    RICHARDSON_FACTOR times its tc_over_tau (capped at the validator's 0.1), in
    OUT/softer_tc<x>.

    Example::

        >>> h = limit_for_run(scene, results, "runs/my", method="richardson")  # doctest: +SKIP
        >>> h.limit["D_einstein"]                                               # doctest: +SKIP
    """
    if method == "correction":
        return hard_sphere_limit(scene, res)
    if method != "richardson":
        raise ValueError(f"--hard-sphere-limit: must be 'correction' or 'richardson', "
                         f"got {method!r}")
    from pathlib import Path

    from granlmp.workflow.run import run_scene

    x1 = contact_over_tau(scene)
    x2 = min(0.1, RICHARDSON_FACTOR * x1)
    if x2 <= x1:
        raise ValueError(f"lammps.tc_over_tau: {x1:g} leaves no softer setting below 0.1 "
                         "for the Richardson extrapolation; use 'correction'")
    d = scene.to_dict()  # the softer contact in mean free times (tc and tc_over_tau exclude)
    d["lammps"] = {k: v for k, v in d.get("lammps", {}).items() if k != "tc"}
    d["lammps"]["tc_over_tau"] = x2
    sc2 = Scene.from_dict(d, warn=False)
    res2 = run_scene(sc2, engine, Path(out) / f"softer_tc{x2:g}", force=force,
                     progress=progress, plots=False)
    return hard_sphere_limit(scene, res, softer=(sc2, res2))
