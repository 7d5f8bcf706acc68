"""Progress bars are drawn on a terminal only, never into a redirected stderr."""

from __future__ import annotations

import ast
import io
import subprocess
import sys
from pathlib import Path

import granlmp
from granlmp.progress import interactive, progress_bar

SCENE = """dim = 3
n_particles = 300
packing_fraction = 0.1
alpha = 0.9
s_equilibrate = 0.5
s_max = 2.0
sample_interval = 0.1
[tracers]
count = 10
"""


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
    assert _draw(io.StringIO()) == "", "a file gets nothing"
    assert _draw(FakeTerminal(), enabled=False) == "", "enabled=False (--quiet) wins"
    assert interactive(FakeTerminal()) and not interactive(io.StringIO())


def test_engine_bar_follows_the_current_stderr(monkeypatch, make_scene):
    scene = make_scene(n_particles=300, s_equilibrate=0.5, s_max=1.0, sample_interval=0.1,
                       tracers={"count": 5})
    for stream, drawn in ((FakeTerminal(), True), (io.StringIO(), False)):
        monkeypatch.setattr(sys, "stderr", stream)
        granlmp.simulate(scene, progress=True)
        monkeypatch.undo()
        assert ("edmd samples" in stream.getvalue()) is drawn


def test_redirected_cli_stderr_has_no_bar_updates(tmp_path):
    (tmp_path / "s.toml").write_text(SCENE)
    with open(tmp_path / "err.log", "w") as err:
        # no --quiet, no --json: the bar is asked for, but stderr is a file
        r = subprocess.run([sys.executable, "-m", "granlmp.cli", "run", "s.toml", "--engine",
                            "edmd", "--out", "out"], cwd=tmp_path, stdout=subprocess.DEVNULL,
                           stderr=err, timeout=300)
    log = (tmp_path / "err.log").read_text()
    assert r.returncode == 0, log
    assert "\r" not in log and "edmd samples" not in log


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
