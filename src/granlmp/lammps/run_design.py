"""From a Scene to every number of its LAMMPS run (:class:`Design`), validated.

:func:`design` turns a Scene (and a replica number) into the contact, the step, the
start and the seeds, refusing ``[lammps]`` settings that would not give a faithful run
(:func:`check_settings`); :mod:`granlmp.lammps.inputs` renders the input file from it.

Time scales (reduced units sigma = m = T0 = 1, fluid):

* Enskog collision frequency omega_E = (2 pi^((d-1)/2)/Gamma(d/2)) n sigma^(d-1) chi sqrt(T/m)
  and the mean free time tau = 1/omega_E at T0 (docs/engines.md, "Time scales");
* contact time t_c = ``lammps.tc`` (sigma/sqrt(T0/m), at most ``tc_max_over_tau`` tau),
  or t_c = tc_over_tau * tau where the Scene names ``lammps.tc_over_tau``; the same for
  every type pair (:func:`contact_time`). In sigma/sqrt(T0/m) the softness expansion
  parameter g t_c/sigma (docs/softness.md) does not depend on the density;
* time step dt = dt_over_tc * t_c;
* collision number s: ds = v(t)/l dt, v = sqrt(2T/m), l = 1/(n sigma^(d-1)) (Eqs. 2.22-2.23),
  so s = 1 is (omega_E/nu_c) = 2 sqrt(2) pi^((d-1)/2) chi/Gamma(d/2)/2 Enskog collisions per
  particle (about 6.5 in 3D at packing 0.1).

t_c is fixed in time while the gas cools: in free cooling the steps per collision grow as
T^(-1/2) (the collision time grows as 1/v(t)), so a free-cooling run of s_max collisions
costs exp(zeta* s_max/2) times more steps per unit s at its end than at its start.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from granlmp.initial import best_lattice, impurity_lattice
from granlmp.scene import Scene, SceneWarning
from granlmp.settings import LammpsSettings, spec_of
from granlmp.theory import chi, enskog_frequency, time_of_collision_number, zeta_star

from .contact import PairContact, pair_contact, peak_overlap
from .errors import LammpsSettingsError

__all__ = ["Design", "design", "contact_time", "contact_over_tau", "check_settings",
           "largest_dt_over_tc", "SAMPLE_GRID_STEPS"]

#: Samples at least this many steps apart, so that replicas share the s grid to 1% of the
#: interval (DiffusionAnalysis' tolerance): each sample lands within half a step of its s,
#: so replicas differ by one step at most; 120 leaves 20% for T above T0 (a longer step
#: in s; T swings by up to 9% in a box of 60 spheres).
SAMPLE_GRID_STEPS = 120
#: Approach speed used to check the stiffness: this many sqrt(2 T0/m_eff).
OVERLAP_CHECK_SPEEDS = 3.0
#: Random insertion (create_atoms random ... overlap) up to these packing fractions,
#: a lattice start above (random sequential addition jams at 0.38 in 3D, 0.547 in 2D).
RANDOM_PLACEMENT_MAX = {3: 0.25, 2: 0.40}
#: ... and up to this many atoms: LAMMPS's overlap-checked random insertion is O(N^2)
#: (measured 6.4 s for 1e4 atoms, 112 s for 4e4, against 0.02 s for the lattice).
RANDOM_PLACEMENT_MAX_ATOMS = 5000



def contact_time(scene: Scene) -> float:
    """The contact time t_c of ``scene``'s LAMMPS run in sigma/sqrt(T0/m)
    (:meth:`granlmp.settings.LammpsSettings.contact_time` at the Enskog mean free time at
    T0); the one definition the design, the validator and the softness correction use.

    >>> sc = Scene(dim=3, n_particles=500, alpha=0.9, packing_fraction=0.01).validate()
    >>> contact_time(sc) == contact_time(sc.replace(packing_fraction=0.1))  # density-free
    True
    """
    return scene.lammps.contact_time(1.0 / enskog_frequency(scene.dim, scene.packing_fraction))


def contact_over_tau(scene: Scene) -> float:
    """t_c over the mean free time at T0 (omega_E t_c), the unit of lammps.tc_over_tau, to
    12 significant digits (the default gives 0.01 at 3D packing 0.1, not 0.00999...98).

    >>> contact_over_tau(Scene(dim=3, n_particles=500, alpha=0.9,
    ...                        packing_fraction=0.1).validate())
    0.01
    """
    x = contact_time(scene) * enskog_frequency(scene.dim, scene.packing_fraction)
    return float(f"{x:.12g}")


def check_settings(scene: Scene) -> None:
    """LammpsSettingsError (a SceneError naming the setting) unless ``scene`` gives a
    faithful LAMMPS run (:func:`design` of replica 0: the peak overlap, the sample grid,
    the damping fit, the start). The Scene's own validation holds no LAMMPS-only
    refusal; callers that plan or run LAMMPS call this."""
    design(scene)


def _seeds(seed: int, replica: int, k: int = 3) -> list[int]:
    """Positive LAMMPS seeds (< 9e8) derived from (scene.seed, replica)."""
    ss = np.random.SeedSequence([int(seed), int(replica), 0x1A3]).generate_state(k, np.uint64)
    return [int(x % 899_999_999) + 1 for x in ss]


@dataclass
class Design:
    """Every number of one LAMMPS run of a Scene (see module docstring)."""

    scene: Scene
    replica: int
    dim: int
    n_fluid: int
    n_imp: int
    box_length: float
    number_density: float
    ell: float
    chi: float
    omega_e: float
    tau: float
    tc: float
    dt: float
    zeta_star: float
    pair_style: str
    pairs: list[PairContact]
    placement: str
    seeds: list[int]
    nevery: int
    ncontact: int
    ds_rescale: float  # s between rescales (rescaled cooling), 0 for free cooling
    notes: list[str] = field(default_factory=list)
    # lattice placement: (name, cell counts per axis) of granlmp.initial.best_lattice
    lattice: tuple[str, tuple[int, ...]] | None = None
    # lattice placement with impurities: their sites (n_imp, dim), chosen from the seed as
    # the event-driven engine chooses them (granlmp.initial.impurity_lattice)
    impurity_sites: np.ndarray | None = None

    @property
    def n_total(self) -> int:
        return self.n_fluid + self.n_imp

    @property
    def ds_per_step0(self) -> float:
        """Increase of s per step at T0 = 1: sqrt(2) dt/l."""
        return math.sqrt(2.0) * self.dt / self.ell

    @property
    def sigma_min(self) -> float:
        return min(p.sigma for p in self.active_pairs)

    @property
    def kn_min(self) -> float:
        return min(p.kn for p in self.active_pairs)

    @property
    def active_pairs(self) -> list[PairContact]:
        return self.pairs if self.n_imp > 0 else self.pairs[:1]

    def time_of_s(self, s: float) -> float:
        """Enskog/Haff estimate of t(s) from t = 0 (T0 = 1), Eq. 2.24 inverted."""
        sc = self.scene
        z = 0.0 if sc.cooling == "rescaled" else self.zeta_star
        return float(time_of_collision_number(s, sc.dim, sc.packing_fraction, sc.alpha,
                                              zeta=z))

    def as_meta(self) -> dict[str, Any]:
        return {
            "box_length": self.box_length, "number_density": self.number_density,
            "ell": self.ell, "chi": self.chi, "omega_E": self.omega_e, "tau": self.tau,
            "tc": self.tc, "dt": self.dt, "zeta_star_enskog": self.zeta_star,
            "pair_style_used": self.pair_style, "placement": self.placement,
            "seeds": self.seeds, "nevery": self.nevery, "ncontact": self.ncontact,
            "ds_rescale": self.ds_rescale,
            "pairs": [p.as_dict() for p in self.active_pairs], "notes": list(self.notes),
        }


def design(scene: Scene, replica: int = 0, placement: str | None = None) -> Design:
    """Derive and validate the LAMMPS parameters of ``scene`` (replica ``replica``).

    The ranges of the single settings are checked by the Scene (:mod:`granlmp.settings`);
    here :class:`LammpsSettingsError` names the setting and its allowed range when their
    combination cannot give a faithful run: a stiffness whose expected peak overlap
    (approach speed 3 sqrt(2 T0/m_eff), exact spring-dashpot peak) exceeds
    ``overlap_max`` times the contact distance, or a step so coarse that samples are fewer
    than ``SAMPLE_GRID_STEPS`` steps apart.
    """
    if not isinstance(replica, int) or isinstance(replica, bool) or replica < 0:
        raise LammpsSettingsError("replica", f"must be an integer >= 0, got {replica!r}")
    d = scene.dim
    st = scene.lammps  # types and ranges checked once, by the Scene (granlmp.settings)
    dt_over_tc = float(st.dt_over_tc)

    phi = scene.packing_fraction
    n = scene.number_density
    ell = 1.0 / n
    chi_c = chi(d, phi)
    omega_e = enskog_frequency(d, phi)
    tau = 1.0 / omega_e
    tc = st.contact_time(tau)
    dt = dt_over_tc * tc
    zeta = zeta_star(d, phi, scene.alpha)
    n_imp = scene.n_impurities
    m0, s0 = float(scene.mass_ratio), float(scene.size_ratio)
    if n_imp == 0:
        m0, s0 = 1.0, 1.0
    notes: list[str] = []
    style = _pair_style(scene, n_imp, notes)
    pairs = _pairs(scene, m0, s0, tc, dt)
    _check_overlap(scene, pairs if n_imp > 0 else pairs[:1], tc)
    L = scene.box_length
    if placement is None:
        random_ok = (phi <= RANDOM_PLACEMENT_MAX[d]
                     and scene.n_particles + n_imp <= RANDOM_PLACEMENT_MAX_ATOMS)
        placement = "random" if random_ok else "lattice"
    if placement not in ("random", "lattice"):
        raise ValueError(f"placement must be 'random' or 'lattice', got {placement!r}")
    seeds = _seeds(scene.seed, replica)
    lattice, imp_sites = None, None
    if placement == "lattice":
        lattice, imp_sites = _lattice(scene, n_imp, s0, seeds[2])
    ds_rescale = 0.0
    if scene.cooling == "rescaled":
        # rescale_interval is in collisions per particle; convert with omega_E/nu_c.
        nu_c = math.sqrt(2.0) / ell
        ds_rescale = float(st.rescale_interval) * nu_c / omega_e
    return _check_sample_grid(Design(
        scene=scene, replica=replica, dim=d, n_fluid=scene.n_particles, n_imp=n_imp,
        box_length=L, number_density=n, ell=ell, chi=chi_c, omega_e=omega_e, tau=tau, tc=tc,
        dt=dt, zeta_star=zeta, pair_style=style, pairs=pairs, placement=placement,
        seeds=seeds, nevery=max(1, round(1.0 / (3.0 * dt_over_tc))),
        ncontact=max(1, round(1.0 / dt_over_tc)), ds_rescale=ds_rescale, notes=notes,
        lattice=lattice, impurity_sites=imp_sites))


def _pairs(scene: Scene, m0: float, s0: float, tc: float, dt: float) -> list[PairContact]:
    """The contact of every type pair (fluid-fluid, fluid-impurity, impurity-impurity)."""
    try:
        return [
            pair_contact((1, 1), "fluid-fluid", 1.0, 1.0, 1.0, 1.0, scene.alpha, tc, dt),
            pair_contact((1, 2), "fluid-impurity", 1.0, m0, 1.0, s0, scene.alpha0, tc, dt),
            pair_contact((2, 2), "impurity-impurity", m0, m0, s0, s0, scene.alpha00, tc, dt),
        ]
    except ValueError as exc:
        raise LammpsSettingsError("lammps.dt_over_tc", str(exc)) from None


def largest_dt_over_tc(scene: Scene) -> float:
    """The largest ``lammps.dt_over_tc`` whose steps keep the Scene's samples
    ``SAMPLE_GRID_STEPS`` steps apart at its contact time (a step advances s by
    sqrt(2) dt/l at T0, Eq. 2.22; dt = dt_over_tc t_c, :func:`contact_time`).

    >>> sc = Scene(dim=3, n_particles=500, alpha=0.9, packing_fraction=0.1,
    ...            sample_interval=0.025).validate()
    >>> 0.1 < largest_dt_over_tc(sc.replace(**{"lammps.tc_over_tau": 1e-2})) < 0.2
    True
    """
    step_per_unit = math.sqrt(2.0) * contact_time(scene) * scene.number_density
    return scene.sample_interval / (SAMPLE_GRID_STEPS * step_per_unit)


def _check_sample_grid(ds: Design) -> Design:
    """``ds``, or LammpsSettingsError when its step is too coarse for the sample grid: each
    sample lands within half a step of its s, so replicas differ by up to one step, and the
    analysis wants them on a common grid to 1% of the interval (a step advances s by at
    most ``ds_per_step0``, at T0 = 1, Eq. 2.22)."""
    scene = ds.scene
    step_s = ds.ds_per_step0
    need = SAMPLE_GRID_STEPS * step_s
    if scene.sample_interval < need:
        ok = largest_dt_over_tc(scene)
        raise LammpsSettingsError(
            "lammps.dt_over_tc", f"a step advances s by {step_s:.3g}, so samples every "
            f"sample_interval = {scene.sample_interval:g} are fewer than "
            f"{SAMPLE_GRID_STEPS} steps apart and replicas cannot share the s grid to 1% "
            f"of the interval: use dt_over_tc <= {ok:.3g} (or {_tc_key(scene)} smaller in "
            f"proportion) or sample_interval >= {need:.3g}")
    return ds


def _tc_key(scene: Scene) -> str:
    """The setting that fixes the contact time: ``tc_over_tau`` where given, else ``tc``."""
    return "tc_over_tau" if scene.lammps.tc_over_tau is not None else "tc"


def _check_overlap(scene: Scene, active: list[PairContact], tc: float) -> None:
    """LammpsSettingsError when the expected peak overlap exceeds lammps.overlap_max."""
    key = _tc_key(scene)
    value = float(getattr(scene.lammps, key))
    overlap_max = float(scene.lammps.overlap_max)
    for p in active:
        g = OVERLAP_CHECK_SPEEDS * math.sqrt(2.0 / p.meff)
        ov = peak_overlap(g, p.e_lammps, tc) / p.sigma
        if ov > overlap_max:
            ok = value * overlap_max / ov
            hi = spec_of(LammpsSettings, "overlap_max").hi
            raise LammpsSettingsError(
                f"lammps.{key}",
                f"{value:g} (t_c = {tc:.3g}) gives an expected peak overlap of {ov:.3g} "
                f"contact distances for the {p.name} pair (approach speed "
                f"{OVERLAP_CHECK_SPEEDS:g} sqrt(2 T0/m_eff)), above lammps.overlap_max = "
                f"{overlap_max:g}; use {key} <= {ok:.3g} or raise overlap_max (at most {hi:g})")


def _lattice(scene: Scene, n_imp: int, s0: float, seed: int
             ) -> tuple[tuple[str, tuple[int, ...]], np.ndarray | None]:
    """The lattice start: (name, cell counts) and the impurity sites (None without)."""
    d, L = scene.dim, scene.box_length
    if n_imp == 0:
        name, counts, a = best_lattice(d, scene.n_particles, L)
        if a < 1.0 + 1e-6:
            raise LammpsSettingsError(
                "packing_fraction",
                f"a lattice start needs a spacing >= 1 sigma, the box gives {a:.4g}; "
                "lower packing_fraction")
        return (name, counts), None
    # Impurities on random sites, fluid sites within contact of one left empty, as in
    # the event-driven engine's start (so a large impurity needs no wide lattice).
    plan = impurity_lattice(d, scene.n_particles, n_imp, L, s0, np.random.default_rng(seed))
    if plan is None:
        raise LammpsSettingsError(
            "packing_fraction",
            f"no overlap-free lattice start holds {n_imp} impurities of size_ratio "
            f"{s0:g} among {scene.n_particles} fluid particles at this packing; lower "
            "packing_fraction or tracers.size_ratio")
    return (plan.name, plan.counts), plan.impurities


def _pair_style(scene: Scene, n_imp: int, notes: list[str]) -> str:
    """The pair style used: lammps.pair_style, where 'auto' is gran/hooke unless impurities
    need per-pair coefficients (pair_style granular)."""
    style = scene.lammps.pair_style
    if n_imp == 0 or style == "granular":
        return "granular" if style == "granular" else "gran/hooke"
    msg = ("pair_style gran/hooke has one k_n and one gamma_n for all pairs; "
           "impurities need per-pair coefficients, so pair_style granular is used")
    notes.append(msg)
    if style == "gran/hooke":  # asked for explicitly: say so
        warnings.warn(f"lammps.pair_style: {msg}", SceneWarning, stacklevel=3)
    return "granular"
