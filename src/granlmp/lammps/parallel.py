"""MPI ranks and deferred interrupts for the in-process LAMMPS driver.

Under ``mpiexec -n P python ...`` every rank runs the same Python driver on its own LAMMPS
instance (one domain-decomposed simulation on MPI_COMM_WORLD). The driver keeps the ranks
in lock step: every LAMMPS command and every gather is issued by all ranks, and every
decision that could differ between ranks (wall-clock chunk lengths, periodic checkpoints,
a signal that reached only some ranks) is taken on rank 0 and broadcast, or reduced.

:class:`DeferredSignals` turns SIGINT/SIGTERM into a flag while LAMMPS runs: the driver
polls it between chunks of at most ~1 s, writes a checkpoint at that consistent point and
only then calls the original handler (which raises KeyboardInterrupt for Ctrl-C and for
the SIGTERM handler of ``granlmp.cli``).
"""

from __future__ import annotations

import os
import signal
import threading
from typing import Any

__all__ = ["World", "DeferredSignals", "world_comm"]


#: Set to "1" to run LAMMPS on MPI.COMM_SELF (one LAMMPS per process, e.g. in the
#: workers of an MPI sweep) instead of domain-decomposing over COMM_WORLD.
SERIAL_ENV = "GRANLMP_LAMMPS_SERIAL"


def world_comm() -> Any:
    """mpi4py's COMM_WORLD, or None when mpi4py is not installed.

    Call after :func:`granlmp.lammps.loader.load_lammps`, so that mpi4py attaches to the
    MPI library LAMMPS links (the lammps module imports mpi4py itself when present).
    """
    try:
        from mpi4py import MPI
    except ImportError:
        return None
    if os.environ.get(SERIAL_ENV) == "1":
        # a sweep worker under mpi4py.futures: this process runs its own serial LAMMPS
        return MPI.COMM_SELF
    return MPI.COMM_WORLD


class World:
    """Rank, size and the few collectives the driver needs (no-ops on one rank)."""

    def __init__(self, comm: Any = None):
        self.comm = comm
        self.rank = int(comm.Get_rank()) if comm is not None else 0
        self.size = int(comm.Get_size()) if comm is not None else 1

    @property
    def root(self) -> bool:
        return self.rank == 0

    def bcast(self, obj: Any) -> Any:
        """Rank 0's ``obj`` on every rank."""
        if self.size == 1:
            return obj
        return self.comm.bcast(obj, root=0)

    def any(self, flag: bool) -> bool:
        """True on every rank when ``flag`` is true on some rank."""
        if self.size == 1:
            return bool(flag)
        return int(self.comm.allreduce(int(bool(flag)))) > 0

    def sum(self, x: float) -> float:
        if self.size == 1:
            return float(x)
        return float(self.comm.allreduce(float(x)))


class DeferredSignals:
    """Context manager: SIGINT/SIGTERM set a flag; :meth:`deliver` calls the old handler.

    Only signals whose current handler is a Python callable are deferred (Ctrl-C's
    default_int_handler, the CLI's SIGTERM handler); SIG_DFL / SIG_IGN are left alone, and
    nothing is installed outside the main thread (signal.signal would fail there).
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self, world: World):
        self.world = world
        self.pending: int | None = None
        self.orig: dict[int, Any] = {}

    def _handler(self, signum: int, frame: Any) -> None:
        if self.pending is None:
            self.pending = signum

    def __enter__(self) -> DeferredSignals:
        if threading.current_thread() is threading.main_thread():
            for sig in self.SIGNALS:
                h = signal.getsignal(sig)
                if callable(h):
                    self.orig[sig] = h
                    signal.signal(sig, self._handler)
        return self

    def restore(self) -> None:
        for sig, h in self.orig.items():
            signal.signal(sig, h)
        self.orig = {}

    def __exit__(self, exc_type: Any, *exc: Any) -> None:
        if exc_type is None and self.poll():
            self.deliver()  # a signal during the last steps: honour it now
        self.restore()

    def poll(self) -> bool:
        """Collective: has any rank received a deferred signal?"""
        return self.world.any(self.pending is not None)

    def deliver(self) -> None:
        """Restore the handlers and run the original one (normally raises KeyboardInterrupt).

        On a rank that got no signal itself (MPI), KeyboardInterrupt is raised directly.
        If the original handler returns, the run simply continues (handlers re-deferred).
        """
        sig = self.pending
        orig = dict(self.orig)
        self.restore()
        self.pending = None
        h = orig.get(sig) if sig is not None else None
        if h is None:
            raise KeyboardInterrupt
        h(sig, None)
        self.__enter__()  # the handler did not stop us: keep deferring
