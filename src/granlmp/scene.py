"""One validated description of one run: the :class:`Scene`.

A Scene is read from and written to TOML. Everything inside is in reduced units
(fluid diameter sigma = 1, fluid mass m = 1, initial temperature T0 = 1). Lengths
in collision-number units use the paper's l = 1/(n sigma^(d-1)) (below Eq. 2.16).

Example (all keys but the physics have defaults)::

    dim = 3
    n_particles = 2000
    packing_fraction = 0.1
    alpha = 0.9
    cooling = "rescaled"

    [tracers]
    kind = "impurity"
    count = 10
    mass_ratio = 2.0
    size_ratio = 1.0
    alpha0 = 0.9
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib  # type: ignore[no-redef]

import tomli_w

from granlmp.theory.contact import ETA_MAX, mean_free_length, number_density, sphere_volume

# Freezing packing fractions of the equilibrium hard-sphere / hard-disk fluid.
# 3D: fluid-solid coexistence starts at 0.494 (Hoover & Ree, J. Chem. Phys. 49, 3609
# (1968)). 2D: the liquid becomes hexatic at 0.700 (Bernard & Krauth, PRL 107,
# 155704 (2011)). Beyond these the state is not a fluid, so the HCS and its
# kinetic theory do not apply: we reject. We warn from 0.45 (3D) / 0.65 (2D), where
# the Enskog theory is known to fail for transport and crystallites nucleate.
FREEZING_PACKING = ETA_MAX
WARN_PACKING = {3: 0.45, 2: 0.65}
# A box must be at least this many (largest) diameters wide: periodic images,
# cell lists and the LAMMPS neighbour list all need several diameters.
MIN_BOX_DIAMETERS = 5.0


class SceneError(ValueError):
    """An invalid Scene; the message names the field and its allowed range."""

    def __init__(self, field_name: str, message: str):
        self.field = field_name
        super().__init__(f"{field_name}: {message}")


class SceneWarning(UserWarning):
    """A valid but risky Scene (near freezing, box beyond the HCS instability)."""


def _check_number(name: str, value: Any, *, integer: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        kind = "an integer" if integer else "a number"
        raise SceneError(name, f"must be {kind}, got {value!r}")
    if integer and not isinstance(value, int):
        if not float(value).is_integer():
            raise SceneError(name, f"must be an integer, got {value!r}")
    if not math.isfinite(value):
        raise SceneError(name, f"must be finite, got {value!r}")
    return value


def _check_range(name: str, value: float, lo: float | None, hi: float | None,
                 lo_open: bool = False, hi_open: bool = False) -> None:
    bad = (lo is not None and (value < lo or (lo_open and value == lo))) or (
        hi is not None and (value > hi or (hi_open and value == hi)))
    if bad:
        lb = "(" if lo_open else "["
        rb = ")" if hi_open else "]"
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        raise SceneError(name, f"must be in {lb}{lo_s}, {hi_s}{rb}, got {value!r}")


@dataclass
class Tracers:
    """Which particles are tagged.

    ``kind = "self"``: ``count`` fluid particles are tagged (all of them by default);
    the impurity parameters are those of the fluid. ``kind = "impurity"``: ``count``
    extra particles of another species (mass ratio m0/m, size ratio sigma0/sigma,
    fluid-impurity restitution alpha0, impurity-impurity restitution alpha00, equal
    to alpha0 unless given). Keep impurities dilute: the theory is for one impurity.
    """

    kind: str = "self"
    count: int | None = None
    mass_ratio: float = 1.0
    size_ratio: float = 1.0
    alpha0: float | None = None
    alpha00: float | None = None


_LAMMPS_DEFAULTS: dict[str, Any] = {
    # Hookean contact time over the mean free time at T0 (softness error). Measured
    # (benchmarks/bench_lammps.py, 4 seeds, N = 1000): the cooling rate relative to the
    # event-driven engine is -0.5% at 1e-3, -1% at 3e-3, -2% at 1e-2, and D* differs by
    # less than its 3% error at all three (benchmarks/bench_time_vs_error.py); 3e-3 is the
    # cheapest within 1%, at a third of the cost of 1e-3.
    "tc_over_tau": 3.0e-3,
    # Time step over the contact time (integration error, first order in dt/t_c).
    "dt_over_tc": 0.05,
    # Stop when an overlap exceeds this fraction of the contact distance.
    "overlap_max": 0.05,
    "pair_style": "gran/hooke",
    "neighbor_skin": 0.3,
    "omp_threads": 1,
    # Collisions per particle between velocity rescales in the rescaled mode.
    "rescale_interval": 0.1,
    "keep_files": False,
}

_EDMD_DEFAULTS: dict[str, Any] = {
    # TC model (Luding & McNamara 1998): a collision within tc of a particle's
    # previous collision is elastic. In units of the mean free time at T0.
    "tc_model": 1.0e-5,
    # Collisions per particle between global velocity rescales (rescaled mode).
    "rescale_interval": 0.1,
    # Write a checkpoint every this many collisions per particle (0: never).
    "checkpoint_interval": 0.0,
    # Elastic melting of the initial lattice, in collisions per particle.
    "melt_collisions": 5.0,
}

_LAMMPS_RANGES = {
    "tc_over_tau": (1e-6, 0.1),
    "dt_over_tc": (1e-4, 0.2),
    "overlap_max": (1e-4, 0.2),
    "neighbor_skin": (0.01, 2.0),
    "omp_threads": (1, 256),
    "rescale_interval": (1e-3, 10.0),
}
_EDMD_RANGES = {
    "tc_model": (0.0, 0.1),
    "rescale_interval": (1e-3, 1e3),
    "checkpoint_interval": (0.0, 1e9),
    "melt_collisions": (0.0, 1e4),
}

OBSERVABLES = ("msd", "vacf", "cooling", "homogeneity")
# What each observable costs, so that a Scene that leaves one out skips it: "msd" samples the
# tracers' unwrapped positions (Einstein D*, Eq. 3.13), "vacf" their velocities (C_vv*,
# omega1, the temperature ratio and the Green-Kubo D*, Eqs. 3.15-3.20), "cooling" the fit
# of zeta* (Eq. 2.25), "homogeneity" the O(N) monitors per sample. D* needs msd or vacf.
#: The per-sample arrays an engine records only for an observable (all others always).
OBSERVED_ARRAYS = {"pos": "msd", "vel": "vacf", "transverse_ratio": "homogeneity",
                   "structure_factor_kmin": "homogeneity"}


@dataclass
class Scene:
    """A validated description of one HCS run (reduced units: sigma = m = T0 = 1).

    Physics: ``dim``, ``n_particles`` (fluid particles), ``packing_fraction`` (or
    ``reduced_density`` n sigma^d), ``alpha`` (fluid-fluid restitution, Eq. 2.1) and
    ``tracers``. Time in collision number s (Eq. 2.22): ``s_equilibrate`` collisions
    per particle are discarded, then samples are taken every ``sample_interval``
    up to ``s_max`` (measured from the end of equilibration).
    """

    dim: int
    n_particles: int
    alpha: float
    packing_fraction: float
    tracers: Tracers = field(default_factory=Tracers)
    cooling: str = "rescaled"
    s_equilibrate: float = 5.0
    s_max: float = 20.0
    sample_interval: float = 0.1
    seed: int = 1
    # replicas are the error bars' blocks: with B of them the bar is itself uncertain by
    # 1/sqrt(2(B-1)), 27% at 8 (docs/error-budget.md)
    n_replicas: int = 8
    observables: tuple[str, ...] = ("msd", "vacf", "cooling", "homogeneity")
    lammps: dict[str, Any] = field(default_factory=dict)
    edmd: dict[str, Any] = field(default_factory=dict)

    # ------------------------------------------------------------------ derived
    @property
    def number_density(self) -> float:
        """Fluid number density n (sigma = 1)."""
        return number_density(self.dim, self.packing_fraction)

    @property
    def mean_free_path_unit(self) -> float:
        """l = 1/(n sigma^(d-1)), the paper's length unit (below Eq. 2.16)."""
        return mean_free_length(self.dim, self.packing_fraction)

    @property
    def n_impurities(self) -> int:
        return self.n_tracers if self.tracers.kind == "impurity" else 0

    @property
    def n_total(self) -> int:
        return self.n_particles + self.n_impurities

    @property
    def n_tracers(self) -> int:
        """Tagged particles: ``tracers.count``, or by default every fluid particle
        (self-diffusion) or one impurity. An unset count stays unset, so a changed
        ``n_particles`` keeps meaning "all"."""
        if self.tracers.count is not None:
            return int(self.tracers.count)
        return self.n_particles if self.tracers.kind == "self" else 1

    @property
    def box_length(self) -> float:
        """Side of the cubic (square) periodic box; impurities add their volume."""
        v0 = sphere_volume(self.dim)
        occupied = v0 * (self.n_particles + self.n_impurities * self.tracers.size_ratio**self.dim)
        return (occupied / self.packing_fraction) ** (1.0 / self.dim)

    @property
    def mass_ratio(self) -> float:
        return self.tracers.mass_ratio

    @property
    def size_ratio(self) -> float:
        return self.tracers.size_ratio

    @property
    def alpha0(self) -> float:
        return self.alpha if self.tracers.alpha0 is None else self.tracers.alpha0

    @property
    def alpha00(self) -> float:
        return self.alpha0 if self.tracers.alpha00 is None else self.tracers.alpha00

    @property
    def n_samples(self) -> int:
        return int(round(self.s_max / self.sample_interval)) + 1

    @property
    def s_grid(self) -> list[float]:
        """Sampling times in s, from the end of equilibration."""
        return [k * self.sample_interval for k in range(self.n_samples)]

    def lammps_setting(self, key: str) -> Any:
        return self.lammps.get(key, _LAMMPS_DEFAULTS[key])

    def edmd_setting(self, key: str) -> Any:
        return self.edmd.get(key, _EDMD_DEFAULTS[key])

    @property
    def lammps_settings(self) -> dict[str, Any]:
        return {**_LAMMPS_DEFAULTS, **self.lammps}

    @property
    def edmd_settings(self) -> dict[str, Any]:
        return {**_EDMD_DEFAULTS, **self.edmd}

    # --------------------------------------------------------------- validation
    def validate(self, warn: bool = True) -> Scene:
        """Check every field; raise :class:`SceneError` naming the first bad one."""
        _check_number("dim", self.dim, integer=True)
        if self.dim not in (2, 3):
            raise SceneError("dim", f"must be 2 or 3, got {self.dim!r}")
        _check_number("n_particles", self.n_particles, integer=True)
        _check_range("n_particles", self.n_particles, 2, 10**8)
        _check_number("alpha", self.alpha)
        _check_range("alpha", self.alpha, 0.0, 1.0, lo_open=True)
        _check_number("packing_fraction", self.packing_fraction)
        fr = FREEZING_PACKING[self.dim]
        _check_range("packing_fraction", self.packing_fraction, 0.0, fr, lo_open=True)
        if warn and self.packing_fraction > WARN_PACKING[self.dim]:
            warnings.warn(
                f"packing_fraction {self.packing_fraction:g} is near freezing "
                f"({fr} for d={self.dim}); Enskog theory and homogeneity are doubtful",
                SceneWarning, stacklevel=2)
        self._validate_tracers()
        if self.cooling not in ("free", "rescaled"):
            raise SceneError("cooling", f"must be 'free' or 'rescaled', got {self.cooling!r}")
        for name in ("s_equilibrate", "s_max", "sample_interval"):
            _check_number(name, getattr(self, name))
        _check_range("s_equilibrate", self.s_equilibrate, 0.0, 1e7)
        _check_range("s_max", self.s_max, 0.0, 1e7, lo_open=True)
        _check_range("sample_interval", self.sample_interval, 0.0, self.s_max, lo_open=True)
        # compared as a ratio first: a subnormal interval overflows the integer count
        if not self.s_max / self.sample_interval < 10**7:
            raise SceneError("sample_interval", f"gives more than 1e7 samples over s_max = "
                             f"{self.s_max:g}; make it at least {self.s_max / 1e7:.3g}")
        _check_number("seed", self.seed, integer=True)
        _check_range("seed", self.seed, 0, 2**63 - 1)
        _check_number("n_replicas", self.n_replicas, integer=True)
        _check_range("n_replicas", self.n_replicas, 1, 10**5)
        if not isinstance(self.observables, (list, tuple)) or not self.observables:
            raise SceneError("observables", f"must be a non-empty list of {OBSERVABLES}")
        for ob in self.observables:
            if ob not in OBSERVABLES:
                raise SceneError("observables", f"unknown observable {ob!r}; allowed {OBSERVABLES}")
        if "msd" not in self.observables and "vacf" not in self.observables:
            raise SceneError("observables", "must include 'msd' or 'vacf' (D* needs one of them)")
        self.observables = tuple(ob for ob in OBSERVABLES if ob in self.observables)
        self._validate_engine_table("lammps", self.lammps, _LAMMPS_DEFAULTS, _LAMMPS_RANGES)
        self._validate_engine_table("edmd", self.edmd, _EDMD_DEFAULTS, _EDMD_RANGES)
        if self.lammps.get("pair_style", "gran/hooke") not in ("gran/hooke", "granular"):
            raise SceneError("lammps.pair_style", "must be 'gran/hooke' or 'granular'")
        # Box wide enough for several diameters of the largest particle.
        big = max(1.0, self.tracers.size_ratio)
        need = MIN_BOX_DIAMETERS * big
        if self.box_length < need:
            n_min = math.ceil(self.number_density * need**self.dim)
            raise SceneError(
                "n_particles",
                f"box side {self.box_length:.3g} sigma is below {need:g} largest diameters; "
                f"at packing_fraction {self.packing_fraction:g} use n_particles >= {n_min}")
        if warn:
            self._warn_instability()
            from granlmp.theory.mixture import dilution_warning  # impurities shift the bath

            if (msg := dilution_warning(self)) is not None:
                warnings.warn(msg, SceneWarning, stacklevel=2)
        return self

    def _validate_tracers(self) -> None:
        t = self.tracers
        if t.kind not in ("self", "impurity"):
            raise SceneError("tracers.kind", f"must be 'self' or 'impurity', got {t.kind!r}")
        if t.kind == "self":
            if t.count is not None:
                _check_number("tracers.count", t.count, integer=True)
                _check_range("tracers.count", t.count, 1, self.n_particles)
            for name, val, ref in (("mass_ratio", t.mass_ratio, 1.0),
                                   ("size_ratio", t.size_ratio, 1.0)):
                if val != ref:
                    raise SceneError(f"tracers.{name}", "must be 1 for kind = 'self' "
                                     "(use kind = 'impurity' for another species)")
            for name in ("alpha0", "alpha00"):
                val = getattr(t, name)
                if val is not None and val != self.alpha:
                    raise SceneError(f"tracers.{name}", "must equal alpha for kind = 'self'")
        else:
            if t.count is not None:
                _check_number("tracers.count", t.count, integer=True)
                _check_range("tracers.count", t.count, 1, max(1, self.n_particles // 10))
            _check_number("tracers.mass_ratio", t.mass_ratio)
            _check_range("tracers.mass_ratio", t.mass_ratio, 1e-3, 1e3)
            _check_number("tracers.size_ratio", t.size_ratio)
            _check_range("tracers.size_ratio", t.size_ratio, 0.05, 20.0)
            for name in ("alpha0", "alpha00"):
                val = getattr(t, name)
                if val is not None:
                    _check_number(f"tracers.{name}", val)
                    _check_range(f"tracers.{name}", val, 0.0, 1.0, lo_open=True)

    @staticmethod
    def _validate_engine_table(name: str, table: dict, defaults: dict, ranges: dict) -> None:
        if not isinstance(table, dict):
            raise SceneError(name, "must be a table")
        for key, val in table.items():
            if key not in defaults:
                raise SceneError(f"{name}.{key}", f"unknown key; allowed {sorted(defaults)}")
            ref = defaults[key]
            if isinstance(ref, bool):
                if not isinstance(val, bool):
                    raise SceneError(f"{name}.{key}", f"must be true or false, got {val!r}")
            elif isinstance(ref, str):
                if not isinstance(val, str):
                    raise SceneError(f"{name}.{key}", f"must be a string, got {val!r}")
            else:
                _check_number(f"{name}.{key}", val, integer=isinstance(ref, int))
                if key in ranges:
                    lo, hi = ranges[key]
                    _check_range(f"{name}.{key}", val, lo, hi)

    def _warn_instability(self) -> None:
        """Warn when L exceeds the shear or clustering instability length of the HCS."""
        try:
            from granlmp.theory import instability_lengths
        except ImportError:  # theory layer not importable: nothing to compare with
            return
        try:
            lengths = instability_lengths(self.dim, self.packing_fraction, self.alpha)
        except Exception:  # noqa: BLE001 - a warning helper must never break validation
            return
        L = self.box_length
        for mode, lc in lengths.items():
            if lc is not None and math.isfinite(lc) and L > lc:
                warnings.warn(
                    f"box side L = {L:.3g} sigma exceeds the HCS {mode}-mode instability "
                    f"length {lc:.3g} sigma: the cooling state will not stay homogeneous and "
                    f"D* will be biased; use fewer particles or alpha closer to 1",
                    SceneWarning, stacklevel=3)

    # ---------------------------------------------------------------- TOML I/O
    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "dim": self.dim, "n_particles": self.n_particles,
            "packing_fraction": self.packing_fraction, "alpha": self.alpha,
            "cooling": self.cooling, "s_equilibrate": self.s_equilibrate,
            "s_max": self.s_max, "sample_interval": self.sample_interval,
            "seed": self.seed, "n_replicas": self.n_replicas,
            "observables": list(self.observables),
        }
        tr = {k: v for k, v in dataclasses.asdict(self.tracers).items() if v is not None}
        d["tracers"] = tr
        if self.lammps:
            d["lammps"] = dict(self.lammps)
        if self.edmd:
            d["edmd"] = dict(self.edmd)
        return d

    def to_toml(self) -> str:
        return tomli_w.dumps(self.to_dict())

    def save(self, path: str | Path) -> None:
        from granlmp.io import atomic_write_text

        atomic_write_text(Path(path), self.to_toml())

    def records(self, array: str) -> bool:
        """Whether a run of this Scene records the per-sample ``array`` (OBSERVED_ARRAYS)."""
        return array not in OBSERVED_ARRAYS or OBSERVED_ARRAYS[array] in self.observables

    def key(self) -> str:
        """A stable hash of the physics and settings, for result caching."""
        import hashlib
        import json

        blob = json.dumps(self.to_dict(), sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    @classmethod
    def from_dict(cls, data: dict[str, Any], warn: bool = True) -> Scene:
        if not isinstance(data, dict):
            raise SceneError("scene", "must be a table of keys")
        data = dict(data)
        allowed = {f.name for f in dataclasses.fields(cls)} | {"reduced_density"}
        for key in data:
            if key not in allowed:
                raise SceneError(key, f"unknown key; allowed {sorted(allowed)}")
        for key in ("dim", "n_particles", "alpha"):
            if key not in data:
                raise SceneError(key, "is required")
        has_phi = "packing_fraction" in data
        has_n = "reduced_density" in data
        if has_phi == has_n:
            raise SceneError("packing_fraction",
                             "give exactly one of packing_fraction or reduced_density")
        if has_n:
            n = data.pop("reduced_density")
            _check_number("reduced_density", n)
            _check_range("reduced_density", n, 0.0, None, lo_open=True)
            dim = data["dim"]
            if dim not in (2, 3):
                raise SceneError("dim", f"must be 2 or 3, got {dim!r}")
            data["packing_fraction"] = n * sphere_volume(dim)
        tr = data.get("tracers", {})
        if not isinstance(tr, dict):
            raise SceneError("tracers", "must be a table")
        allowed_tr = {f.name for f in dataclasses.fields(Tracers)}
        for key in tr:
            if key not in allowed_tr:
                raise SceneError(f"tracers.{key}", f"unknown key; allowed {sorted(allowed_tr)}")
        data["tracers"] = Tracers(**tr)
        if "observables" in data and isinstance(data["observables"], list):
            data["observables"] = tuple(data["observables"])
        for key in ("lammps", "edmd"):
            if key in data and not isinstance(data[key], dict):
                raise SceneError(key, "must be a table")
        try:
            scene = cls(**data)
        except TypeError as exc:  # pragma: no cover - guarded by the key checks above
            raise SceneError("scene", str(exc)) from None
        return scene.validate(warn=warn)

    @classmethod
    def from_toml(cls, text: str, warn: bool = True) -> Scene:
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise SceneError("toml", f"not valid TOML: {exc}") from None
        return cls.from_dict(data, warn=warn)

    @classmethod
    def load(cls, path: str | Path, warn: bool = True) -> Scene:
        p = Path(path)
        try:
            text = p.read_text()
        except OSError as exc:
            raise SceneError("path", f"cannot read scene file {p}: {exc.strerror}") from None
        except UnicodeDecodeError:
            raise SceneError("path", f"scene file {p} is not UTF-8 text") from None
        return cls.from_toml(text, warn=warn)

    def replace(self, **changes: Any) -> Scene:
        """A copy with some top-level fields changed, validated again."""
        d = self.to_dict()
        for k, v in changes.items():
            if "." in k:
                table, sub = k.split(".", 1)
                d.setdefault(table, {})[sub] = v
            else:
                d[k] = v
        return Scene.from_dict(d, warn=False)
