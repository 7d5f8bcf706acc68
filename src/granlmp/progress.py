"""Progress bars that are drawn on a terminal only.

A tqdm bar redraws itself with carriage returns; written into a redirected stderr (a log
file, a pipe, a batch job's output) every redraw becomes text. :func:`progress_bar`
therefore draws a bar only when asked to *and* its stream is an interactive terminal
(or a Jupyter kernel, where tqdm draws a widget); otherwise it returns a disabled bar
with the same interface, so call sites never branch.

Example
-------
>>> with progress_bar(10, desc="samples", enabled=True) as bar:   # doctest: +SKIP
...     for _ in range(10):
...         bar.update(1)
"""

from __future__ import annotations

import sys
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


def progress_bar(total: int, *, desc: str, initial: int = 0, unit: str = "it",
                 enabled: bool = True, file: IO[str] | None = None) -> Any:
    """A tqdm bar over ``total`` steps, disabled unless ``enabled`` and the stream is live.

    ``file`` defaults to ``sys.stderr`` looked up at call time (so a redirected stderr
    counts). The returned object has tqdm's ``update``/``close`` and context protocol.
    """
    from tqdm.auto import tqdm

    stream = sys.stderr if file is None else file
    return tqdm(total=total, initial=initial, desc=desc, unit=unit, file=stream,
                disable=not (enabled and interactive(stream)))
