"""Rank-0 logging and the progress line of long runs."""

import logging
import math
import sys
import time

from mpi4py import MPI


class _RankZeroFilter(logging.Filter):
    def __init__(self, comm):
        super().__init__()
        self.rank = comm.rank

    def filter(self, record):
        return self.rank == 0


def setup_logging(level="INFO", logfile=None, comm=None):
    """Log to stderr from world rank 0 only, and to ``logfile`` from rank 0 of the run's ``comm`` (default
    the world: a sweep's group writes its own point's log); other ranks stay silent."""
    comm = comm or MPI.COMM_WORLD
    root = logging.getLogger("fem_granular")
    root.setLevel(getattr(logging, str(level).upper()))
    for handler in list(root.handlers):
        if getattr(handler, "_fg", False):
            root.removeHandler(handler)
            handler.close()
    handlers = [(logging.StreamHandler(sys.stderr), MPI.COMM_WORLD)]
    if logfile is not None and comm.rank == 0:
        handlers.append((logging.FileHandler(logfile), comm))
    for handler, ranks in handlers:
        handler._fg = True
        handler.addFilter(_RankZeroFilter(ranks))
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname).1s %(message)s", "%H:%M:%S"))
        root.addHandler(handler)
    root.propagate = False
    return root


class Progress:
    """One line per step: step, t of t_end with the share done, dt, Newton iterations, wall time and the
    time left (rank 0 via the logger). ``t_end``: a time march's end; without it, a pseudo-time march's
    ``residual=`` and ``tolerance=`` give the share done on a log scale (|R| from its first value down to
    the tolerance). The time left is the wall time so far over the share done."""

    def __init__(self, logger, label, every=1, t_end=None):
        self.logger = logger
        self.label = label
        self.every = max(1, every)
        self.t_end = t_end
        self.start = time.perf_counter()
        self._t0 = None
        self._r0 = None

    def reset(self):
        """A new march starts (a pseudo-time stage): its share and time left count from here."""
        self.start, self._t0, self._r0 = time.perf_counter(), None, None

    def share(self, t=None, residual=None, tolerance=None):
        """The fraction of the march done (None when it cannot be told)."""
        if self.t_end and t is not None:
            if self._t0 is None:  # (a restart starts at its checkpoint's t)
                self._t0 = 0.0 if self.t_end > 0 else t
            return min(max((t - self._t0) / (self.t_end - self._t0), 0.0), 1.0) if self.t_end > self._t0 else None
        if residual is not None and tolerance and residual > 0:
            if self._r0 is None:
                self._r0 = residual
            span = math.log(self._r0 / tolerance) if self._r0 > tolerance else 0.0
            return min(max(math.log(self._r0 / residual) / span, 0.0), 1.0) if span > 0 else None
        return None

    def __call__(self, step, newton, t=None, dt=None, extra="", residual=None, tolerance=None):
        share = self.share(t, residual, tolerance)  # (every step: the first value sets the scale)
        if step % self.every:
            return
        wall = time.perf_counter() - self.start
        parts = [f"{self.label} step {step:5d}"]
        if t is not None:
            parts.append(f"t={t:.5g}" + (f"/{self.t_end:.4g}" if self.t_end else ""))
        if share is not None:
            parts.append(f"{100 * share:3.0f}%")
        if dt is not None:
            parts.append(f"dt={dt:.3g}")
        parts.append(f"newton={newton}")
        parts.append(f"wall={wall:.2f}s")
        if share:
            parts.append(f"left~{format_seconds(wall * (1 - share) / share)}")
        if extra:
            parts.append(extra)
        self.logger.info("  ".join(parts))


def points_progress(emit, label, total, noun="points"):
    """The callback ``progress(done, running, left, eta_s)`` of ``parallel.Groups.map``: one line through
    ``emit`` ("LABEL: 3 of 8 points done, 2 running, 3 left, time left ~4 min")."""

    def progress(done, running, left, eta):
        emit(f"{label}: {done} of {total} {noun} done" + (f", {running} running" if running else "")
             + f", {left} left, time left ~{format_seconds(eta)}")

    return progress


def format_seconds(seconds):
    """'40 s', '12 min', '1.5 h' ('?' when not finite)."""
    if not math.isfinite(seconds):
        return "?"
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"
