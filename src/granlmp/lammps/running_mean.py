"""The running mean of a LAMMPS fix over a whole run, carried across resumed segments.

The driver gets s (Eq. 2.22) and the contact integral from the running means of two fixes
(``fix avgv``: sqrt(2T) every ``nevery`` steps; ``fix avgc``: the contact count every
``ncontact`` steps): s = <v> step dt / l and int contacts dt = <c> step dt. A fix's mean
covers only the segment since it was defined; after a resume the earlier samples are
carried as a (sum, count) base. A fix defined at a step that is a multiple of its period
samples that step again, so the repeated sample is removed from the base once the new fix
has its own samples: the combined mean is then exactly the uninterrupted one.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["RunningMean"]


@dataclass
class RunningMean:
    """Mean of a fix sampled every ``every`` steps, over all segments of a run.

    ``step0`` is the step the fix of the current segment was defined at; ``base_sum`` and
    ``base_n`` the sum and count of the samples of the earlier segments; ``repeat_sum`` and
    ``repeat_n`` the sample the current fix repeats at ``step0`` (0 and 0 if none).

    Example::

        >>> m = RunningMean(every=2)            # a fix from step 0, sampling steps 0, 2, 4
        >>> m.mean(4, lambda: 3.0)
        (3.0, 3)
        >>> r = m.resumed(4, *m.totals(4, lambda: 3.0), repeat=3.0)  # new fix at step 4
        >>> r.mean(6, lambda: 5.0)              # it samples steps 4 (3.0 again) and 6 (7.0)
        (4.0, 4)
    """

    every: int
    step0: int = 0
    base_sum: float = 0.0
    base_n: int = 0
    repeat_sum: float = 0.0
    repeat_n: int = 0

    def fix_samples(self, step: int) -> int:
        """Samples the current fix has taken by ``step`` (0 at its first step)."""
        if step == self.step0:
            return 0
        return step // self.every - (self.step0 - 1) // self.every

    def mean(self, step: int, fix_mean: Callable[[], float]) -> tuple[float, int]:
        """Running mean and count over the whole run at ``step`` ((0, 0) if no sample).

        ``fix_mean`` reads the current fix's own mean; it is called only when the fix has
        samples (before that LAMMPS has nothing meaningful to return).
        """
        cnt = self.fix_samples(step)
        tot, n = self.base_sum, self.base_n
        if cnt == 0:
            return (tot / n if n else 0.0), n
        mean = float(fix_mean())
        if n == 0:  # first segment: the fix's own mean
            return mean, cnt
        n_all = n - self.repeat_n + cnt
        return (tot - self.repeat_sum + mean * cnt) / n_all, n_all

    def totals(self, step: int, fix_mean: Callable[[], float]) -> tuple[float, int]:
        """(sum, count) over the whole run at ``step``: what a checkpoint stores."""
        if self.fix_samples(step) == 0:  # the base of this segment is kept as is
            return self.base_sum, self.base_n
        mean, n = self.mean(step, fix_mean)
        return mean * n, n

    def resumed(self, step0: int, total: float, n: int, repeat: float | None) -> RunningMean:
        """The running mean of a new fix defined at ``step0`` after (total, n) samples.

        ``repeat`` is the value the new fix samples again at ``step0``; it is counted out
        only when ``step0`` is a multiple of the period and there were earlier samples.
        """
        out = RunningMean(every=self.every, step0=step0, base_sum=float(total), base_n=int(n))
        if repeat is not None and step0 % self.every == 0 and n > 0:
            out.repeat_sum, out.repeat_n = float(repeat), 1
        return out
