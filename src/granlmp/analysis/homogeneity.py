"""Is the cooling state still homogeneous? Measures and the flag every result carries.

The theory (and so every D* quoted) assumes a homogeneous cooling state. A periodic
box longer than the shear-mode instability length grows vortices, and beyond the
clustering length density clusters (Goldhirsch & Zanetti, PRL 70, 1619 (1993);
McNamara & Young, PRE 53, 5089 (1996)). Engines record two cheap measures at every
sample (see :mod:`granlmp.trajectory`):

* ``transverse_ratio``: energy in the longest-wavelength transverse velocity modes
  over its value for uncorrelated velocities. For elastic spheres it is 1 on average;
  each of the d(d-1) modes is the squared modulus of a sum of many independent terms,
  an exponential variable of mean 1, so one sample fluctuates by 1/sqrt(d(d-1)) (0.41 in
  3D, 0.71 in 2D) and a window mean by much less. In a *stable* inelastic HCS the long
  transverse modes are enhanced: fluctuating hydrodynamics gives
  R_hcs = 1/(1 - (k_perp/k_min)^2) = 1/(1 - (L/L_shear)^2) for L < L_shear (van Noije,
  Ernst, Brito & Orza, PRL 79, 411 (1997)); measured here at 3D, eta = 0.1, alpha = 0.8:
  1.57 at L/L_shear = 0.5 (R_hcs = 1.33) and 2.65 at 0.8 (R_hcs = 2.78), with D* equal
  in both. So we flag ``shear`` when the window mean exceeds twice R_hcs (R_hcs capped at
  ``R_CAP`` = 5, so the threshold never exceeds ``TRANSVERSE_THRESHOLD`` = 10): a vortex
  growing at the predicted rate passes it within a few inverse growth rates, while a
  homogeneous state stays far below it.
* ``structure_factor_kmin``: S(k_min). A homogeneous hard-sphere fluid has
  S(k -> 0) = 1/(d(beta P)/dn) from the Carnahan-Starling (3D) or Henderson (2D)
  equation of state (:func:`structure_factor_zero`); clustering makes
  S(k_min) grow far above it. We flag a window mean above ``CLUSTER_FACTOR`` = 3
  times that value (its single-sample fluctuation is of order 100%/sqrt(d)).
  Impurities larger than the fluid particles raise S(k_min) of a homogeneous mixture
  too: each one is a hole in the fluid, of the size of its fluid-impurity contact sphere,
  filled by a single particle (:func:`impurity_structure_term`). Without that term four
  sigma0 = 2.5 impurities among 1200 spheres at packing 0.3, alpha = 0.95 (predicted
  stable) were flagged as clustering in both engines: S(k_min) = 0.22 and 0.28 (means of
  4 replicas, one above 3 S(0)) with S(0) = 0.098; the term, an upper estimate, is 0.40.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy import special

from granlmp.theory.contact import structure_factor_zero
from granlmp.trajectory import Trajectory

R_CAP = 5.0
TRANSVERSE_THRESHOLD = 2.0 * R_CAP
CLUSTER_FACTOR = 3.0


def transverse_threshold(l_over_lc: float) -> float:
    """Flag threshold for the transverse ratio: twice the stable-HCS enhancement."""
    if not math.isfinite(l_over_lc) or l_over_lc <= 0:
        return 2.0
    r = 1.0 / (1.0 - l_over_lc**2) if l_over_lc < 1 else math.inf
    return 2.0 * min(r, R_CAP)


def impurity_structure_term(scene: Any) -> float:
    """Excess of the all-particle S(k_min) of a homogeneous mixture due to its impurities.

    Each impurity excludes the fluid from its contact sphere (radius R = (sigma + sigma0)/2,
    volume v) and stands in it as one particle, so at k = 2 pi/L it adds
    (1 - n v F(kR))^2 per particle to S(k), F the form factor of the sphere (disk in 2D).
    Impurity positions are taken as uncorrelated and the hole as sharp: the fluid's
    contact shell partly refills it, so this overestimates (measured excess: 25-60% of it),
    which errs towards not flagging a mixture as clustering.
    """
    n_imp = int(scene.n_impurities)
    if n_imp == 0:
        return 0.0
    r = 0.5 * (1.0 + float(scene.size_ratio))
    q = 2.0 * math.pi / scene.box_length * r
    if scene.dim == 3:
        v = 4.0 / 3.0 * math.pi * r**3
        f = 3.0 * (math.sin(q) - q * math.cos(q)) / q**3
    else:
        v = math.pi * r**2
        f = 2.0 * float(special.j1(q)) / q
    return n_imp * (1.0 - scene.number_density * v * f) ** 2 / scene.n_total


def homogeneity_report(trajectories: list[Trajectory]) -> dict[str, Any]:
    """Window means of the homogeneity measures, L over the instability lengths, and flags."""
    scene = trajectories[0].scene
    out: dict[str, Any] = {"box_length": scene.box_length}
    try:
        from granlmp.theory import instability_lengths

        lengths = instability_lengths(scene.dim, scene.packing_fraction, scene.alpha)
    except Exception:  # noqa: BLE001 - the report must not fail when theory cannot answer
        lengths = {}
    for mode, lc in lengths.items():
        out[f"L_over_L_{mode}"] = (scene.box_length / lc) if lc and math.isfinite(lc) else 0.0
    flags = []
    tr_means = [float(np.mean(t.monitors["transverse_ratio"])) for t in trajectories
                if "transverse_ratio" in t.monitors]
    tr_max = [float(np.max(t.monitors["transverse_ratio"])) for t in trajectories
              if "transverse_ratio" in t.monitors]
    if tr_means:
        out["transverse_ratio_mean"] = float(np.mean(tr_means))
        out["transverse_ratio_max"] = float(np.max(tr_max))
        thr = transverse_threshold(out.get("L_over_L_shear", 0.0))
        out["transverse_threshold"] = thr
        if max(tr_means) > thr:
            flags.append("shear")
    sk = [float(np.mean(t.monitors["structure_factor_kmin"])) for t in trajectories
          if "structure_factor_kmin" in t.monitors]
    if sk:
        s0 = structure_factor_zero(scene.dim, scene.packing_fraction)
        out["structure_factor_kmin_mean"] = float(np.mean(sk))
        out["structure_factor_zero"] = s0
        s_imp = impurity_structure_term(scene)
        out["structure_factor_impurities"] = s_imp
        if max(sk) > CLUSTER_FACTOR * (s0 + s_imp):
            flags.append("clustering")
    out["predicted_unstable"] = any(out.get(f"L_over_L_{m}", 0.0) >= 1.0
                                    for m in ("shear", "clustering"))
    out["measured"] = bool(tr_means or sk)
    out["flags"] = flags
    out["homogeneous"] = not flags
    return out


def homogeneity_monitors(x: np.ndarray, v: np.ndarray, m: np.ndarray, L: float
                         ) -> dict[str, float]:
    """Transverse-current ratio and S(k_min) of one configuration (all particles).

    transverse_ratio = sum_a sum_{b != a} |sum_j m_j v_jb exp(i k x_ja)|^2 /
    ((d-1) sum_j m_j^2 |v_j|^2), k = 2 pi/L: about 1 for a homogeneous gas, large when a
    shear mode grows. structure_factor_kmin = (1/N) mean_a |sum_j exp(i k x_ja)|^2: the
    static structure factor at the smallest wave vector, large when clusters form.
    """
    n, d = x.shape
    k = 2.0 * math.pi / L
    ph = np.exp(1j * k * x)  # (N, d)
    num = 0.0
    for a in range(d):
        j = (m[:, None] * v).T @ ph[:, a]  # (d,) current components b
        num += float(np.sum(np.abs(j) ** 2) - abs(j[a]) ** 2)
    den = (d - 1) * float(np.sum(m**2 * np.sum(v * v, axis=1)))
    sk = float(np.mean(np.abs(ph.sum(axis=0)) ** 2)) / n
    return {"transverse_ratio": num / den if den > 0 else float("nan"),
            "structure_factor_kmin": sk}
