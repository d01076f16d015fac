"""Task-parallel runs: COMM_WORLD split into groups of K ranks, each running whole points on its own
communicator, the points handed out as groups become free.

Most of the project's work is many independent runs (a sweep, a gate, a stability map), and a 2D
point of 40k dofs gains little from more ranks than a few (MUMPS: 1.4x on two). ``mpirun -n N ...
--ranks-per-point K`` therefore runs N/K points at a time. The next point comes from a counter in an
MPI-3 window on world rank 0 (``MPI_Fetch_and_op`` and a flush in one ``lock_all`` epoch: no rank serves
requests, so every rank, rank 0 too, computes), largest estimated first, so that the long points do not
start last.
The results are gathered on world rank 0 in the points' own order, identical to a serial run's: each
point is solved on its own communicator whatever the others do.
"""

import math
import time

import numpy as np
from mpi4py import MPI

from fem_granular.case import CaseError

_NEXT, _DONE, _STOPPED = 0, 1, 2  # the window's counters: points handed out, finished, groups that stopped


def check_ranks_per_point(ranks_per_point, comm=MPI.COMM_WORLD):
    """Refuse (CaseError) a group size that does not divide the ranks."""
    if ranks_per_point is None:
        return comm.size
    if ranks_per_point < 1 or comm.size % ranks_per_point:
        raise CaseError(f"--ranks-per-point {ranks_per_point}: must divide the {comm.size} MPI ranks (1, "
                        f"{', '.join(str(k) for k in range(2, comm.size + 1) if comm.size % k == 0)})")
    return ranks_per_point


class Groups:
    """The world split into groups of ``ranks_per_point`` (default: one group of all ranks). Collective.

    ``comm`` is this rank's group, ``count`` the number of groups, ``index`` this group's, and
    ``per_node`` how many groups share this rank's node (their memory is shared: the size guard gives
    each its part)."""

    def __init__(self, ranks_per_point=None, world=MPI.COMM_WORLD):
        k = check_ranks_per_point(ranks_per_point, world)
        self.world = world
        self.count = world.size // k
        self.index = world.rank // k
        self.comm = world.Split(self.index, world.rank) if self.count > 1 else world
        node = world.Split_type(MPI.COMM_TYPE_SHARED)
        self.per_node = max(1, len(set(node.allgather(self.index))))
        node.Free()

    @property
    def leader(self):
        return self.comm.rank == 0

    def map(self, items, work, cost=None, stop=None, progress=None):
        """``work(item, comm)`` for every item, collectively on a group's communicator, the items handed
        out largest ``cost(item)`` first as groups become free. ``stop(result)`` True ends this group's
        share after that item (a signal), and every other group's after its current one; the items no group
        took are absent. ``progress(done, running,
        left, eta_s)`` runs on world rank 0 after each item it finished. Returns, on world rank 0, the
        list of (item index, result) in the items' order; None elsewhere. Collective on the world."""
        order = sorted(range(len(items)), key=lambda i: -(cost(items[i]) if cost else 0.0))  # (stable)
        if self.count == 1:
            return self._map_alone(items, order, work, stop, progress)
        window = MPI.Win.Allocate(3 * 8 if self.world.rank == 0 else 0, 8, comm=self.world)
        if self.world.rank == 0:
            window.Lock(0, MPI.LOCK_EXCLUSIVE)
            window.Put(np.zeros(3, dtype=np.int64), 0)
            window.Unlock(0)
        self.world.Barrier()
        window.Lock_all()  # one passive epoch for the whole map: each access is an atomic and a flush
        mine, start = [], time.perf_counter()
        try:
            while True:
                taken = None
                if self.leader:
                    stopped = self._add(window, _STOPPED, 0)
                    taken = len(items) if stopped else self._add(window, _NEXT, 1)
                taken = self.comm.bcast(taken, root=0)
                if taken >= len(items):
                    break
                index = order[taken]
                result = work(items[index], self.comm)
                mine.append((index, result))
                halt = stop is not None and self.comm.bcast(bool(stop(result)) if self.leader else None, root=0)
                if halt:  # (a stopped point is not done: no progress line for it)
                    if self.leader:
                        self._add(window, _STOPPED, 1)
                    break
                done = self._add(window, _DONE, 1) + 1 if self.leader else None
                if self.world.rank == 0 and progress is not None:
                    handed = min(self._add(window, _NEXT, 0), len(items))  # (adding 0: a read)
                    progress(done, handed - done, len(items) - handed, _eta(start, done, len(items)))
        finally:
            window.Unlock_all()
            self.world.Barrier()  # (every group has stopped taking before the window goes)
            window.Free()
        gathered = self.world.gather(mine if self.leader else [], root=0)
        if self.world.rank != 0:
            return None
        return sorted((pair for part in gathered for pair in part), key=lambda pair: pair[0])

    def _map_alone(self, items, order, work, stop, progress):
        """One group (a serial run, or all ranks on every point): the same order, no window."""
        out, start = [], time.perf_counter()
        for done, index in enumerate(order, start=1):
            result = work(items[index], self.comm)
            out.append((index, result))
            if stop is not None and stop(result):
                break
            if self.world.rank == 0 and progress is not None:
                progress(done, 0, len(items) - done, _eta(start, done, len(items)))
        return sorted(out, key=lambda pair: pair[0]) if self.world.rank == 0 else None

    @staticmethod
    def _add(window, counter, value):
        """Atomically add ``value`` to a counter of world rank 0's window; returns the value before. Inside
        the map's lock_all epoch: a lock per access would wait for rank 0 to enter MPI (measured with MPICH:
        a group idle for the whole of rank 0's point), an atomic and a flush do not."""
        old = np.zeros(1, dtype=np.int64)
        window.Fetch_and_op(np.array([value], dtype=np.int64), old, 0, counter, MPI.SUM)
        window.Flush(0)
        return int(old[0])

    def free(self):
        if self.comm is not self.world:
            self.comm.Free()


def _eta(start, done, total):
    """Seconds left at the mean pace so far (nan before the first item)."""
    if not done:
        return math.nan
    return (time.perf_counter() - start) / done * (total - done)
