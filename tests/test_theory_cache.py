"""The theory table cached on disk (granlmp.theory.table_cache) is the uncached one, bit for bit."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from granlmp.theory import table_cache, theory_table
from granlmp.theory.table_cache import cached_theory_table, theory_cache_path

ORDINARY = (3, 0.1, 0.9, 0.9, 1.0, 1.0)
#: a heavy hot impurity: D_sonine2, D_fe and D_enskog are NaN, with RuntimeWarnings
BROKEN = (3, 0.1, 0.9, 0.8, 100.0, 1.0)


@pytest.fixture(autouse=True)
def fresh_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    monkeypatch.setenv("GRANLMP_CACHE_DIR", str(tmp_path))
    table_cache._cached.cache_clear()
    yield tmp_path
    table_cache._cached.cache_clear()


def _bits(table: dict[str, float]) -> list[tuple[str, bytes]]:
    """Keys in order and the exact bytes of each value (NaN == NaN here)."""
    return [(k, np.float64(v).tobytes()) for k, v in table.items()]


def _no_solve(*args: object) -> dict[str, float]:
    raise AssertionError("theory_table computed although the cache holds it")


def test_cached_equals_uncached_with_nan_and_warnings(monkeypatch: pytest.MonkeyPatch):
    with pytest.warns(RuntimeWarning) as rec:
        plain = theory_table(*BROKEN)
    said = [str(w.message) for w in rec]
    assert np.isnan(plain["D_fe"]) and np.isnan(plain["D_sonine2"])
    assert any("speed cut-off" in m for m in said)
    with pytest.warns(RuntimeWarning) as rec:
        first = cached_theory_table(*BROKEN)  # computed and written
    assert [str(w.message) for w in rec] == said
    assert theory_cache_path(BROKEN).is_file()
    table_cache._cached.cache_clear()
    monkeypatch.setattr(table_cache, "theory_table", _no_solve)
    with pytest.warns(RuntimeWarning) as rec:  # given again from the file
        again = cached_theory_table(*BROKEN)
    assert [str(w.message) for w in rec] == said
    assert _bits(first) == _bits(plain) and _bits(again) == _bits(plain)
    again["D"] = 0.0  # a fresh dict: the cache is not changed through it
    with pytest.warns(RuntimeWarning):
        assert cached_theory_table(*BROKEN)["D"] == plain["D"]


@pytest.mark.parametrize("junk", ["", "{not json", '{"key": 1}', "[]",
                                  '{"key": {}, "table": {}, "warnings": []}'])
def test_corrupt_or_foreign_entry_is_recomputed(junk: str):
    path = theory_cache_path(ORDINARY)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(junk)
    tab = cached_theory_table(*ORDINARY)
    assert _bits(tab) == _bits(theory_table(*ORDINARY))
    assert json.loads(path.read_text())["table"] == tab  # rewritten whole


def test_entry_of_other_arguments_is_not_used():
    path = theory_cache_path(ORDINARY)
    cached_theory_table(3, 0.1, 0.8, 0.8, 1.0, 1.0)
    other = theory_cache_path((3, 0.1, 0.8, 0.8, 1.0, 1.0))
    path.write_text(other.read_text())  # a whole entry, for another state
    table_cache._cached.cache_clear()
    assert _bits(cached_theory_table(*ORDINARY)) == _bits(theory_table(*ORDINARY))


def test_numpy_scalars_are_computed_not_written(fresh_cache: Path):
    args = (3, np.float64(0.1), 0.9, 0.9, 1.0, 1.0)
    assert _bits(cached_theory_table(*args)) == _bits(theory_table(*ORDINARY))
    assert not (fresh_cache / table_cache.CACHE_SUBDIR).exists()


def test_unwritable_cache_still_gives_the_table(monkeypatch: pytest.MonkeyPatch,
                                                fresh_cache: Path):
    blocker = fresh_cache / "file"
    blocker.write_text("")
    monkeypatch.setenv("GRANLMP_CACHE_DIR", str(blocker))  # a file where the folder goes
    assert _bits(cached_theory_table(*ORDINARY)) == _bits(theory_table(*ORDINARY))


def test_computed_reads_no_cache(monkeypatch: pytest.MonkeyPatch):
    """The cost model's probes time a first run: inside computed() the table is solved."""
    cached_theory_table(*ORDINARY)
    calls = []

    def counted(*args: object) -> dict[str, float]:
        calls.append(args)
        return theory_table(*args)

    monkeypatch.setattr(table_cache, "theory_table", counted)
    with table_cache.computed():
        tab = cached_theory_table(*ORDINARY)
    assert calls == [ORDINARY] and _bits(tab) == _bits(theory_table(*ORDINARY))
    cached_theory_table(*ORDINARY)
    assert len(calls) == 1  # outside the block the cache serves it again
