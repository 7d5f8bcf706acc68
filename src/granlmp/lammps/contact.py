"""Linear spring-dashpot (Hookean) contact fitted to a coefficient of restitution.

Pure numerics, no LAMMPS. Notation (derivation in docs/engines.md, "The contact model"):
overlap xi = R_i + R_j - r, effective mass m_eff = m_i m_j/(m_i + m_j), and

    m_eff xi'' + eta xi' + k_n xi = 0,    omega0 = sqrt(k_n/m_eff),
    b = eta/(2 sqrt(k_n m_eff)),          t_c = pi/(omega0 sqrt(1 - b^2)),
    e = exp(-pi b/sqrt(1 - b^2))   <=>   b = -ln e/sqrt(pi^2 + ln^2 e),
    k_n = m_eff (pi^2 + ln^2 e)/t_c^2,    gamma_n = eta/m_eff = 2 b omega0.

For the exact ODE the restitution does not depend on the impact speed. LAMMPS integrates
it with velocity Verlet, the dashpot seeing the half-step velocity, which makes the
phase-averaged restitution smaller than e by a bias that is first order in dt/t_c
(docs/engines.md, "Time-step bias"). :func:`fit_damping_restitution` inverts that bias:
it returns the restitution e_in to give LAMMPS so that the *integrated* collision,
averaged over the phase of the contact start within a step, has the target restitution
alpha.

The inelastic hard-sphere cooling rate (Eq. 2.25 with zeta* proportional to 1 - alpha^2)
is recovered in the limit t_c -> 0; the soft contact adds O(t_c/tau) corrections.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

__all__ = [
    "damping_ratio",
    "restitution_from_damping_ratio",
    "spring_constant",
    "gamma_n",
    "peak_overlap",
    "verlet_collision",
    "verlet_restitution",
    "fit_damping_restitution",
    "PairContact",
    "pair_contact",
]

#: Number of contact phases (stratified in one step) used by the damping fit.
N_PHASES_FIT = 256


def _check_e(e: float, name: str = "restitution") -> None:
    if not (0.0 < e <= 1.0) or not math.isfinite(e):
        raise ValueError(f"{name} must be in (0, 1], got {e!r}")


def damping_ratio(e: float) -> float:
    """b = -ln e / sqrt(pi^2 + ln^2 e) (docs/engines.md, "The contact model"); b = 0 for e = 1."""
    _check_e(e)
    le = math.log(e)
    return -le / math.sqrt(math.pi**2 + le**2)


def restitution_from_damping_ratio(b: float) -> float:
    """e = exp(-pi b/sqrt(1-b^2)) for 0 <= b < 1 (exact ODE, attractive tail kept)."""
    if not (0.0 <= b < 1.0):
        raise ValueError(f"damping ratio b must be in [0, 1), got {b!r}")
    return math.exp(-math.pi * b / math.sqrt(1.0 - b * b))


def spring_constant(meff: float, e: float, tc: float) -> float:
    """k_n = m_eff (pi^2 + ln^2 e)/t_c^2: the Hookean stiffness giving contact time t_c."""
    _check_e(e)
    if meff <= 0 or tc <= 0:
        raise ValueError(f"meff and tc must be > 0, got {meff!r}, {tc!r}")
    return meff * (math.pi**2 + math.log(e) ** 2) / tc**2


def gamma_n(meff: float, e: float, kn: float) -> float:
    """gran/hooke gamma_n (per unit m_eff): 2 b sqrt(k_n/m_eff)."""
    return 2.0 * damping_ratio(e) * math.sqrt(kn / meff)


def peak_overlap(g: float, e: float, tc: float) -> float:
    """Largest overlap of a head-on contact with approach speed g (exact ODE).

    xi(t) = (g/omega) exp(-b omega0 t) sin(omega t) peaks where tan(omega t) = sqrt(1-b^2)/b.
    For small b this is g t_c/pi.
    """
    b = damping_ratio(e)
    s = math.sqrt(1.0 - b * b)
    omega = math.pi / tc
    omega0 = omega / s
    tpk = math.atan2(s, b) / omega
    return g / omega * math.exp(-b * omega0 * tpk) * math.sin(omega * tpk)


def verlet_collision(e_in: float, dt_over_tc: float, phases: np.ndarray | None = None,
                     max_steps: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Head-on Hookean contact integrated as LAMMPS does (velocity Verlet), per phase.

    Units: t_c = 1, m_eff = 1, approach speed 1 (e does not depend on them). ``e_in`` sets
    k_n and the dashpot (as ``hooke ... damping coeff_restitution`` or gran/hooke gamma_n
    from the same formulas). Per step: u_half = u + a dt/2; xi += u_half dt;
    a = -(k_n xi + eta u_half) for xi > 0, else 0; u = u_half + a dt/2 (LAMMPS computes the
    pair force after initial_integrate, i.e. with half-step velocities). The contact starts
    at fraction ``phase`` of a step (default: N_PHASES_FIT stratified phases).

    Returns (e, duration): the restitution and the number of steps with overlap times
    dt/t_c (the discrete contact lasts slightly less than t_c: 0.996 t_c at alpha = 0.9
    and dt = t_c/20, 0.982 t_c at alpha = 0.5).
    """
    _check_e(e_in, "e_in")
    if phases is None:
        phases = (np.arange(N_PHASES_FIT) + 0.5) / N_PHASES_FIT
    dt = float(dt_over_tc)
    b = damping_ratio(e_in)
    w0 = math.pi / math.sqrt(1.0 - b * b)  # omega0 with t_c = 1
    kn = w0 * w0
    eta = 2.0 * b * w0
    # The gap closes a fraction ``phase`` into the first step: xi(0) = -(1 - phase) dt.
    ph = np.asarray(phases, dtype=float)
    xi = -(1.0 - ph) * dt
    u = np.ones_like(xi)
    a = np.zeros_like(xi)
    started = np.zeros(xi.shape, dtype=bool)
    done = np.zeros(xi.shape, dtype=bool)
    e_out = np.full(xi.shape, np.nan)
    n_inside = np.zeros(xi.shape)
    n_max = max_steps or int(4.0 / dt) + 10
    for _ in range(n_max):
        uh = u + 0.5 * dt * a
        xi = xi + dt * uh
        inside = xi > 0.0
        a = np.where(inside, -(kn * xi + eta * uh), 0.0)
        u = uh + 0.5 * dt * a
        started |= inside
        n_inside += inside & ~done
        newly = started & ~inside & ~done
        if newly.any():
            e_out[newly] = -u[newly]
            done |= newly
            if done.all():
                break
    return e_out, n_inside * dt


def verlet_restitution(e_in: float, dt_over_tc: float, phases: np.ndarray | None = None,
                       max_steps: int | None = None) -> np.ndarray:
    """Restitution per phase of the Verlet-integrated contact (see :func:`verlet_collision`)."""
    return verlet_collision(e_in, dt_over_tc, phases, max_steps)[0]


def fit_damping_restitution(alpha: float, dt_over_tc: float, tol: float = 1e-10) -> float:
    """e_in such that the phase-averaged Verlet restitution equals ``alpha``.

    Solved by secant iteration on mean(verlet_restitution(e_in)) - alpha. For alpha = 1
    there is no damping (e_in = 1). Raises ValueError when no e_in in (0, 1] reaches alpha
    (only for alpha very close to 1 at coarse steps, where the bias exceeds 1 - alpha).
    """
    _check_e(alpha, "alpha")
    if alpha == 1.0:
        return 1.0

    def f(e: float) -> float:
        return float(np.mean(verlet_restitution(e, dt_over_tc))) - alpha

    x0, x1 = alpha, min(1.0, alpha + 1e-3)
    f0, f1 = f(x0), f(x1)
    for _ in range(50):
        if f1 == f0:
            break
        x2 = x1 - f1 * (x1 - x0) / (f1 - f0)
        x2 = min(max(x2, 1e-6), 1.0)
        x0, f0 = x1, f1
        x1, f1 = x2, f(x2)
        if abs(f1) < tol:
            break
    if abs(f1) > 1e-7:
        raise ValueError(
            f"cannot fit the dashpot to alpha = {alpha} at dt/t_c = {dt_over_tc}: "
            f"residual {f1:.2e}; use a smaller lammps.dt_over_tc")
    return x1


@dataclass(frozen=True)
class PairContact:
    """Contact parameters of one type pair (LAMMPS types 1 = fluid, 2 = impurity)."""

    types: tuple[int, int]
    name: str
    meff: float
    sigma: float  # contact distance (R_i + R_j)
    alpha: float  # target restitution
    e_lammps: float  # restitution passed to LAMMPS (bias-corrected, see module doc)
    kn: float
    gamma_n: float  # gran/hooke form, 1/time
    tc: float
    dt: float
    tc_discrete: float  # phase-averaged number of steps in contact times dt

    def as_dict(self) -> dict:
        d = asdict(self)
        d["types"] = list(self.types)
        return d


def pair_contact(types: tuple[int, int], name: str, m1: float, m2: float, s1: float,
                 s2: float, alpha: float, tc: float, dt: float,
                 correct_bias: bool = True) -> PairContact:
    """Build a :class:`PairContact` with the common contact time ``tc``.

    k_n = m_eff (pi^2 + ln^2 e_in)/t_c^2 with e_in = fit_damping_restitution(alpha, dt/t_c)
    when ``correct_bias`` (else e_in = alpha): every pair has the same t_c, hence the same
    dt/t_c and the same integration error.
    """
    meff = m1 * m2 / (m1 + m2)
    e_in = fit_damping_restitution(alpha, dt / tc) if correct_bias else alpha
    kn = spring_constant(meff, e_in, tc)
    dur = float(np.mean(verlet_collision(e_in, dt / tc)[1])) * tc
    return PairContact(types=types, name=name, meff=meff, sigma=0.5 * (s1 + s2), alpha=alpha,
                       e_lammps=e_in, kn=kn, gamma_n=gamma_n(meff, e_in, kn), tc=tc, dt=dt,
                       tc_discrete=dur)
