"""SIGINT and SIGTERM during a run: a flag the solver loops read, never an exception inside PETSc.

While :data:`SIGNALS` is active (``with SIGNALS:``, the CLI holds it over a whole run) the first
SIGINT/SIGTERM only sets ``received`` and puts the default handlers back, so a second one kills the
process at once, even inside PETSc. The Python handler also replaces PETSc's own, which would print
its "Caught signal" block and exit with the signal's number.

Time stepping checks the flag after every accepted step and stops with a checkpoint
(``checkpoint.RunInterrupted``); the steady loops (pseudo-time, continuation, figure families)
check it after every step through :func:`check` and stop with :class:`SolveInterrupted`; a Newton
solve in progress ends at its next iteration (``NonlinearSolver``'s monitor asks :func:`pending`).
Every check is collective, so all ranks stop at the same point.
"""

import os
import signal
import threading

import numpy as np
from mpi4py import MPI

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class SolveInterrupted(Exception):
    """A steady solve stopped by a signal: no resumable state is kept (the CLI exits with 4)."""

    def __init__(self, reason, where):
        self.reason, self.where = reason, where
        super().__init__(f"{reason} received during {where}")


class StopSignals:
    """The stop flag. Re-entrant: every ``with`` installs the handlers again (gmsh and PETSc may have
    replaced them in C since the outer one), and the outermost puts back what was there before."""

    def __init__(self):
        self.received = None
        self.ended = False  # the command's work is done: a signal now has nothing left to stop
        self._previous = {}
        self._depth = 0

    def _handle(self, signum, frame):
        self.received = signal.Signals(signum).name
        for sig in STOP_SIGNALS:
            signal.signal(sig, signal.SIG_DFL)
        if MPI.COMM_WORLD.rank == 0 and not self.ended:
            os.write(2, f"\nfem-granular: {self.received} received: stopping at the end of this step "
                        "(send it again to abort at once)\n".encode())

    def hold(self):
        """Take the signals from now until the process exits: the command line's run and sweep, so that no
        default handler is back between their last step and the interpreter's end, where MPI finalises
        (a SIGTERM there killed the process: exit 143)."""
        self.__enter__()

    def __enter__(self):
        main = threading.current_thread() is threading.main_thread()
        if self._depth == 0:
            self.received = None
            if main:
                self._previous = {sig: signal.signal(sig, self._handle) for sig in STOP_SIGNALS}
        elif main and self.received is None:  # (after a first signal the default stays, so a second one kills)
            for sig in STOP_SIGNALS:
                signal.signal(sig, self._handle)
        self._depth += 1
        return self

    def __exit__(self, *exc):
        self._depth -= 1
        if self._depth == 0:
            for sig, handler in self._previous.items():
                signal.signal(sig, handler)
            self._previous = {}


SIGNALS = StopSignals()


def pending(comm):
    """The signal any rank received (its name), or None. Collective."""
    local = np.array([1.0 if SIGNALS.received else 0.0])
    flag = np.empty_like(local)
    comm.Allreduce(local, flag, op=MPI.MAX)
    if not flag[0]:
        return None
    return next((name for name in comm.allgather(SIGNALS.received) if name), "signal")


def check(comm, where):
    """Raise :class:`SolveInterrupted` on every rank when any rank received a stop signal. Collective."""
    reason = pending(comm)
    if reason is not None:
        raise SolveInterrupted(reason, where)
