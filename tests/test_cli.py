"""The command line: --help everywhere, exit codes, JSON output, no tracebacks."""

import json
import subprocess
import sys

import pytest

from granlmp.cli import build_parser, main

SUBCOMMANDS = ["theory", "scene", "run", "compare", "sweep", "demo", "lammps-input", "lammps"]


@pytest.mark.parametrize("sub", SUBCOMMANDS)
def test_help_everywhere(sub, capsys):
    with pytest.raises(SystemExit) as exc:
        main([sub, "--help"])
    assert exc.value.code == 0
    assert "usage" in capsys.readouterr().out


def test_every_subcommand_listed():
    text = build_parser().format_help()
    for sub in SUBCOMMANDS:
        assert sub in text


def test_bad_arguments_exit_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["theory", "--dim", "4", "--eta", "0.1", "--alpha", "0.9"])
    assert exc.value.code == 2


def test_theory_json_keys(capsys):
    assert main(["theory", "--dim", "3", "--eta", "0.1", "--alpha", "0.9", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("chi", "chi0", "zeta", "zeta0", "nu", "h", "phi", "omega1", "D",
                "D_sonine2", "a2"):
        assert key in out


def test_theory_json_is_strict_where_the_theory_breaks_down(capsys):
    # m0/m = 100, alpha0 = 0.8: the second Sonine order and the finite-element D* are NaN
    with pytest.warns(RuntimeWarning):
        assert main(["theory", "--dim", "3", "--eta", "0.1", "--alpha", "0.9", "--alpha0",
                     "0.8", "--mass-ratio", "100", "--json"]) == 0

    def no_constants(name):
        raise AssertionError(f"non-standard JSON token {name}")

    out = json.loads(capsys.readouterr().out, parse_constant=no_constants)
    assert out["D_fe"] is None and out["D_sonine2"] is None and out["D"] > 1000


def test_theory_bad_value_names_parameter(capsys):
    assert main(["theory", "--dim", "3", "--eta", "0.1", "--alpha", "1.5"]) == 2
    err = capsys.readouterr().err
    assert "alpha" in err and "Traceback" not in err


def test_scene_check_reports_field(tmp_path, capsys):
    p = tmp_path / "s.toml"
    p.write_text("dim = 3\nn_particles = 1000\npacking_fraction = 0.1\nalpha = 0.9\nalhpa0 = 1\n")
    assert main(["scene", "check", str(p)]) == 2
    assert "alhpa0" in capsys.readouterr().err


def test_example_scene_is_valid(tmp_path, capsys):
    assert main(["scene", "example"]) == 0
    p = tmp_path / "ex.toml"
    p.write_text(capsys.readouterr().out)
    assert main(["scene", "check", str(p), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["valid"] is True


def test_console_script_runs_without_traceback(tmp_path):
    r = subprocess.run([sys.executable, "-m", "granlmp.cli", "run", str(tmp_path / "x.toml")],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and "cannot read" in r.stderr


def test_python_dash_m_granlmp():
    r = subprocess.run([sys.executable, "-m", "granlmp", "--version"], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip(), r.stderr


# ------------------------------------------- exit code 2 naming the field, per command
_GOOD = "dim = 3\nn_particles = 300\npacking_fraction = 0.1\nalpha = 0.9\ns_max = 2\n"
#: valid as a Scene, but a contact this soft overlaps more than overlap_max allows: the
#: LAMMPS design refuses it (LammpsSettingsError naming lammps.tc_over_tau)
_SOFT = _GOOD + "[lammps]\ntc_over_tau = 0.1\noverlap_max = 0.01\n"
_BAD_FIELD = _GOOD.replace("alpha = 0.9", "alpha = 1.5")


def _cli(tmp_path, *args: str) -> subprocess.CompletedProcess:
    """The console entry point in a child process: its real exit code and stderr."""
    return subprocess.run([sys.executable, "-m", "granlmp", *args], capture_output=True,
                          text=True, cwd=tmp_path, timeout=300)


def _assert_exit_2(r: subprocess.CompletedProcess, field: str, table: bool = False) -> None:
    """Exit 2, ``field`` named on stderr, no traceback; stdout empty, or (``table``) the
    sweep's table with the point marked failed."""
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    assert field in r.stderr, r.stderr
    assert "Traceback" not in r.stderr and "ERROR" not in r.stderr, r.stderr
    if table:
        assert "failed: " in r.stdout, r.stdout
    else:
        assert not r.stdout.strip(), r.stdout  # nothing reported as a result


@pytest.mark.parametrize("engine, text, field", [
    ("edmd", _BAD_FIELD, "alpha: "),
    ("lammps", _BAD_FIELD, "alpha: "),
    ("lammps", _SOFT, "lammps.tc_over_tau: "),
])
def test_run_bad_scene_exits_2_naming_the_field(tmp_path, engine, text, field):
    (tmp_path / "s.toml").write_text(text)
    r = _cli(tmp_path, "run", "s.toml", "--engine", engine, "--quiet")
    _assert_exit_2(r, field)
    assert not list(tmp_path.glob("runs/*/results_*.json"))


def test_sweep_bad_point_exits_2_naming_the_field(tmp_path):
    (tmp_path / "w.toml").write_text(
        'engines = ["edmd"]\n[base]\n' + _GOOD + '[grid]\nalpha = [0.9, 1.5]\n')
    _assert_exit_2(_cli(tmp_path, "sweep", "w.toml"), "sweep.grid[alpha=1.5].alpha")
    (tmp_path / "l.toml").write_text(
        'engines = ["lammps"]\n[base]\n' + _SOFT.replace("[lammps]", "[base.lammps]")
        + '[grid]\nalpha = [0.9]\n')
    # a point that expands but that the LAMMPS design refuses: the sweep runs the other
    # points, prints the table and exits 2 naming the field
    _assert_exit_2(_cli(tmp_path, "sweep", "l.toml", "--executor", "serial"),
                   "lammps.tc_over_tau: ", table=True)


@pytest.mark.parametrize("action", ["input", "calibrate"])
@pytest.mark.parametrize("text, field", [(_BAD_FIELD, "alpha: "),
                                         (_SOFT, "lammps.tc_over_tau: ")])
def test_lammps_tools_bad_scene_exit_2_naming_the_field(tmp_path, action, text, field):
    (tmp_path / "s.toml").write_text(text)
    r = _cli(tmp_path, "lammps", action, "s.toml", "-o", "s.in")
    _assert_exit_2(r, field)
    assert not (tmp_path / "s.in").exists()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_run_keeps_freed_memory_in_the_heap():
    """After keep_freed_memory (what granlmp run calls first), growing arrays of 8-20 MB
    reuse the freed heap instead of faulting in fresh pages (measured 3.2k against 13.7k
    minor faults for 30 of them)."""
    code = ("import resource, sys, numpy as np\n"
            "from granlmp.cli import keep_freed_memory\n"
            "if sys.argv[1] == '1':\n    keep_freed_memory()\n"
            "f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt\n"
            "for i in range(30):\n    a = np.ones(1_000_000 + 50_000 * i); del a\n"
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0)\n")
    faults = []
    for kept in ("0", "1"):
        r = subprocess.run([sys.executable, "-c", code, kept], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        faults.append(int(r.stdout))
    assert faults[1] < 0.5 * faults[0], faults
