"""The run folder: everything is written into DIR.partial and renamed to DIR only on success.

A failed or interrupted run therefore never leaves a folder that looks complete: it leaves
DIR.partial (with FAILED.txt when the failure was caught, INCOMPLETE.txt when it stopped with a
checkpoint), and an earlier complete DIR is kept until the new run has finished.

The program deletes or replaces only what it wrote: every run folder carries the marker file
``.fem-granular-run``, and an existing DIR or DIR.partial without it (a user's folder, the current
directory, a file) is refused before any work (:class:`OutputPathError`, exit 2). The marker of a
running run is locked (``flock``), so a second run into the same folder is refused and named the
holder; the lock dies with its process, so a killed run's DIR.partial can be run again or resumed.

A restart (``resume_from``) continues in the folder it resumes: DIR.partial in place, or a copy
of it (or of a finished DIR) in the new staging folder.

Collective: every rank constructs it with the same path; rank 0 touches the disk and every rank
learns of its failure (no rank is left waiting at a barrier).
"""

import csv
import datetime
import errno
import fcntl
import json
import math
import os
import platform
import shutil
import sys
from pathlib import Path

from mpi4py import MPI

from fem_granular.case import CaseError
from fem_granular.errors import FemGranularError

MARKER = ".fem-granular-run"
MARKERS = ("FAILED.txt", "INCOMPLETE.txt")


class OutputPathError(CaseError):
    """An output folder the program may not write or replace (exit 2, nothing written)."""


class NonFiniteResult(FemGranularError):
    """A result holds NaN or infinity: the run failed (exit 3), whatever its solver said."""


def non_finite_keys(value, prefix=""):
    """Dotted keys of every non-finite float in a nested dict/list (numpy scalars included)."""
    if isinstance(value, dict):
        return [k for key, v in value.items() for k in non_finite_keys(v, f"{prefix}{key}.")]
    if isinstance(value, (list, tuple)):
        return [k for i, v in enumerate(value) for k in non_finite_keys(v, f"{prefix}{i}.")]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)) and getattr(value, "size", 1) == 1:
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return [prefix[:-1] or "value"]
    return []


def _clean(value):
    """JSON-safe copy: numpy scalars become Python numbers (non-finite ones are refused earlier)."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        value = value.item()
    return value


def atomic_write_text(path, text):
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def is_run_folder(folder):
    """A folder this program wrote: it holds the marker (or, written before the marker existed, a
    summary.json with fem_granular's provenance)."""
    folder = Path(folder)
    if not folder.is_dir() or folder.is_symlink():
        return False
    if (folder / MARKER).is_file():
        return True
    try:
        summary = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return False
    return isinstance(summary, dict) and "fem_granular" in (summary.get("provenance") or {})


def _holder(marker):
    try:
        info = json.loads(Path(marker).read_text())
        return f"pid {info.get('pid')} on {info.get('host')}, started {info.get('started')}"
    except (OSError, ValueError, UnicodeDecodeError):
        return "another process"


def _lock(marker):
    """Open and lock ``marker`` (exclusive, non-blocking); returns the descriptor or None if held."""
    fd = os.open(marker, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as error:
        os.close(fd)
        if error.errno in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
            return None
        raise
    return fd


def _why(error):
    return error.strerror or str(error)


def _inside(path, folder):
    try:
        path.relative_to(folder)
        return True
    except ValueError:
        return False


class RunDirectory:
    """Collective: every rank constructs it with the same path; files are written by rank 0."""

    def __init__(self, final, comm=MPI.COMM_WORLD, resume_from=None, protect=()):
        self.comm = comm
        if "\0" in os.fspath(final):
            raise OutputPathError(f"output folder {os.fspath(final)!r}: a path may not hold a NUL character")
        self.final = Path(os.path.abspath(final))
        self.staging = self.final.with_name(self.final.name + ".partial")
        self.resumed_from = Path(resume_from).resolve() if resume_from is not None else None
        self.restart_info = None  # set by the checkpoint a restart loads
        self._fd = None
        error = None
        if comm.rank == 0:
            try:
                self._claim([Path(p).resolve() for p in protect])
            except OutputPathError as caught:
                error = str(caught)
            except OSError as caught:  # e.g. a name too long, a folder that cannot be read
                error = f"output folder {self.final}: {_why(caught)} ({caught.filename})"
        error = comm.bcast(error, root=0)
        if error is not None:
            raise OutputPathError(error)

    # ---- claiming the folder (rank 0) ----
    def _check_final(self, protect):
        final = self.final
        label = f"output folder {final}"
        for path in (Path.cwd().resolve(), *protect):
            if _inside(path, final.resolve()):
                what = "the current directory" if path == Path.cwd().resolve() else str(path)
                raise OutputPathError(f"{label}: it holds {what}, which replacing it would delete; choose a folder "
                                      "of its own (e.g. --output results/NAME)")
        if final.is_symlink() or (final.exists() and not final.is_dir()):
            raise OutputPathError(f"{label}: exists and is not a folder; choose another --output")
        if final.is_dir() and any(final.iterdir()) and not is_run_folder(final):
            raise OutputPathError(f"{label}: exists and is not a fem-granular run folder (no {MARKER}); it is never "
                                  "replaced: choose another --output or move it away")

    def _make_parents(self):
        """Create the missing parents of the staging folder; on failure remove what was created."""
        missing = []
        parent = self.staging.parent
        while not parent.exists():
            if parent.is_symlink():  # a dangling link
                raise OutputPathError(f"output folder {self.final}: {parent} is a broken symbolic link")
            missing.append(parent)
            parent = parent.parent
        if not parent.is_dir():
            raise OutputPathError(f"output folder {self.final}: {parent} is a file, not a folder")
        created = []
        try:
            for folder in reversed(missing):
                folder.mkdir()
                created.append(folder)
        except OSError as error:
            for folder in reversed(created):
                folder.rmdir()
            raise OutputPathError(f"output folder {self.final}: cannot create {error.filename} ({_why(error)})") \
                from None
        return created

    def _claim(self, protect):
        for part in self.staging.parts[1:]:
            if len(os.fsencode(part)) > 255:
                raise OutputPathError(f"output folder {self.final}: the name {part[:40]}... is {len(part)} "
                                      "characters; at most 255 are allowed (.partial included)")
        self._check_final(protect)
        staging = self.staging
        in_place = self.resumed_from == staging
        if staging.is_symlink() or (staging.exists() and not staging.is_dir()):
            raise OutputPathError(f"{staging}: exists and is not a folder; choose another --output")
        if staging.is_dir() and not in_place:
            if not is_run_folder(staging):
                raise OutputPathError(f"{staging}: exists and is not a fem-granular run folder (no {MARKER}); it is "
                                      "never replaced: choose another --output or move it away")
            fd = _lock(staging / MARKER)
            if fd is None:
                raise OutputPathError(f"{staging}: in use by another run ({_holder(staging / MARKER)}); wait for "
                                      "it or choose another --output")
            try:
                shutil.rmtree(staging)  # a killed or failed earlier run of ours
            finally:
                os.close(fd)
        created = self._make_parents()
        try:
            if in_place:
                if not staging.is_dir():
                    raise OutputPathError(f"--restart {staging}: no such folder")
            elif self.resumed_from is None:
                staging.mkdir()
            else:
                shutil.copytree(self.resumed_from, staging, symlinks=True)
            self._fd = _lock(staging / MARKER)
        except FileExistsError:
            raise OutputPathError(f"{staging}: created by another run at the same moment; choose another "
                                  "--output") from None
        except OSError as error:
            for folder in reversed(created):
                shutil.rmtree(folder, ignore_errors=True)
            raise OutputPathError(f"output folder {self.final}: cannot create {staging} ({_why(error)})") from None
        if self._fd is None:
            raise OutputPathError(f"{staging}: in use by another run ({_holder(staging / MARKER)})")
        info = {"program": "fem_granular", "pid": os.getpid(), "host": platform.node(),
                "started": datetime.datetime.now().isoformat(timespec="seconds"), "command": sys.argv}
        os.ftruncate(self._fd, 0)
        os.pwrite(self._fd, (json.dumps(info) + "\n").encode(), 0)

    # ---- writing ----
    def path(self, name):
        """Where a file of this run goes while it runs (collective writers use it on every rank)."""
        path = self.staging / name
        if not _inside(Path(os.path.normpath(path)), self.staging) or Path(os.path.normpath(path)) == self.staging:
            raise OutputPathError(f"{name!r}: not a file name inside the run folder {self.staging}")
        return path

    def write_json(self, name, data):
        bad = non_finite_keys(data)
        if bad:
            raise NonFiniteResult(f"{name}: non-finite values at {', '.join(bad[:8])}"
                                  + (f" (and {len(bad) - 8} more)" if len(bad) > 8 else ""))
        if self.comm.rank == 0:
            atomic_write_text(self.path(name), json.dumps(_clean(data), indent=2, sort_keys=False) + "\n")

    def write_text(self, name, text):
        if self.comm.rank == 0:
            atomic_write_text(self.path(name), text)

    def write_csv(self, name, columns):
        """``columns``: dict name -> sequence of equal length (rank 0's data)."""
        if self.comm.rank != 0:
            return
        names = list(columns)
        length = len(columns[names[0]]) if names else 0
        tmp = self.path(name + ".tmp")
        with open(tmp, "w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(names)
            for i in range(length):
                writer.writerow([_format(columns[n][i]) for n in names])
        os.replace(tmp, self.path(name))

    def finish(self, summary):
        """Write summary.json last, then move the folder into place (replacing an earlier run of
        ours only). A summary with a non-finite number raises :class:`NonFiniteResult` instead."""
        self.write_json("summary.json", summary)
        self.comm.barrier()
        error = None
        if self.comm.rank == 0:
            try:
                self._move_into_place()
            except OutputPathError as caught:
                error = str(caught)
        error = self.comm.bcast(error, root=0)
        if error is not None:
            raise OutputPathError(error)
        return self.final

    def _move_into_place(self):
        for name in MARKERS:  # left by an earlier segment of a restarted run
            self.path(name).unlink(missing_ok=True)
        final = self.final
        old = None
        if final.exists() or final.is_symlink():
            if final.is_symlink() or not final.is_dir() or (any(final.iterdir()) and not is_run_folder(final)):
                raise OutputPathError(f"output folder {final}: something that is not a fem-granular run appeared "
                                      f"there during the run; it is kept, and the results are in {self.staging}")
            old = final.with_name(f".{final.name}.replaced-{os.getpid()}")
            os.replace(final, old)
        os.replace(self.staging, final)
        if old is not None:
            shutil.rmtree(old)
        self.release()

    def discard(self):
        """Remove the staging folder this run created (a bad case found only once the run had begun: exit 2
        writes nothing). A restart in place keeps its folder. Collective."""
        self.comm.barrier()
        if self.comm.rank == 0 and self.resumed_from != self.staging:
            shutil.rmtree(self.staging, ignore_errors=True)
        self.release()

    def release(self):
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def fail(self, error):
        """Leave the folder as DIR.partial with the reason; never as DIR."""
        self.write_text("FAILED.txt", f"{type(error).__name__}: {error}\n")
        self.release()

    def interrupted(self, text):
        """Leave the folder as DIR.partial marked incomplete, saying how to resume it."""
        if self.comm.rank == 0:
            self.path("FAILED.txt").unlink(missing_ok=True)  # of an earlier segment
        self.write_text("INCOMPLETE.txt", text)
        self.release()


def _format(value):
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, float):
        return repr(value)
    return value
