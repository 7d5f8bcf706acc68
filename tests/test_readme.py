"""The README is the front door: its Python code runs as written, its set-up is what CI
runs, and no document or source file points to a file the repository does not ship."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"

_FENCE = re.compile(r"^```python\n(.*?)^```", re.S | re.M)
_LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")
_ANCHOR = re.compile(r"\]\(([^)#\s]*)#([^)\s]+)\)")


def python_blocks(text: str) -> list[str]:
    """The bodies of the ```python fenced blocks of a Markdown text, in order."""
    return _FENCE.findall(text)


def test_python_blocks_are_found():
    text = "a\n```python\nx = 1\n```\n```bash\nls\n```\n```python\ny = 2\n```\n"
    assert python_blocks(text) == ["x = 1\n", "y = 2\n"]


def test_readme_python_runs_as_written(tmp_path, monkeypatch):
    """Every ```python block of the README, executed in order in one namespace."""
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    blocks = python_blocks(README.read_text())
    assert blocks, "the README has no ```python block"
    monkeypatch.chdir(tmp_path)  # whatever the example writes lands in a scratch folder
    namespace: dict = {"__name__": "__readme__"}
    for code in blocks:
        exec(compile(code, str(README), "exec"), namespace)  # noqa: S102
    # the quick start's promises: a finite D* with an error bar, and an Axes to show
    r = namespace["r"]
    assert r.D_einstein > 0 and r.D_einstein_err > 0
    assert hasattr(namespace["ax"], "plot")


def test_ci_runs_the_readme_test_command():
    """.ci/run installs the package with its test extra and runs bare ``pytest``, as the
    README's set-up says."""
    readme = README.read_text()
    assert "pip install '.[test]' && pytest" in readme
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    commands = [ln.strip() for ln in ci if ln.strip() and not ln.lstrip().startswith("#")]
    assert any(re.search(r"pip install (-q )?'\.\[test\]'$", c) for c in commands), commands
    # the whole suite: bare pytest (quiet flags allowed), no marker selection
    assert any(re.fullmatch(r"(python -m )?pytest( -q)?", c) for c in commands), commands


def _documents() -> list[Path]:
    return [README, *sorted((ROOT / "docs").glob("*.md"))]


@pytest.mark.parametrize("doc", _documents(), ids=lambda p: p.name)
def test_relative_links_point_into_the_repository(doc):
    missing = []
    for target in _LINK.findall(doc.read_text()):
        if re.match(r"[a-z]+:", target):  # http:, https:, mailto:
            continue
        if not (doc.parent / target).exists():
            missing.append(target)
    assert not missing, f"{doc.name} links to files the repository does not have: {missing}"


def heading_anchors(text: str) -> set[str]:
    """GitHub's anchors of a Markdown text's headings: lower case, punctuation dropped,
    spaces to hyphens."""
    out = set()
    for line in text.splitlines():
        m = re.match(r"#+\s+(.*)", line)
        if m:
            slug = re.sub(r"[^\w\- ]", "", m.group(1).strip().lower()).replace(" ", "-")
            out.add(slug)
    return out


def test_heading_anchors():
    assert heading_anchors("# A b\n## Time against error on D*\n") == {
        "a-b", "time-against-error-on-d"}


@pytest.mark.parametrize("doc", _documents(), ids=lambda p: p.name)
def test_anchors_point_to_headings(doc):
    broken = []
    for target, anchor in _ANCHOR.findall(doc.read_text()):
        path = doc.parent / target if target else doc
        if path.suffix == ".md" and path.exists() and anchor not in heading_anchors(
                path.read_text()):
            broken.append(f"{target}#{anchor}")
    assert not broken, f"{doc.name} links to headings that do not exist: {broken}"


# Spelled in pieces so that this file does not match itself.
_OUTSIDE = [re.compile(p) for p in ("/work/" + "shared", "shared/" + "notes",
                                    r"\bnotes " + r"Sec\.", r"\(issue" + ":")]
_SUFFIXES = {".py", ".md", ".toml", ".cpp", ".hpp", ".h", ".txt", ".in", ".cfg"}


def _repository_files() -> list[Path]:
    out = []
    for top in ("src", "cpp", "tests", "benchmarks", "docs", "lammps_inputs"):
        for dirpath, dirnames, filenames in os.walk(ROOT / top):
            dirnames[:] = [d for d in dirnames if not d.startswith((".", "_"))]
            out += [Path(dirpath) / f for f in filenames if Path(f).suffix in _SUFFIXES]
    return [README, ROOT / "pyproject.toml", ROOT / "CMakeLists.txt", *out]


def test_nothing_refers_to_files_outside_the_repository():
    hits = []
    for path in _repository_files():
        if not path.exists():
            continue
        for n, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if any(p.search(line) for p in _OUTSIDE):
                hits.append(f"{path.relative_to(ROOT)}:{n}: {line.strip()}")
    assert not hits, "\n".join(hits)
