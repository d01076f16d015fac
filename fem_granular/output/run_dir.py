"""The run folder: everything is written into DIR.partial and renamed to DIR only on success.

A failed or interrupted run therefore never leaves a folder that looks complete: it leaves
DIR.partial (with FAILED.txt when the failure was caught, INCOMPLETE.txt when it stopped with a
checkpoint), and an earlier complete DIR is kept until the new run has finished.

The program deletes or replaces only what it wrote: every run folder carries the marker file
``.fem-granular-run``, which also holds the folder's manifest (every file name the run wrote, kept
up to date as it writes, and completed when it finishes, fails or stops). An existing DIR or
DIR.partial without the marker (a user's folder, the current directory, a file), or with anything
the manifest does not list (a user's notes beside the results), is refused before any work
(:class:`OutputPathError`, exit 2), naming those files: nothing of the user's is ever deleted. The
marker of a running run is locked (``flock``), so a second run into the same folder is refused and
named the holder; the lock dies with its process, so a killed run's DIR.partial can be run again or
resumed.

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
import logging
import math
import os
import platform
import shutil
import sys
from pathlib import Path

from mpi4py import MPI

from fem_granular.case import CaseError
from fem_granular.errors import FemGranularError

log = logging.getLogger(__name__)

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


class OutputWriteError(FemGranularError):
    """A result file that could not be written (a full disk, a quota, a file size limit): exit 3;
    the partial file is removed, earlier files (the last good checkpoint) are kept."""


def writing(path, write):
    """Run ``write(tmp)`` into ``path``'s temporary name, then rename it into place. On an OSError
    (ENOSPC, EDQUOT, EFBIG, ...) the temporary file is removed and :class:`OutputWriteError` raised."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    except OSError as error:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
        raise OutputWriteError(f"cannot write {path} ({_why(error)})") from None


def no_room(path, needed):
    """Why ``needed`` more bytes cannot be written to ``path`` (grown or created), or None: the free space
    of its file system, and the process's file size limit (RLIMIT_FSIZE)."""
    import resource

    path = Path(path)
    try:
        stats = os.statvfs(path.parent)
        size = path.stat().st_size if path.exists() else 0
    except OSError as error:
        return f"cannot look at {path.parent} ({_why(error)})"
    free = stats.f_bavail * stats.f_frsize
    if free < needed:
        return f"{free:,} bytes free on the disk of {path.parent}, the next write needs about {needed:,}"
    limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    if limit != resource.RLIM_INFINITY and size + needed > limit:
        return f"the file size limit (ulimit -f) is {limit:,} bytes; {path.name} would grow to about {size + needed:,}"
    return None


def on_rank0(comm, write, kind=None):
    """Rank 0 runs ``write()``; its error of class ``kind`` (default OutputWriteError: a full disk) is
    raised on every rank. Collective."""
    kind = kind or OutputWriteError
    error = None
    if comm.rank == 0:
        try:
            write()
        except kind as caught:
            error = str(caught)
    if comm.size > 1:
        error = comm.bcast(error, root=0)
    if error is not None:
        raise kind(error)


def atomic_write_text(path, text):
    writing(path, lambda tmp: tmp.write_text(text))


def is_run_folder(folder):
    """A folder this program wrote: it holds the marker. (A summary.json alone proves nothing: a user
    may copy one anywhere.)"""
    folder = Path(folder)
    return folder.is_dir() and not folder.is_symlink() and (folder / MARKER).is_file()


def _marker_info(folder):
    try:
        info = json.loads((Path(folder) / MARKER).read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return {}
    return info if isinstance(info, dict) else {}


def manifest(folder):
    """The names the run in ``folder`` wrote (relative paths; a name ending in '/' is a whole subtree),
    or None when its marker holds no manifest."""
    files = _marker_info(folder).get("files")
    if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
        return None
    return set(files)


def _owned(name, files):
    """Whether the relative path ``name`` is in the manifest ``files``: listed, the temporary file
    of a listed name (a write cut short), or inside a listed subtree."""
    if name in files or name == MARKER or (name.endswith(".tmp") and name[:-4] in files):
        return True
    parts = name.split("/")
    return any("/".join(parts[:k]) + "/" in files for k in range(1, len(parts)))


def foreign_files(folder, limit=20):
    """What in a run folder its manifest does not list (the user's files and folders), up to ``limit``
    names; a run folder nested in it (a sweep's points) is checked against its own manifest. A folder
    whose marker holds no manifest counts as wholly foreign ([its name + '/'])."""
    folder = Path(folder)
    files = manifest(folder)
    if files is None:
        return ["(no manifest in its marker: written by an older fem_granular?)"]
    found = []
    for root, dirs, names in os.walk(folder):
        here = Path(root)
        rel = here.relative_to(folder).as_posix()
        prefix = "" if rel == "." else rel + "/"
        for d in list(dirs):
            sub = here / d
            if (sub / MARKER).is_file() and not sub.is_symlink():  # a nested run: its own manifest decides
                dirs.remove(d)
                found += [f"{prefix}{d}/{name}" for name in foreign_files(sub, limit)]
            elif not _owned(prefix + d + "/", files) and not any(_owned(prefix + d + "/" + n, files)
                                                                for n in _names_below(sub)):
                dirs.remove(d)  # a folder holding nothing of ours: the user's, whole
                found.append(prefix + d + "/")
        found += [prefix + name for name in names if not _owned(prefix + name, files)]
        if len(found) >= limit:
            break
    return sorted(found)[:limit]


def _names_below(folder):
    for root, _, names in os.walk(folder):
        rel = Path(root).relative_to(folder).as_posix()
        for name in names:
            yield name if rel == "." else f"{rel}/{name}"


def _remove_own(folder):
    """Delete a run folder the manifest accounts for whole (checked by the caller), nested runs included."""
    shutil.rmtree(folder)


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


def _check_replaceable(folder, label):
    """Refuse (OutputPathError) to replace a folder that is not a run of ours, or that holds anything
    its manifest does not list."""
    if not is_run_folder(folder):
        raise OutputPathError(f"{label}: exists and is not a fem-granular run folder (no {MARKER}); it is never "
                              "replaced: choose another --output or move it away")
    extra = foreign_files(folder)
    if extra:
        raise OutputPathError(f"{label}: holds files this program did not write ({', '.join(extra[:5])}"
                              f"{', ...' if len(extra) > 5 else ''}); they are never deleted: move them out, or "
                              "choose another --output")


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
        if not self.final.name:
            raise OutputPathError(f"output folder {os.fspath(final)!r}: the root of the file system; choose a folder "
                                  "of its own (e.g. --output results/NAME)")
        self.staging = self.final.with_name(self.final.name + ".partial")
        self.resumed_from = Path(resume_from).resolve() if resume_from is not None else None
        self.restart_info = None  # set by the checkpoint a restart loads
        self._fd = None
        self._files, self._info = set(), {}  # (rank 0) the manifest, and the marker's lock information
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
        if final.is_dir() and any(final.iterdir()):
            _check_replaceable(final, label)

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
                _check_replaceable(staging, str(staging))
                _remove_own(staging)  # a killed or failed earlier run of ours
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
        self._files = manifest(staging) or set()  # a restart's folder keeps what its earlier segments wrote
        self._info = {"program": "fem_granular", "pid": os.getpid(), "host": platform.node(),
                      "started": datetime.datetime.now().isoformat(timespec="seconds"), "command": sys.argv}
        self._write_marker()

    def _write_marker(self):
        """Rank 0: the marker's lock information and the manifest, rewritten in place."""
        data = (json.dumps({**self._info, "files": sorted(self._files)}) + "\n").encode()
        try:
            os.ftruncate(self._fd, 0)
            os.pwrite(self._fd, data, 0)
        except OSError as error:  # (a full disk: the run fails on its next write anyway)
            raise OutputWriteError(f"cannot write {self.staging / MARKER} ({_why(error)})") from None

    def own(self, name):
        """Record ``name`` (relative to the folder; 'sub/' for a whole subtree) as written by this run."""
        if self.comm.rank != 0 or self._fd is None or name in self._files:
            return
        self._files.add(name)
        if name.endswith(".xdmf"):  # dolfinx writes the data beside it
            self._files.add(name[: -len(".xdmf")] + ".h5")
        self._write_marker()

    def _own_everything(self):
        """Rank 0, at the end: whatever the staging folder holds now, this run wrote (nested runs aside)."""
        if self.comm.rank != 0 or self._fd is None:
            return
        for name in _names_below(self.staging):
            parts = name.split("/")
            nested = any((self.staging.joinpath(*parts[:k]) / MARKER).is_file() for k in range(1, len(parts)))
            if not nested and name != MARKER:
                self._files.add(name)
        self._write_marker()

    # ---- writing ----
    def path(self, name):
        """Where a file of this run goes while it runs (collective writers use it on every rank)."""
        path = self.staging / name
        if not _inside(Path(os.path.normpath(path)), self.staging) or Path(os.path.normpath(path)) == self.staging:
            raise OutputPathError(f"{name!r}: not a file name inside the run folder {self.staging}")
        self.own(Path(os.path.normpath(path)).relative_to(self.staging).as_posix())
        return path

    def write_json(self, name, data):
        bad = non_finite_keys(data)
        if bad:
            raise NonFiniteResult(f"{name}: non-finite values at {', '.join(bad[:8])}"
                                  + (f" (and {len(bad) - 8} more)" if len(bad) > 8 else ""))
        on_rank0(self.comm, lambda: atomic_write_text(self.path(name), json.dumps(_clean(data), indent=2) + "\n"))

    def write_text(self, name, text):
        on_rank0(self.comm, lambda: atomic_write_text(self.path(name), text))

    def write_csv(self, name, columns):
        """``columns``: dict name -> sequence of equal length (rank 0's data)."""
        names = list(columns)
        length = len(columns[names[0]]) if names else 0

        def write(tmp):
            with open(tmp, "w", newline="") as handle:
                writer = csv.writer(handle)
                writer.writerow(names)
                for i in range(length):
                    writer.writerow([_format(columns[n][i]) for n in names])

        on_rank0(self.comm, lambda: writing(self.path(name), write))

    def finish(self, summary):
        """Write summary.json last, then move the folder into place (replacing an earlier run of
        ours only). A summary with a non-finite number raises :class:`NonFiniteResult` instead."""
        self.write_json("summary.json", summary)
        self.comm.barrier()
        on_rank0(self.comm, self._own_everything)
        on_rank0(self.comm, self._move_into_place, OutputPathError)
        return self.final

    def _move_into_place(self):
        for name in MARKERS:  # left by an earlier segment of a restarted run
            self.path(name).unlink(missing_ok=True)
        final = self.final
        old = None
        if final.exists() or final.is_symlink():
            if final.is_symlink() or not final.is_dir() or (any(final.iterdir()) and
                                                              (not is_run_folder(final) or foreign_files(final))):
                raise OutputPathError(f"output folder {final}: something that is not of a fem-granular run appeared "
                                      f"there during the run; it is kept, and the results are in {self.staging}")
            old = final.with_name(f".{final.name}.replaced-{os.getpid()}")
            os.replace(final, old)
        os.replace(self.staging, final)
        if old is not None:
            _remove_own(old)
        self.release()

    def discard(self):
        """Remove the staging folder this run created (a bad case found only once the run had begun: exit 2
        writes nothing). A restart in place keeps its folder. Collective."""
        self.comm.barrier()
        if self.comm.rank == 0 and self.resumed_from != self.staging:
            if foreign_files(self.staging):  # (something a user put there while it ran: kept)
                log.warning("kept %s: it holds files this run did not write", self.staging)
            else:
                shutil.rmtree(self.staging, ignore_errors=True)
        self.release()

    def release(self):
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def fail(self, error):
        """Leave the folder as DIR.partial with the reason; never as DIR. (On a full disk FAILED.txt may
        not fit: the error is still logged and returned as the exit code.)"""
        self._leave("FAILED.txt", f"{type(error).__name__}: {error}\n")

    def interrupted(self, text):
        """Leave the folder as DIR.partial marked incomplete, saying how to resume it."""
        if self.comm.rank == 0:
            self.path("FAILED.txt").unlink(missing_ok=True)  # of an earlier segment
        self._leave("INCOMPLETE.txt", text)

    def _leave(self, name, text):
        try:
            self.write_text(name, text)
            self._own_everything()
        except OutputWriteError as error:
            log.error("%s", error)
        self.release()


def _format(value):
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, float):
        return repr(value)
    return value
