"""Progress: bars on a terminal only; in a redirected stderr, one plain line per
finished replica or state (what, how long, the headline number), never a redraw."""

from __future__ import annotations

import ast
import io
import re
import subprocess
import sys
from pathlib import Path

import tomli_w

import granlmp
from granlmp.progress import LogLines, interactive, progress_bar

SCENE_DICT = {"dim": 3, "n_particles": 300, "packing_fraction": 0.1, "alpha": 0.9,
              "s_equilibrate": 0.5, "s_max": 2.0, "sample_interval": 0.1,
              "tracers": {"count": 10}}
SCENE = tomli_w.dumps(SCENE_DICT)


class FakeTerminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def _draw(stream: io.StringIO, enabled: bool = True) -> str:
    with progress_bar(50, desc="test", enabled=enabled, file=stream) as bar:
        for _ in range(50):
            bar.update(1)
    return stream.getvalue()


def test_bar_on_a_terminal_only():
    assert "\r" in _draw(FakeTerminal()), "a terminal gets the bar"
    assert re.fullmatch(r"test: 50/50 in [\d.]+ s\n", _draw(io.StringIO())), "a file: one line"
    assert _draw(io.StringIO(), enabled=False) == "", "enabled=False (--quiet) wins in a file"
    assert _draw(FakeTerminal(), enabled=False) == "", "enabled=False (--quiet) wins"
    assert interactive(FakeTerminal()) and not interactive(io.StringIO())


class Clock:
    """A time source that advances one second per reading (no wall clock, no race)."""

    def __init__(self) -> None:
        self.t = -1.0

    def __call__(self) -> float:
        self.t += 1.0
        return self.t


def test_log_lines_one_per_noted_step_and_one_at_the_end():
    out = io.StringIO()
    with LogLines(3, desc="sweep", file=out, clock=Clock()) as log:
        log.update(1, note="edmd a: D*/theory 1.07")
        log.update(1)  # no note: no line
        log.update(1, note="edmd b: D*/theory 1.10")
    assert out.getvalue().splitlines() == [
        "sweep 1/3 [1.0 s]: edmd a: D*/theory 1.07",
        "sweep 3/3 [2.0 s]: edmd b: D*/theory 1.10",
        "sweep: 3/3 in 3.0 s"]
    assert "\r" not in out.getvalue()


def test_log_lines_say_when_stopped_and_stay_quiet_when_nothing_ran():
    out = io.StringIO()
    log = LogLines(4, desc="edmd replica 2", unit="sample", initial=1, file=out, clock=Clock())
    log.update(1)
    log.close()
    log.close()  # a second close writes nothing
    assert out.getvalue() == "edmd replica 2: 2/4 samples in 1.0 s (stopped)\n"
    out = io.StringIO()
    LogLines(4, desc="x", file=out, clock=Clock()).close()  # interrupted before any step
    assert out.getvalue() == ""
    out = io.StringIO()
    with LogLines(1, desc="plan", file=out, clock=Clock()) as log:
        log.update(1, note="8 states planned")
    assert out.getvalue() == "plan 1/1 [1.0 s]: 8 states planned\n", "one step: its note only"


def test_notes_on_a_terminal_are_the_postfix():
    term = FakeTerminal()
    with progress_bar(2, desc="sweep", file=term) as bar:
        bar.update(1, note="edmd a: D*/theory 1.07")
        bar.update(1)
    assert "\r" in term.getvalue() and "D*/theory 1.07" in term.getvalue()


def test_engine_bar_follows_the_current_stderr(monkeypatch, make_scene):
    scene = make_scene(n_particles=300, s_equilibrate=0.5, s_max=1.0, sample_interval=0.1,
                       tracers={"count": 5})
    for stream, drawn in ((FakeTerminal(), True), (io.StringIO(), False)):
        monkeypatch.setattr(sys, "stderr", stream)
        granlmp.simulate(scene, progress=True)
        monkeypatch.undo()
        text = stream.getvalue()
        assert ("\r" in text) is drawn
        if not drawn:  # a log: one line per replica, nothing else
            lines = text.splitlines()
            assert len(lines) == scene.n_replicas, text
            for k, line in enumerate(lines):
                assert re.fullmatch(rf"edmd replica {k}: 11/11 samples in [\d.]+ s", line)


def test_redirected_cli_stderr_has_no_bar_updates(tmp_path):
    (tmp_path / "s.toml").write_text(SCENE)
    with open(tmp_path / "err.log", "w") as err:
        # no --quiet, no --json: the bar is asked for, but stderr is a file
        r = subprocess.run([sys.executable, "-m", "granlmp.cli", "run", "s.toml", "--engine",
                            "edmd", "--out", "out"], cwd=tmp_path, stdout=subprocess.DEVNULL,
                           stderr=err, timeout=300)
    log = (tmp_path / "err.log").read_text()
    assert r.returncode == 0, log
    assert "\r" not in log
    # one line per replica (the Scene's default n_replicas = 8), nothing else
    assert re.findall(r"^edmd replica (\d+): 21/21 samples in [\d.]+ s$", log, re.M) == \
        [str(k) for k in range(8)], log


def test_redirected_sweep_logs_one_line_per_state(tmp_path):
    """`granlmp sweep > log 2>&1`: a line per finished state with D*/theory, then a total."""
    spec = {"engines": ["edmd"], "base": {**SCENE_DICT, "n_replicas": 2},
            "grid": {"alpha": [1.0, 0.9]}}
    (tmp_path / "sw.toml").write_text(tomli_w.dumps(spec))
    with open(tmp_path / "log", "w") as log:
        r = subprocess.run([sys.executable, "-m", "granlmp.cli", "sweep", "sw.toml", "--out",
                            "out", "--executor", "serial"], cwd=tmp_path, stdout=log,
                           stderr=subprocess.STDOUT, timeout=300)
    text = (tmp_path / "log").read_text()
    assert r.returncode == 0, text
    assert "\r" not in text
    states = re.findall(r"^sweep (\d)/2 \[[\d.]+ s\]: edmd packing 0.1, alpha ([\d.]+), "
                        r"N 300, 2 replicas: D\*/theory (\d\.\d{3}) \+- (\d\.\d{3}) "
                        r"\(budget [\d.]+%\), [\d.]+ s wall$", text, re.M)
    assert [(k, a) for k, a, _, _ in states] == [("1", "1"), ("2", "0.9")], text
    assert all(0.5 < float(d) < 2.0 for _, _, d, _ in states), "the headline is D*/theory"
    assert re.search(r"^sweep: 2/2 in [\d.]+ s$", text, re.M), text


def test_every_bar_goes_through_the_helper():
    """tqdm is used in granlmp.progress only, so no call site can draw into a file."""
    root = Path(granlmp.__file__).parent
    users = []
    for path in root.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            if any(n == "tqdm" or n.startswith("tqdm.") for n in names):
                users.append(path.relative_to(root).as_posix())
    assert users == ["progress.py"]


def test_a_disabled_bar_counts_and_imports_no_tqdm():
    """--quiet / --json runs import no tqdm (0.02 s of every run); the bar still counts."""
    code = ("import sys\nfrom granlmp.progress import progress_bar\n"
            "with progress_bar(5, desc='x', initial=1, enabled=False) as bar:\n"
            "    bar.update(2, note='done')\n"
            "assert (bar.n, bar.total, bar.disable) == (3, 5, True)\n"
            "assert 'tqdm' not in sys.modules, 'tqdm imported'\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
