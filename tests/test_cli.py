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
