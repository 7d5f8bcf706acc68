"""Progress: a bar on a terminal, one line per finished item in a log.

A tqdm bar redraws itself with carriage returns; written into a redirected stderr (a log
file, a pipe, a batch job's output) every redraw becomes text. :func:`progress_bar`
therefore draws a bar only when asked to *and* its stream is an interactive terminal
(or a Jupyter kernel, where tqdm draws a widget). On any other stream it returns a
:class:`LogLines`, which writes plain lines instead: one for every update that carries a
``note`` (a finished state or replica group and its headline number) and one when the
work closes (how many, how long). Both have the same interface, so call sites never
branch; ``enabled=False`` (``--quiet``, ``--json``) gives neither.

Example
-------
>>> with progress_bar(10, desc="samples", enabled=True) as bar:   # doctest: +SKIP
...     for k in range(10):
...         bar.update(1, note=f"state {k}: D* = 0.12")
"""

from __future__ import annotations

import sys
import time
from typing import IO, Any


def interactive(stream: IO[str] | None = None) -> bool:
    """Whether ``stream`` (default: the current ``sys.stderr``) is shown live to a person."""
    stream = sys.stderr if stream is None else stream
    try:
        if stream.isatty():
            return True
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False
    # A Jupyter kernel's stderr is no terminal, but tqdm.auto draws a widget there.
    return stream is sys.stderr and "ipykernel" in sys.modules


def seconds(t: float) -> str:
    """``"0.4 s"``, ``"12 s"``: a duration as a log line gives it.

    >>> seconds(0.42), seconds(12.3)
    ('0.4 s', '12 s')
    """
    return f"{t:.1f} s" if t < 9.95 else f"{t:.0f} s"


class LogLines:
    """A bar's counterpart for a log: plain lines, written and flushed as work finishes.

    ``update(n, note=...)`` writes ``desc k/total [elapsed]: note`` when a note is given;
    ``close()`` writes ``desc: k/total unit in T s`` once (``(stopped)`` when fewer than
    ``total`` were done, e.g. after Ctrl-C), except after a single step whose note said
    it all. ``clock`` is the time source (seconds).

    Example
    -------
    >>> import io
    >>> out, t = io.StringIO(), iter([0.0, 1.5, 3.0])
    >>> with LogLines(2, desc="sweep", file=out, clock=lambda: next(t)) as log:
    ...     log.update(1, note="edmd alpha=0.9: D*/theory 1.10 +- 0.01")
    ...     log.update(1)
    >>> print(out.getvalue(), end="")
    sweep 1/2 [1.5 s]: edmd alpha=0.9: D*/theory 1.10 +- 0.01
    sweep: 2/2 in 3.0 s
    """

    def __init__(self, total: int, *, desc: str, initial: int = 0, unit: str = "it",
                 file: IO[str], clock: Any = time.monotonic) -> None:
        self.total, self.n, self.desc, self.unit = int(total), int(initial), desc, unit
        self._file, self._clock = file, clock
        self._t0 = clock()
        self._initial = int(initial)
        self._closed = False
        self._noted = False

    def _write(self, line: str) -> None:
        self._file.write(line + "\n")
        self._file.flush()

    def update(self, n: int = 1, note: str | None = None) -> None:
        self.n += n
        if note:
            self._noted = True
            self._write(f"{self.desc} {self.n}/{self.total} "
                        f"[{seconds(self._clock() - self._t0)}]: {note}")

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self.n == self._initial and self.n < self.total:
            return  # nothing was done here (an immediate interruption): no line
        if self.total == 1 and self._noted:
            return  # the one step's note said it all
        stopped = " (stopped)" if self.n < self.total else ""
        unit = "" if self.unit == "it" else f" {self.unit}s"
        self._write(f"{self.desc}: {self.n}/{self.total}{unit} in "
                    f"{seconds(self._clock() - self._t0)}{stopped}")

    def __enter__(self) -> LogLines:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class _Bar:
    """tqdm with ``update(n, note=...)``: on a terminal the note is the bar's postfix."""

    def __init__(self, bar: Any) -> None:
        self._bar = bar

    def update(self, n: int = 1, note: str | None = None) -> None:
        if note:
            self._bar.set_postfix_str(note, refresh=False)
        self._bar.update(n)

    def close(self) -> None:
        self._bar.close()

    def __getattr__(self, name: str) -> Any:  # n, total, disable, ... of the tqdm bar
        return getattr(self._bar, name)

    def __enter__(self) -> _Bar:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class _Off:
    """The bar of ``enabled=False``: counts, draws nothing (as a disabled tqdm bar)."""

    disable = True

    def __init__(self, total: int, initial: int = 0) -> None:
        self.total, self.n = int(total), int(initial)

    def update(self, n: int = 1, note: str | None = None) -> None:
        self.n += n

    def close(self) -> None:
        pass

    def __enter__(self) -> _Off:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def progress_bar(total: int, *, desc: str, initial: int = 0, unit: str = "it",
                 enabled: bool = True, file: IO[str] | None = None) -> Any:
    """Progress over ``total`` steps: a tqdm bar on a live stream, :class:`LogLines` on
    any other, nothing unless ``enabled``.

    ``file`` defaults to ``sys.stderr`` looked up at call time (so a redirected stderr
    counts). The returned object has ``update(n=1, note=None)``, ``close`` and the context
    protocol; ``note`` names what just finished and its headline number.
    """
    if not enabled:  # nothing is drawn: no tqdm import (0.02 s of every quiet run)
        return _Off(total, initial)
    from tqdm.auto import tqdm

    stream = sys.stderr if file is None else file
    if not interactive(stream):
        return LogLines(total, desc=desc, initial=initial, unit=unit, file=stream)
    return _Bar(tqdm(total=total, initial=initial, desc=desc, unit=unit, file=stream))
