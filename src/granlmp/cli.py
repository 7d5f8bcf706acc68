"""The ``granlmp`` command line.

Exit codes: 0 success, 1 a run failed (the message says why; partial results are
kept), 2 bad arguments or an invalid Scene. Errors go to stderr; ``--json`` writes
exactly one JSON object to stdout.
"""

from __future__ import annotations

import argparse
import signal
import sys
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

from granlmp._version import __version__
from granlmp.engines import engine_names, get_engine
from granlmp.io import strict_json
from granlmp.scene import Scene, SceneError, SceneWarning

if TYPE_CHECKING:  # pragma: no cover
    from granlmp.workflow.run_summary import RunSummary


class CliError(Exception):
    """A user error: printed without a traceback, exit code 2."""


def _emit(obj: Any, as_json: bool, text: str) -> None:
    from granlmp.workflow.run import mpi_rank

    if mpi_rank() != 0:  # under mpirun, one report
        return
    if as_json:
        print(strict_json(obj))
    else:
        print(text)


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def _table(rows: list[tuple[str, Any]]) -> str:
    w = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{w}}  {_fmt(v)}" for k, v in rows)


def _engine_list(text: str, option: str) -> list[str]:
    """The comma-separated engine names of ``option``, each registered."""
    names = [e.strip() for e in text.split(",") if e.strip()]
    for e in names:
        if e not in engine_names():
            raise CliError(f"{option}: each must be one of {engine_names()}, got {e!r}")
    if not names:
        raise CliError(f"{option}: give at least one of {engine_names()}")
    return names


# ---------------------------------------------------------------- subcommands
def cmd_theory(a: argparse.Namespace) -> int:
    from granlmp.theory import theory_table

    try:
        tab = theory_table(a.dim, a.packing_fraction, a.alpha, alpha0=a.alpha0,
                           mass_ratio=a.mass_ratio, size_ratio=a.size_ratio)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    head = (f"Kinetic theory, d = {a.dim}, packing fraction {a.packing_fraction:g}, "
            f"alpha = {a.alpha:g}"
            + ("" if a.alpha0 is None else f", alpha0 = {a.alpha0:g}")
            + f", m0/m = {a.mass_ratio:g}, sigma0/sigma = {a.size_ratio:g}")
    _emit(tab, a.json, head + "\n" + _table(list(tab.items())))
    return 0


def cmd_scene(a: argparse.Namespace) -> int:
    if a.action == "example":
        from granlmp.scene_reference import example_toml

        print(example_toml(), end="")
        return 0
    if a.path is None:
        raise CliError("scene check: give a SCENE.toml path")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", SceneWarning)
        scene = Scene.load(a.path)
    info = {"valid": True, "scene_key": scene.key(), "box_length": scene.box_length,
            "number_density": scene.number_density, "n_samples": scene.n_samples,
            "warnings": [str(w.message) for w in caught]}
    _emit(info, a.json, _table([(k, v) for k, v in info.items() if k != "warnings"])
          + "".join(f"\nwarning: {w}" for w in info["warnings"]))
    return 0


def _load_scene(path: str) -> Scene:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", SceneWarning)
        scene = Scene.load(path)
    for w in caught:
        print(f"granlmp: warning: {w.message}", file=sys.stderr)
    return scene


def _default_out(scene_path: str) -> Path:
    return Path("runs") / Path(scene_path).stem


def keep_freed_memory() -> None:
    """glibc: keep freed blocks of up to 32 MB in the heap instead of unmapping them. The
    analysis allocates and frees arrays of a few MB per replica; unmapped, each comes back
    as fresh pages to fault in (about 0.1 CPU s of a planned run, for a few MB more peak
    memory). Nothing elsewhere (not Linux, or no mallopt)."""
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return
    # both: a fixed mmap threshold alone stops the heap's growth being kept (more faults)
    mallopt(-1, 128 << 20)  # M_TRIM_THRESHOLD
    mallopt(-3, 32 << 20)  # M_MMAP_THRESHOLD, glibc's largest on 64 bits


def cmd_run(a: argparse.Namespace) -> int:
    from granlmp.workflow.run import run_scene

    keep_freed_memory()  # a short process that reuses its large arrays
    scene = _load_scene(a.scene)
    if a.hard_sphere_limit and get_engine(a.engine).hard_spheres:
        raise CliError(f"--hard-sphere-limit: only for soft-sphere engines such as --engine "
                       f"lammps (the {a.engine} engine is already hard spheres)")
    out = Path(a.out) if a.out else _default_out(a.scene)
    if a.box_series is not None:
        return _run_box_series(scene, a, out)
    res = run_scene(scene, a.engine, out, force=a.force, progress=not a.json and not a.quiet,
                    dump=a.dump, plots=a.plots, keep_trajectories=a.keep_trajectories)
    if not res.homogeneous and not a.allow_inhomogeneous:
        print(f"granlmp: the measured window is not homogeneous "
              f"({', '.join(res.homogeneity_flags)}); D* is not quoted. "
              "Use a smaller box or --allow-inhomogeneous.", file=sys.stderr)
        res.withhold(("D_einstein", "D_green_kubo"))
        _emit(res.to_dict(), a.json, "no D* quoted (inhomogeneous)")
        return 1
    if "not_dilute" in res.flags and not a.allow_not_dilute:
        b = res.budget
        print("granlmp: the concentration term left after the tracer-limit correction is "
              "not small against the quoted error (not_dilute: "
              f"{b.notes.get('concentration', '') if b else ''}); the impurity's D*, "
              "phi and omega1 are not quoted against tracer-limit theory. Use fewer or "
              "smaller impurities or --allow-not-dilute.", file=sys.stderr)
        res.withhold(("D_einstein", "D_green_kubo", "phi_measured", "omega1_fit",
                      "D_einstein_over_theory", "D_green_kubo_over_theory", "tracer_limit"))
        _emit(res.to_dict(), a.json, "no impurity D*, phi, omega1 quoted (not dilute)")
        return 1
    from granlmp.workflow.report import result_rows

    rows = result_rows(res)
    if a.hard_sphere_limit:
        rows += _hard_sphere_rows(scene, res, out, a.hard_sphere_limit, a.force, a.json)
    _emit(res.to_dict(), a.json, f"results in {out}" + ("  (cached)" if res.cached else "")
          + "\n" + _table(rows))
    return 0


def _hard_sphere_rows(scene: Scene, res: RunSummary, out: Path, method: str,
                      force: bool, quiet: bool) -> list[tuple[str, Any]]:
    """Add the hard-sphere limit of a soft-sphere result to ``res``; its table rows."""
    from granlmp.lammps.hard_sphere_limit import limit_rows

    h = get_engine(res.engine).hard_sphere_limit(scene, res, method, out=out, force=force,
                                                 progress=not quiet)
    res.hard_sphere_limit = h.to_dict()
    return list(limit_rows(h))


def _run_box_series(scene: Scene, a: argparse.Namespace, out: Path) -> int:
    from granlmp.workflow.box_series import run_box_series, series_table

    if not 2 <= a.box_series <= 12:
        raise CliError(f"--box-series: K must be in [2, 12], got {a.box_series}")
    series = run_box_series(scene, a.box_series, out / "box_series", a.engine,
                            progress=not a.json and not a.quiet)
    _emit(series.to_dict(), a.json, series_table(series))
    return 0


def cmd_compare(a: argparse.Namespace) -> int:
    from granlmp.workflow.compare import compare_scene

    scene = _load_scene(a.scene)
    out = Path(a.out) if a.out else _default_out(a.scene)
    engines = _engine_list(a.engines, "--engines")
    soft = [e for e in engines if not get_engine(e).hard_spheres]
    if a.hard_sphere_limit and not soft:
        raise CliError("--hard-sphere-limit: needs a soft-sphere engine (lammps) among "
                       "--engines")
    table, text = compare_scene(scene, out, engines=engines, force=a.force,
                                progress=not a.json)
    if a.hard_sphere_limit:
        res = table.results[soft[0]]
        rows = _hard_sphere_rows(scene, res, out, a.hard_sphere_limit, a.force, a.json)
        table.hard_sphere_limit = res.hard_sphere_limit
        text += f"\n\n{soft[0]} hard-sphere limit\n" + _table(rows)
    _emit(table.to_dict(), a.json, text)
    return 0


def cmd_sweep(a: argparse.Namespace) -> int:
    from granlmp.workflow.sweep import run_sweep

    rows, text = run_sweep(a.sweep, out=a.out, workers=a.workers, executor=a.executor,
                           force=a.force, progress=not a.json)
    _emit([r.to_dict() for r in rows], a.json, text)
    failed = [r for r in rows if r.error is not None]
    for r in failed:
        print(f"granlmp sweep: {r.engine} {r.point}: {r.error}", file=sys.stderr)
    if not failed:
        return 0
    return 2 if any(r.invalid for r in failed) else 1  # invalid Scene: 2, a run: 1


#: ``granlmp demo [STUDY]``: the studies and their default output folders
DEMO_OUT = {"self": "granlmp-demo", "impurity": "granlmp-demo-impurity"}


def cmd_demo(a: argparse.Namespace) -> int:
    if a.study == "impurity":
        from granlmp.workflow.demo_impurity import run_impurity_demo as run_demo
    else:
        from granlmp.workflow.demo import run_demo

    out = a.out or DEMO_OUT[a.study]
    report = run_demo(Path(out), quick=a.quick, engines=_engine_list(a.engines, "--engines"),
                      workers=a.workers, force=a.force, progress=not a.json)
    _emit({"report": str(report)}, a.json, f"report written to {report}")
    return 0


def cmd_plan(a: argparse.Namespace) -> int:
    from granlmp.workflow.plan import format_plan, plan

    p = plan(a.dim, a.eta, a.alpha, alpha0=a.alpha0, mass_ratio=a.mass_ratio,
             size_ratio=a.size_ratio, target_error=a.target_error, engine=a.engine)
    if a.output:
        p.scene.save(a.output)
    _emit(p.to_dict(), a.json, format_plan(p) + (f"\nscene written to {a.output}"
                                                 if a.output else ""))
    return 0


def cmd_lammps_input(a: argparse.Namespace) -> int:
    from granlmp.lammps import write_input

    scene = _load_scene(a.scene)
    out = Path(a.output) if a.output else Path(Path(a.scene).stem + ".in")
    path = write_input(scene, out, replica=a.replica)
    print(path)
    return 0


def cmd_lammps(a: argparse.Namespace) -> int:
    if a.action == "input":
        if not a.scene:
            raise CliError("lammps input: SCENE.toml is required")
        return cmd_lammps_input(a)
    from granlmp.lammps import calibrate
    from granlmp.scene_reference import example_toml

    scene = _load_scene(a.scene) if a.scene else Scene.from_toml(example_toml())
    res = calibrate(scene)
    rows = []
    for r in res.get("pairs", []):
        rows.append((r.get("pair", "?"), f"target {r['target']:.5f}  measured "
                     f"{r['measured']:.5f}  error {r['measured'] - r['target']:+.2e}"))
    _emit(res, a.json, _table(rows) if rows else strict_json(res))
    return 0


# --------------------------------------------------------------------- parser
def _add_hard_sphere_limit(p: argparse.ArgumentParser) -> None:
    p.add_argument("--hard-sphere-limit", nargs="?", const="correction", default=None,
                   choices=("correction", "richardson"),
                   help="LAMMPS: print the t_c -> 0 estimates of D*, zeta*, phi with errors: "
                   "'correction' (default, leading-order bias removed; results_lammps.json carries "
                   "it for every LAMMPS run) or 'richardson' (a second run at 3x "
                   "tc_over_tau, extrapolated; replaces it)")


def _add_theory(sub: Any) -> None:
    t = sub.add_parser("theory", help="closed-form kinetic theory table",
                       description="Kinetic-theory predictions (Dufty, Brey & Lutsko, "
                       "Eqs. 3.17-5.1, plus Sonine corrections).")
    t.add_argument("--dim", type=int, required=True, choices=(2, 3))
    # --eta (the paper's symbol) is the former spelling, kept as an alias
    t.add_argument("--packing-fraction", "--eta", dest="packing_fraction", type=float,
                   required=True, metavar="ETA",
                   help="packing fraction eta of the fluid (--eta: the same, former name)")
    t.add_argument("--alpha", type=float, required=True, help="fluid-fluid restitution")
    t.add_argument("--alpha0", type=float, default=None, help="fluid-impurity restitution")
    t.add_argument("--mass-ratio", type=float, default=1.0, help="m0/m")
    t.add_argument("--size-ratio", type=float, default=1.0, help="sigma0/sigma")
    t.add_argument("--json", action="store_true", help="one JSON object on stdout")
    t.set_defaults(func=cmd_theory)


def _add_scene(sub: Any) -> None:
    s = sub.add_parser("scene", help="check a Scene file or print an example",
                       description="'check SCENE.toml' validates; 'example' prints a Scene.")
    s.add_argument("action", choices=("check", "example"))
    s.add_argument("path", nargs="?")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_scene)


def _add_run(sub: Any) -> None:
    r = sub.add_parser("run", help="run one Scene with one engine and analyse it",
                       description="Run, analyse, write results_<engine>.json and the "
                       "trajectories (and plots with --plots). Existing results are reused "
                       "unless --force.")
    r.add_argument("scene", metavar="SCENE.toml")
    r.add_argument("--engine", choices=engine_names(), default="edmd")
    r.add_argument("--out", help="output folder (default runs/<scene name>)")
    r.add_argument("--force", action="store_true", help="rerun even if results exist")
    r.add_argument("--allow-inhomogeneous", action="store_true",
                   help="quote D* even when the homogeneity monitor flags the window")
    r.add_argument("--allow-not-dilute", action="store_true",
                   help="quote the impurity's D*, phi, omega1 even when the impurities shift "
                   "the fluid's cooling rate beyond what the tracer-limit correction removes "
                   "(flag not_dilute)")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--plots", action="store_true",
                   help="also write MSD*(s), C_vv*(s) and D*(s) with the theory curves (PNG)")
    r.add_argument("--dump", action="store_true",
                   help="also write replica 0 as a LAMMPS dump (xu yu zu vx vy vz) for MDAnalysis")
    r.add_argument("--keep-trajectories", action="store_true",
                   help="keep every replica's tracer positions and velocities at every sample "
                   "(default: the tracer-averaged MSD* and C_vv* curves the analysis reads, "
                   "62.5 MB -> 0.4 MB for 10 replicas of 281 tracers)")
    r.add_argument("--box-series", type=int, metavar="K", default=None,
                   help="run K box sizes (the Scene's N the largest) and fit the box law")
    r.add_argument("--json", action="store_true")
    _add_hard_sphere_limit(r)
    r.set_defaults(func=cmd_run)


def _add_compare(sub: Any) -> None:
    c = sub.add_parser("compare", help="both engines on one Scene, side by side with theory")
    c.add_argument("scene", metavar="SCENE.toml")
    c.add_argument("--out")
    c.add_argument("--engines", default="edmd,lammps")
    c.add_argument("--force", action="store_true")
    c.add_argument("--json", action="store_true")
    _add_hard_sphere_limit(c)
    c.set_defaults(func=cmd_compare)


def _add_sweep(sub: Any) -> None:
    w = sub.add_parser("sweep", help="a grid of Scenes, in parallel, resumable")
    w.add_argument("sweep", metavar="SWEEP.toml")
    w.add_argument("--out", default=None)
    w.add_argument("--workers", type=int, default=None)
    w.add_argument("--executor", default="local", choices=("local", "serial", "mpi", "dask"))
    w.add_argument("--force", action="store_true")
    w.add_argument("--json", action="store_true")
    w.set_defaults(func=cmd_sweep)


def _add_demo(sub: Any) -> None:
    d = sub.add_parser("demo", help="the default study and its Markdown report",
                       description="Self-diffusion, d = 3, two densities, alpha in "
                       "{1, 0.9, 0.7, 0.5}, both engines; writes OUT/report.md. "
                       "'demo impurity': D0* and phi of an impurity against m0/m "
                       "(sigma0/sigma 1 and 2, alpha 0.9 and 0.7, packing 0.1 and 0.01).")
    d.add_argument("study", nargs="?", default="self", choices=tuple(DEMO_OUT),
                   help="self (the default study) or impurity")
    d.add_argument("--out", default=None,
                   help="output folder (default granlmp-demo, granlmp-demo-impurity)")
    d.add_argument("--quick", action="store_true", help="a much smaller study (seconds)")
    d.add_argument("--engines", default="edmd,lammps")
    d.add_argument("--workers", type=int, default=None)
    d.add_argument("--force", action="store_true")
    d.add_argument("--json", action="store_true")
    d.set_defaults(func=cmd_demo)


def _add_plan(sub: Any) -> None:
    pl = sub.add_parser("plan", help="the cheapest run for a target error on D*",
                        description="Plan N, replicas, s_max and sample_interval for a "
                        "target relative error on D* from a short probe run and a cost "
                        "model calibrated on this machine (cached).")
    pl.add_argument("--dim", type=int, required=True, choices=(2, 3))
    pl.add_argument("--packing-fraction", "--eta", dest="eta", type=float, required=True)
    pl.add_argument("--alpha", type=float, required=True, help="fluid-fluid restitution")
    pl.add_argument("--alpha0", type=float, default=None, help="fluid-impurity restitution")
    pl.add_argument("--mass-ratio", type=float, default=1.0, help="m0/m")
    pl.add_argument("--size-ratio", type=float, default=1.0, help="sigma0/sigma")
    pl.add_argument("--target-error", type=float, required=True,
                    help="relative one-sigma error on D*, e.g. 0.01")
    pl.add_argument("--engine", choices=engine_names(), default="edmd")
    pl.add_argument("-o", "--output", metavar="PLANNED.toml", help="write the planned Scene")
    pl.add_argument("--json", action="store_true")
    pl.set_defaults(func=cmd_plan)


def _add_lammps(sub: Any) -> None:
    lm = sub.add_parser("lammps", help="LAMMPS tools: input, calibrate",
                        description="'input SCENE.toml' writes the plain LAMMPS input of a "
                        "Scene (run it with `lmp -in`); 'calibrate [SCENE.toml]' measures "
                        "the stepped restitution against its target.")
    lm.add_argument("action", choices=("input", "calibrate"))
    lm.add_argument("scene", nargs="?", metavar="SCENE.toml")
    lm.add_argument("-o", "--output", help="input: the file to write (default SCENE.in)")
    lm.add_argument("--replica", type=int, default=0, help="input: replica whose seeds to use")
    lm.add_argument("--json", action="store_true")
    lm.set_defaults(func=cmd_lammps)


def _add_lammps_input(sub: Any) -> None:
    li = sub.add_parser("lammps-input", help="deprecated alias of 'lammps input'")
    li.add_argument("scene", metavar="SCENE.toml")
    li.add_argument("-o", "--output")
    li.add_argument("--replica", type=int, default=0)
    li.set_defaults(func=cmd_lammps_input)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="granlmp", description="Diffusion in freely cooling granular gases: kinetic "
        "theory, LAMMPS soft spheres and an event-driven hard-sphere engine.")
    p.add_argument("--version", action="version", version=f"granlmp {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    _add_theory(sub)
    _add_scene(sub)
    _add_run(sub)
    _add_compare(sub)
    _add_sweep(sub)
    _add_demo(sub)
    _add_plan(sub)
    _add_lammps(sub)
    _add_lammps_input(sub)
    return p


def _sigterm(signum: int, frame: Any) -> None:
    # SIGTERM takes the same path as Ctrl-C: engines checkpoint, finished work is kept.
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    a = parser.parse_args(argv)
    signal.signal(signal.SIGTERM, _sigterm)
    try:
        return int(a.func(a))
    except (CliError, SceneError, ValueError) as exc:
        print(f"granlmp {a.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("granlmp: interrupted; finished replicas are kept", file=sys.stderr)
        return 130
    except (RuntimeError, OSError) as exc:
        print(f"granlmp {a.command}: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
