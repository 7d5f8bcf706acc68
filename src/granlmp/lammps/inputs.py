"""The LAMMPS input file of a Scene: :func:`render_input` fills the template
``lammps_inputs/hcs.lmp.in`` with the numbers of a :class:`~granlmp.lammps.run_design.Design`
(:func:`~granlmp.lammps.run_design.design`: contact, step, start, seeds and their checks);
:func:`write_input` writes the result. The time scales behind the numbers are in
:mod:`granlmp.lammps.run_design`.

Example
-------
>>> from granlmp.scene import Scene
>>> sc = Scene(dim=3, n_particles=500, alpha=0.9, packing_fraction=0.1).validate()
>>> "pair_style" in render_input(design(sc))
True
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from granlmp.initial import lattice_basis
from granlmp.scene import Scene

from .contact import PairContact
from .run_design import (
    SAMPLE_GRID_STEPS,
    Design,
    check_settings,
    contact_over_tau,
    contact_time,
    design,
    largest_dt_over_tc,
)

__all__ = ["Design", "design", "render_input", "write_input", "template_path",
           "TEMPLATE_NAME", "SETUP_END_MARKER", "contact_time", "contact_over_tau",
           "check_settings", "largest_dt_over_tc", "SAMPLE_GRID_STEPS", "run_counts",
           "pair_commands", "setup_part"]

TEMPLATE_NAME = "hcs.lmp.in"
SETUP_END_MARKER = "# ==== END OF SETUP ===="


def template_path(name: str = TEMPLATE_NAME) -> Path:
    """The template, from an installed wheel (granlmp/lammps_inputs) or a source checkout
    (``lammps_inputs/`` at the repository root, beside ``src/``: editable installs)."""
    pkg = Path(__file__).resolve().parents[1]
    places = (pkg / "lammps_inputs", pkg.parent / "lammps_inputs",
              pkg.parent.parent / "lammps_inputs")
    for place in places:
        if (place / name).is_file():
            return place / name
    raise FileNotFoundError(
        f"LAMMPS input template {name!r} not found in any of "
        f"{', '.join(str(p) for p in places)}; reinstall granlmp")

def _f(x: float) -> str:
    return f"{float(x):.17g}"


def _placement_block(ds: Design) -> str:
    sc = ds.scene
    s0 = float(sc.size_ratio) if ds.n_imp else 1.0
    if ds.placement == "random":
        lines = []
        if ds.n_imp:
            lines.append(f"create_atoms    2 random ${{nimp}} ${{seedpos}} NULL overlap "
                         f"{_f(s0 * 1.001)} maxtry 10000")
        ov = max(1.0, 0.5 * (1.0 + s0)) * 1.001
        lines.append(f"create_atoms    1 random ${{nfluid}} {ds.seeds[2]} NULL overlap {_f(ov)} "
                     f"maxtry 10000")
        return "\n".join(["# random non-overlapping insertion (centre distances >= contact)"]
                         + lines)
    ntot = ds.n_total
    # The lattice the event-driven engine starts from (sc/bcc/fcc, square/centred
    # rectangular; cell counts per axis chosen for the largest nearest-neighbour distance),
    # as a LAMMPS custom lattice whose cell sides tile the box exactly. In lj units the
    # scale is the site density: nbasis per cell volume keeps the given cell (in sigma).
    assert ds.lattice is not None
    name, counts = ds.lattice
    basis = lattice_basis(ds.dim, name)
    cell = [ds.box_length / c for c in counts] + ([1.0] if ds.dim == 2 else [])
    vec = (f"a1 {_f(cell[0])} 0 0 a2 0 {_f(cell[1])} 0 a3 0 0 {_f(cell[2])}")
    bas = " ".join("basis " + " ".join(_f(x) for x in (*b, 0.0)[:3]) for b in basis)
    origin = "0.25 0.25 0.25" if ds.dim == 3 else "0.25 0.25 0.0"
    lines = [f"# {name} lattice start, {'x'.join(map(str, counts))} cells (melts during "
             "equilibration); surplus sites removed at random",
             f"lattice         custom {_f(len(basis) / math.prod(cell))} {vec} {bas} "
             f"origin {origin}",
             "create_atoms    1 box"]
    if ds.impurity_sites is None:
        ndel = len(basis) * math.prod(counts) - ntot
        if ndel > 0:
            lines.append(f"delete_atoms    random count {ndel} yes all NULL ${{seedpos}} "
                         "compress yes")
        return "\n".join(lines)
    return "\n".join(lines + _impurity_lines(ds, s0))


def _impurity_lines(ds: Design, s0: float) -> list[str]:
    """Impurities on their sites: the fluid sites within the fluid-impurity contact
    distance of one are deleted (periodic images included, as spheres), then as many
    other fluid sites at random as leave n_fluid (counted by LAMMPS itself, so the input
    needs no count of what the spheres removed), then the impurities are created."""
    assert ds.impurity_sites is not None
    L, dim = ds.box_length, ds.dim
    r = 0.5 * (1.0 + s0) * (1.0 + 1e-9)
    lines = ["# impurity sites: fluid sites within (sigma + sigma0)/2 of one deleted"]
    regions: list[str] = []
    for p in ds.impurity_sites:
        for shift in itertools.product((-L, 0.0, L), repeat=dim):
            c = p + np.array(shift)
            if np.all((c > -r) & (c < L + r)):  # this image reaches into the box
                regions.append(f"imp{len(regions)}")
                xyz = " ".join(_f(x) for x in (*c, 0.0)[:3])
                lines.append(f"region          {regions[-1]} sphere {xyz} {_f(r)} units box")
    if len(regions) == 1:  # a union needs two regions or more: the sphere is the zone
        zone = regions[0]
    else:
        zone = "impzone"
        lines.append(f"region          impzone union {len(regions)} {' '.join(regions)}")
    lines += [f"delete_atoms    region {zone} compress no",
              "variable        nsurplus equal count(all)-${nfluid}",
              "delete_atoms    random count ${nsurplus} yes all NULL ${seedpos} compress yes"]
    for p in ds.impurity_sites:
        lines.append("create_atoms    2 single " + " ".join(_f(x) for x in (*p, 0.0)[:3])
                     + " units box")
    return lines


def pair_commands(ds: Design, value: Callable[[PairContact, str], str],
                  pairs: list[PairContact] | None = None) -> list[str]:
    """The frictionless Hookean contact commands of a Design, one place for the input file
    and the calibration. ``value(pair, name)`` gives the text of a coefficient ("kn", "gn"
    or "e"): a variable of the input or a number; ``pairs`` override those of the Design."""
    given = {p.types: p for p in (pairs or [])}
    if ds.pair_style == "gran/hooke":  # one type pair
        if pairs is not None and len(pairs) != 1:
            raise ValueError("gran/hooke takes a single type pair")
        p = given.get(ds.pairs[0].types, ds.pairs[0]) if pairs is None else pairs[0]
        return [f"pair_style      gran/hooke {value(p, 'kn')} 0.0 {value(p, 'gn')} 0.0 0.0 0",
                "pair_coeff      * *"]
    cmds = ["pair_style      granular"]
    for p in ds.pairs:  # every type pair needs coefficients
        p = given.get(p.types, p)
        cmds.append(f"pair_coeff      {p.types[0]} {p.types[1]} hooke {value(p, 'kn')} "
                    f"{value(p, 'e')} tangential linear_nohistory 0.0 0.0 damping "
                    "coeff_restitution")
    return cmds


def _pair_block(ds: Design) -> str:
    def variable(p: PairContact, name: str) -> str:
        return "${" + f"{name}{p.types[0]}{p.types[1]}" + "}"

    head = ("# frictionless gran/hooke: F_n = kn delta - m_eff gamma_n v_n (one type pair)"
            if ds.pair_style == "gran/hooke" else
            "# frictionless Hookean contact per type pair; damping from the restitution")
    return "\n".join([head] + pair_commands(ds, variable))


def _run_block(ds: Design) -> str:
    if ds.scene.cooling == "free":
        return ("# free cooling: equilibration, then production\n"
                "run             ${nequil}\n"
                "run             ${nprod}")
    # All velocities scale by one factor sqrt(T0/T_fluid), as the driver does; `velocity all
    # scale 1.0 temp Tf` would do the same but warns at every call (compute group != all).
    # The factor is an internal variable (read as a double; "%.20g" keeps every bit).
    vz = "v_vzs" if ds.scene.dim == 3 else "NULL"  # LAMMPS refuses a variable vz in 2D
    return ("# rescaled cooling: keep the fluid temperature at T0 by scaling all velocities\n"
            "# by sqrt(T0/T_fluid) (c_Tf is current: thermo evaluates it at a run's last step)\n"
            "variable        vscale internal 1.0\n"
            "variable        vxs atom vx*v_vscale\n"
            "variable        vys atom vy*v_vscale\n"
            + ("variable        vzs atom vz*v_vscale\n" if ds.scene.dim == 3 else "")
            + "variable        iblk loop ${nblocks}\n"
            "label           rescale_loop\n"
            "run             ${nrescale}\n"
            "variable        vscale internal $(sqrt(1.0/c_Tf):%.20g)\n"
            f"velocity        all set v_vxs v_vys {vz} units box\n"
            "next            iblk\n"
            "jump            SELF rescale_loop")


def run_counts(ds: Design) -> dict[str, int]:
    """Step counts of the standalone RUN part (Enskog/Haff estimates)."""
    sc = ds.scene
    t_eq = ds.time_of_s(sc.s_equilibrate)
    t_end = ds.time_of_s(sc.s_equilibrate + sc.s_max)
    # Thermo lines read running fixes, so every printed step (including the last step of
    # each run) must be a multiple of their sampling intervals.
    q = math.lcm(ds.nevery, ds.ncontact)

    def steps(t: float, lo: int) -> int:
        return max(lo, round(t / ds.dt / q)) * q

    nequil = steps(t_eq, 0)
    nprod = steps(t_end - t_eq, 1)
    t_samp = ds.time_of_s(sc.s_equilibrate + sc.sample_interval) - t_eq
    nthermo = steps(t_samp, 1)
    nrescale = steps(ds.ds_rescale / ds.ds_per_step0 * ds.dt, 1) if ds.ds_rescale > 0 else 0
    nblocks = math.ceil((nequil + nprod) / nrescale) if nrescale else 0
    return {"nequil": nequil, "nprod": nprod, "nthermo": nthermo, "nrescale": nrescale,
            "nblocks": nblocks}


def render_input(ds: Design, dump_file: str | None = None) -> str:
    """The complete LAMMPS input of a :class:`Design` (template filled, no token left)."""
    sc = ds.scene
    text = template_path().read_text()
    counts = run_counts(ds)
    p11, p12, p22 = ds.pairs
    s0 = float(sc.size_ratio) if ds.n_imp else 1.0
    m0 = float(sc.mass_ratio) if ds.n_imp else 1.0
    if sc.tracers.kind == "self":
        tracer = f"group           tracers id 1:{sc.n_tracers}"
    else:
        tracer = "group           tracers type 2"
    dump = "# no dump (set lammps.keep_files = true for one)"
    if dump_file:
        dump = (f"dump            trj tracers custom ${{nthermo}} {dump_file} id type xu yu zu "
                "vx vy vz\ndump_modify     trj sort id format float %.10g")
    desc = (f"d={ds.dim}, N={ds.n_fluid}+{ds.n_imp}, phi={sc.packing_fraction:g}, "
            f"alpha={sc.alpha:g}, {sc.cooling} cooling, {sc.tracers.kind} tracers")
    tokens = {
        "SCENE_KEY": sc.key(), "REPLICA": str(ds.replica), "DESCRIPTION": desc,
        "DIM": str(ds.dim), "L": _f(ds.box_length),
        "ZLO": _f(0.0 if ds.dim == 3 else -0.5),
        "ZHI": _f(ds.box_length if ds.dim == 3 else 0.5),
        "NFLUID": str(ds.n_fluid), "NIMP": str(ds.n_imp), "NTOTAL": str(ds.n_total),
        "M0": _f(m0), "SIGMA0": _f(s0), "ELL": _f(ds.ell),
        "SEEDPOS": str(ds.seeds[0]), "SEEDVEL": str(ds.seeds[1]),
        "TC": _f(ds.tc), "TCCOUNT": _f(p11.tc_discrete), "DT": _f(ds.dt),
        "SKIN": _f(sc.lammps.neighbor_skin),
        "NEVERY": str(ds.nevery), "NCONTACT": str(ds.ncontact),
        "NEQUIL": str(counts["nequil"]), "NPROD": str(counts["nprod"]),
        "NTHERMO": str(counts["nthermo"]), "NRESCALE": str(counts["nrescale"]),
        "NBLOCKS": str(counts["nblocks"]), "NTRACERS": str(sc.n_tracers),
        "S_EQUIL": f"{sc.s_equilibrate:g}", "S_MAX": f"{sc.s_max:g}",
        "PLACEMENT": _placement_block(ds),
        "SET_IMPURITY": ("set             type 2 diameter ${sigma0}\n"
                         "set             type 2 mass ${m0}"),
        "TRACER_GROUP": tracer, "PAIR": _pair_block(ds),
        "FIX2D": "fix             e2d all enforce2d" if ds.dim == 2 else "# (3D: no enforce2d)",
        "DUMP": dump, "RUNBLOCK": _run_block(ds),
    }
    for ij, p in (("11", p11), ("12", p12), ("22", p22)):
        tokens[f"KN{ij}"] = _f(p.kn)
        tokens[f"E{ij}"] = _f(p.e_lammps)
        tokens[f"GN{ij}"] = _f(p.gamma_n)
        tokens[f"A{ij}"] = f"{p.alpha:g}"
    for key, val in tokens.items():
        text = text.replace(f"@{key}@", val)
    if "@" in text.replace("@@", ""):
        left = sorted({w for w in text.split() if w.startswith("@") and w.endswith("@")})
        raise RuntimeError(f"template {TEMPLATE_NAME} has unfilled tokens {left}")
    return text


def setup_part(text: str) -> str:
    """The SETUP part of a rendered input (what the in-process driver executes)."""
    head, sep, _ = text.partition(SETUP_END_MARKER)
    if not sep:
        raise RuntimeError(f"template lacks the marker {SETUP_END_MARKER!r}")
    return head


def write_input(scene: Scene, path: str | Path, replica: int = 0) -> Path:
    """Write the complete LAMMPS input of ``scene`` to ``path``; returns the path.

    The file runs unchanged with the wheel's executable (``lmp -in FILE``): the SETUP part
    is what :func:`granlmp.lammps.run` executes, the RUN part uses Enskog/Haff estimates of
    the step counts. With ``lammps.keep_files`` it also dumps the tracers.
    """
    from granlmp.io import atomic_write_text

    ds = design(scene, replica)
    p = Path(path)
    dump = f"{p.stem}.lammpstrj" if scene.lammps.keep_files else None
    atomic_write_text(p, render_input(ds, dump_file=dump))
    return p
