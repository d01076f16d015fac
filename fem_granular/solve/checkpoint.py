"""Checkpoints of time-dependent runs, independent of the number of ranks (the stop flag is solve.stop).

A checkpoint is one file, ``DIR.partial/checkpoint/step_NNNNNNN.npz``, written by rank 0 into a
temporary name and renamed, so a kill while writing leaves the previous checkpoint valid. It holds

- the stepper's state (t, step, the next dt, dt_previous, counters, ``steps_kept``);
- dolfinx Functions (the time history u, u_n, u_nm1 and any other the scene adds), stored per
  leaf sub-space (the collapsed sub-spaces of a mixed space, with their block size) as the values
  at the dof coordinates. A restart rebuilds the mesh from the case and matches the coordinates,
  so it may run on any number of ranks;
- the scene's extras (diagnostics rows, marker arrays, ...), rank-independent arrays or JSON;
- the resolved case and the provenance, so that a restart with a case that differs in anything
  but ``restart_may_change`` (end time, output, checkpoint settings) is refused before it starts.

XDMF frames are stored the same way, one file per frame (``checkpoint/frames/``, written once), so
a restarted run rewrites ``fields.xdmf`` whole: the finished folder holds one series, as if it had
never stopped.

SIGINT and SIGTERM only set a flag (``solve.stop``); after each accepted step all ranks agree on
it (one reduction), a checkpoint is written and :class:`RunInterrupted` ends the run. The first
signal puts the default handlers back, so a second one kills the process at once.
"""

import itertools
import json
import logging
import os
import re
import sys
import time
import zipfile
from pathlib import Path

from typing import Literal, Optional

import numpy as np
from mpi4py import MPI
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from fem_granular.case import CaseError
from fem_granular.case.blocks import RESULT_NEUTRAL
from fem_granular.output.run_dir import OutputWriteError, on_rank0, writing
from fem_granular.solve.stop import SIGNALS
from fem_granular.solve.transfer import leaves

log = logging.getLogger(__name__)

FORMAT = 1
_NAME = re.compile(r"^step_(\d+)\.npz$")


class CheckpointError(CaseError):
    """A checkpoint that cannot serve this run (missing, another case, another mesh): exit 2."""


class RunInterrupted(Exception):
    """The run stopped at a step boundary after writing a checkpoint (a signal or a segment limit)."""

    def __init__(self, reason, step, t, path):
        self.reason, self.step, self.t, self.path = reason, step, t, Path(path)
        super().__init__(f"{reason}: stopped after step {step} at t = {t:.6g} with checkpoint {self.path.name}")


# ---- rank-independent Functions --------------------------------------------------------------

def match_points(saved, wanted, tol):
    """Index into ``saved`` of each row of ``wanted`` (equal within ``tol``); -1 where none is.

    Points are binned on a grid of spacing 4 tol and compared with the saved points of the
    3^d neighbouring bins, so round-off in the coordinates never splits a pair.
    """
    dim = saved.shape[1]
    found = np.full(len(wanted), -1, dtype=np.int64)
    if not len(wanted):
        return found
    origin = np.minimum(saved.min(axis=0), wanted.min(axis=0))
    spacing = 4.0 * tol
    saved_bins = np.floor((saved - origin) / spacing).astype(np.int64)
    wanted_bins = np.floor((wanted - origin) / spacing).astype(np.int64)
    if len(np.unique(saved_bins, axis=0)) != len(saved):
        raise CheckpointError("checkpoint: two stored dof coordinates coincide; cannot match them by position")
    best = np.full(len(wanted), np.inf)
    for offset in itertools.product((-1, 0, 1), repeat=dim):
        _, inverse = np.unique(np.concatenate([saved_bins, wanted_bins + np.array(offset)]), axis=0,
                               return_inverse=True)
        inverse = inverse.reshape(-1)
        owner = np.full(inverse.max() + 1, -1, dtype=np.int64)
        owner[inverse[: len(saved)]] = np.arange(len(saved))
        candidate = owner[inverse[len(saved):]]
        hit = np.flatnonzero(candidate >= 0)
        distance = np.linalg.norm(saved[candidate[hit]] - wanted[hit], axis=1)
        better = distance < best[hit]
        best[hit[better]] = distance[better]
        found[hit[better]] = candidate[hit[better]]
    found[best > tol] = -1
    return found


class FunctionStore:
    """Values of Functions at their dof coordinates, gathered on rank 0, and back on any partition.

    Coordinates are stored once per function space (u, u_n and u_nm1 share them).
    """

    def __init__(self, comm):
        self.comm = comm
        self._leaves = {}

    def leaves(self, V):
        key = id(V)
        if key not in self._leaves:
            self._leaves[key] = (V, leaves(V))  # keep V alive so its id stays unique
        return self._leaves[key][1]

    def gather(self, functions, prefix):
        """{name: Function} as arrays (on rank 0; {} elsewhere): per function its space number and, per
        leaf k, the values (nodes x block size); per space and leaf the node coordinates."""
        out, spaces = {}, []
        root = self.comm.rank == 0
        for name, f in functions.items():
            V = f.function_space
            new = not any(V is W for W in spaces)
            if new:
                spaces.append(V)
            index = next(i for i, W in enumerate(spaces) if V is W)
            gdim = V.mesh.geometry.dim
            for k, (leaf, dofs) in enumerate(self.leaves(V)):
                owned, bs = leaf.dofmap.index_map.size_local, leaf.dofmap.index_map_bs
                if new:
                    xs = self.comm.gather(leaf.tabulate_dof_coordinates()[:owned, :gdim], root=0)
                    if root:
                        out[f"{prefix}space{index}.{k}.x"] = np.concatenate(xs)
                vs = self.comm.gather(f.x.array[dofs[: owned * bs]].reshape(owned, bs), root=0)
                if root:
                    out[f"{prefix}{name}.{k}.v"] = np.concatenate(vs)
            if root:
                out[f"{prefix}{name}.space"] = np.array(index)
        return out

    def scatter(self, functions, arrays, prefix, label):
        """Set every local dof (ghosts included) of the Functions ``{name: f}`` from :meth:`gather`'s arrays."""
        matches = {}
        for name, f in functions.items():
            if f"{prefix}{name}.space" not in arrays:
                raise CheckpointError(f"{label}: no field {name!r} in it (written by another set-up)")
            index = int(arrays[f"{prefix}{name}.space"])
            V = f.function_space
            for k, (leaf, dofs) in enumerate(self.leaves(V)):
                values = arrays.get(f"{prefix}{name}.{k}.v")
                bs = leaf.dofmap.index_map_bs
                if values is None or values.shape != (leaf.dofmap.index_map.size_global, bs):
                    found = "nothing" if values is None else f"{values.shape[0]} nodes x {values.shape[1]}"
                    raise CheckpointError(
                        f"{label}: {name} (sub-space {k}) holds {found}, this run's mesh "
                        f"{leaf.dofmap.index_map.size_global} x {bs}: the mesh is not the checkpoint's")
                if (index, k) not in matches:
                    saved = arrays[f"{prefix}space{index}.{k}.x"]
                    scale = max(float(np.ptp(saved, axis=0).max(initial=0.0)), 1.0)
                    match = match_points(saved, leaf.tabulate_dof_coordinates()[:, : V.mesh.geometry.dim],
                                         1e-9 * scale)
                    missing = self.comm.allreduce(int((match < 0).sum()), op=MPI.SUM)
                    if missing:
                        raise CheckpointError(f"{label}: {missing} dof positions of {name} (sub-space {k}) are not in "
                                              "it: the mesh differs from the checkpoint's (another mesh generator?)")
                    matches[index, k] = match
                f.x.array[dofs] = values[matches[index, k]].reshape(-1)
            f.x.scatter_forward()


# ---- the checkpointer ------------------------------------------------------------------------

def _split(values, prefix):
    """(arrays, JSON) parts of a scene's state dict: numpy arrays go to the npz, the rest to JSON."""
    arrays = {f"{prefix}.{k}": v for k, v in values.items() if isinstance(v, np.ndarray)}
    plain = {k: v.item() if isinstance(v, np.generic) else v for k, v in values.items()
             if not isinstance(v, np.ndarray)}
    return arrays, plain


def rows_to_arrays(rows):
    """A list of equal-keyed dicts (diagnostics rows) as one array per key."""
    return {k: np.array([row[k] for row in rows]) for k in (rows[0] if rows else {})}


def rows_from_arrays(values):
    """Inverse of :func:`rows_to_arrays`: Python ints and floats again (the CSV writes them the same)."""
    columns = {k: np.asarray(v).tolist() for k, v in values.items()}
    lengths = {k: len(c) if isinstance(c, list) else -1 for k, c in columns.items()}
    if len(set(lengths.values())) > 1 or -1 in lengths.values():
        raise ValueError(f"columns of unequal length or not columns ({lengths})")
    n = next(iter(lengths.values()), 0)
    return [{k: column[i] for k, column in columns.items()} for i in range(n)]


def _write_npz(path, arrays):
    """Rank 0: write ``path`` atomically (temporary name, fsync, rename); on a full disk the temporary
    file is removed, the earlier checkpoints stay, and OutputWriteError is raised."""
    def write(tmp):
        with open(tmp, "wb") as handle:
            np.savez(handle, **arrays)
            handle.flush()
            os.fsync(handle.fileno())

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise OutputWriteError(f"cannot create {path.parent} ({error.strerror or error})") from None
    writing(path, write)


def checkpoints_in(folder):
    """Checkpoint files of a run folder, oldest first."""
    directory = Path(folder) / "checkpoint"
    if not directory.is_dir():
        return []
    found = [(int(m.group(1)), p) for p in directory.iterdir() if (m := _NAME.match(p.name))]
    return [p for _, p in sorted(found)]


class _StepperState(BaseModel):
    """What :meth:`TimeStepper.state` saves, validated like case input (a hand-edited checkpoint
    is input too)."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)
    t: float = Field(ge=0)
    step: int = Field(ge=0)
    dt_next: float = Field(gt=0)
    dt_previous: Optional[float] = Field(gt=0)
    dt_before: Optional[float] = Field(default=None, gt=0)
    newton_iterations: int = Field(ge=0)
    rejected: int = Field(ge=0)
    steps_kept: int = Field(ge=0)
    finished_by: Optional[Literal["t_end", "max_steps", "on_step"]]

    @field_validator("t", "dt_next", "dt_previous", "dt_before", mode="before")
    @classmethod
    def _int_is_a_number(cls, value):
        return float(value) if isinstance(value, int) and not isinstance(value, bool) else value


class _Meta(BaseModel):
    """A checkpoint's metadata (FORMAT 1)."""

    model_config = ConfigDict(extra="ignore", strict=True, allow_inf_nan=False)
    format: int
    reason: str
    stepper: _StepperState
    parts: dict[str, dict]
    functions: list[str]
    case: dict
    provenance: Optional[dict]
    ranks: int = Field(ge=1)
    written: str
    elapsed_s: float = Field(ge=0)
    restarts: list[dict]

    @field_validator("elapsed_s", mode="before")
    @classmethod
    def _int_is_a_number(cls, value):
        return float(value) if isinstance(value, int) and not isinstance(value, bool) else value


def read_meta(path):
    """A checkpoint's metadata, validated (CheckpointError names the first bad entry)."""
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as error:
        raise CheckpointError(f"checkpoint {path}: unreadable ({error})") from None
    if not isinstance(meta, dict):
        raise CheckpointError(f"checkpoint {path}: its metadata is a {type(meta).__name__}, not a mapping")
    if meta.get("format") != FORMAT:  # (another format's keys are not this one's to judge)
        return meta
    try:
        _Meta.model_validate(meta)
    except ValidationError as error:
        first = error.errors()[0]
        where = ".".join(str(p) for p in first["loc"])
        value = first.get("input")
        shown = "" if first["type"] == "missing" else f" = {value!r}"[:80]
        raise CheckpointError(f"checkpoint {path}: metadata {where}{shown}: {first['msg']} (a damaged or edited "
                              "checkpoint)") from None
    return meta


def _flatten(value, prefix=""):
    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            out.update(_flatten(v, f"{prefix}{k}."))
        return out
    return {prefix[:-1]: value}


def case_differences(saved, case, may_change, defaults=None):
    """Dotted keys whose values differ between two resolved cases, ignoring ``may_change`` (keys or blocks).
    A key the saved case lacks (written before the key existed) is no difference while ``case`` holds its
    default (``defaults``, a resolved case of defaults): a new key's default keeps the older behaviour."""
    a, b = _flatten(saved), _flatten(case)
    new_and_default = {k for k, v in _flatten(defaults or {}).items() if k not in a and b.get(k) == v}

    def free(key):
        return key in new_and_default or any(key == p or key.startswith(p + ".") for p in may_change)

    return [(k, a.get(k, "(absent)"), b.get(k, "(absent)")) for k in sorted(set(a) | set(b))
            if not free(k) and a.get(k, "(absent)") != b.get(k, "(absent)")]


def differences_from(saved, case, may_change):
    """case_differences between a saved resolved case and a validated ``case``, the schema's defaults
    standing in for keys newer than ``saved``."""
    return case_differences(saved, case.model_dump(mode="json"), may_change, type(case)().model_dump(mode="json"))


def restart_folder(folder, what="run"):
    """The folder ``--restart`` names: DIR or DIR.partial as given, else DIR.partial for DIR
    (resolved); raises CheckpointError when neither exists."""
    given = Path(folder)
    partial = given.with_name(given.name + ".partial")
    source = given if given.exists() or given.name.endswith(".partial") else partial
    if not source.is_dir():
        looked = str(given) if source == given else f"{given} and {partial}"
        raise CheckpointError(f"--restart {folder}: no such {what} folder (looked for {looked})")
    return source.resolve()


def latest_readable(run_folder):
    """(path, metadata, [unreadable newer checkpoints and why]) of the newest checkpoint that reads
    whole (every array, not only the metadata); (None, None, skipped) when none does."""
    skipped = []
    for path in reversed(checkpoints_in(run_folder)):
        try:
            meta = read_meta(path)
            with np.load(path, allow_pickle=False) as data:
                for name in data.files:
                    data[name]  # reads and checks the CRC of every member
        except (CheckpointError, OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as error:
            skipped.append((path, str(error).split(": ", 1)[-1]))
            continue
        return path, meta, skipped
    return None, None, skipped


def restart_source(folder):
    """The run folder ``--restart`` names (:func:`restart_folder`), its newest readable checkpoint
    and its metadata; raises CheckpointError naming what is missing. A newer checkpoint that does not
    read (a disk full, a damaged file) is passed over with a warning naming it."""
    source = restart_folder(folder)
    if not checkpoints_in(source):
        raise CheckpointError(f"--restart {folder}: {source} has no checkpoint (no checkpoint/step_*.npz): the run "
                              "stopped before its first checkpoint, or its scene has no time loop")
    path, meta, skipped = latest_readable(source)
    if path is None:
        shown = "; ".join(f"{p.name}: {why}" for p, why in skipped)
        raise CheckpointError(f"--restart {folder}: no checkpoint in {source} reads whole ({shown})")
    for bad, why in skipped:  # (said before the run's log exists, so printed)
        if MPI.COMM_WORLD.rank == 0:
            print(f"fem-granular: warning: checkpoint {bad.name} does not read ({why}); resuming from the older "
                  f"{path.name}", file=sys.stderr, flush=True)
    return source, path, meta


def check_restart(folder, case):
    """Refuse (CheckpointError) a restart whose case differs from the checkpoint's in what matters.
    Returns (run folder, checkpoint file, its metadata)."""
    source, path, meta = restart_source(folder)
    saved_scene = (meta.get("case") or {}).get("scene")
    if saved_scene != case.scene:
        raise CheckpointError(f"--restart {folder}: the checkpoint is of a '{saved_scene}' run, this case is a "
                              f"'{case.scene}' case; restart with the case the run was started with")
    if meta.get("format") != FORMAT:
        raise CheckpointError(f"--restart {folder}: {path.name} has checkpoint format {meta.get('format')}, this "
                              f"version reads {FORMAT}")
    may_change = getattr(type(case), "restart_may_change", RESULT_NEUTRAL)
    differences = differences_from(meta["case"], case, may_change)
    if differences:
        shown = "; ".join(f"{k}: checkpoint {a!r}, now {b!r}" for k, a, b in differences[:4])
        more = f" (and {len(differences) - 4} more)" if len(differences) > 4 else ""
        raise CheckpointError(f"--restart {folder}: the case differs from the checkpoint's in {shown}{more}; a "
                              f"restart may change only {', '.join(may_change)}")
    t_saved = meta["stepper"]["t"]
    end = case.end_time() if hasattr(case, "end_time") else None
    if end is not None and end < t_saved * (1 - 1e-12):
        raise CheckpointError(f"--restart {folder}: the case ends at t = {end:.6g}, before the checkpoint's t = "
                              f"{t_saved:.6g} ({path.name}); a restart only continues forward: set the end time "
                              f"to {t_saved:.6g} or later")
    return source, path, meta


class Checkpointer:
    """Saves and restores one run's state in ``run_folder``/checkpoint (collective: every rank holds one).

    The scene registers its Functions (:meth:`add_function`) and its other state
    (:meth:`add_part`: ``save()`` returns a dict of numpy arrays and JSON values, identical on every
    rank or rank 0's; ``load(dict)`` restores it); the stepper's history is added by :meth:`attach`.
    """

    def __init__(self, run_folder, settings, case, comm=MPI.COMM_WORLD, resume=False, provenance=None):
        self.run_folder = Path(run_folder)
        self.folder = self.run_folder / "checkpoint"
        self.frames_folder = self.folder / "frames"
        self.settings = settings
        self.case = case.model_dump(mode="json")
        self.comm = comm
        self.resuming = resume
        self.provenance = provenance
        self.store = FunctionStore(comm)
        self.functions = {}
        self.parts = {}
        self.stepper = None
        self.segment_start = time.perf_counter()
        self.last_save = (0, time.perf_counter())
        self.segment_steps = 0
        self.restarts = []  # earlier segments: where each restart began
        self.elapsed_before = 0.0
        self.run_dir = None

    @classmethod
    def for_run(cls, run_dir, case):
        """The run folder's checkpointer (None without a run folder, e.g. a scene called from a test)."""
        if run_dir is None:
            return None
        from fem_granular.output.provenance import provenance

        checkpoint = cls(run_dir.staging, case.checkpoint, case, run_dir.comm,
                         resume=getattr(run_dir, "resumed_from", None) is not None,
                         provenance=provenance(run_dir.comm))
        checkpoint.run_dir = run_dir
        run_dir.own("checkpoint/")
        return checkpoint

    def add_function(self, name, f):
        self.functions[name] = f

    def add_part(self, name, save, load):
        self.parts[name] = (save, load)

    def attach(self, stepper):
        """The stepper and its history's Functions (again after it was rebound to a new mesh)."""
        self.stepper = stepper
        self.store = FunctionStore(self.comm)  # (spaces of an earlier mesh are let go)
        history = stepper.history
        levels = [("u", history.u), ("u_n", history.u_n), ("u_nm1", history.u_nm1)]
        if history.u_nm2 is not None:
            levels.append(("u_nm2", history.u_nm2))
        for name, f in levels:
            self.add_function(f"history.{name}", f)

    # ---- writing ----
    def save(self, reason):
        """Write a checkpoint of the current state (collective); returns its path."""
        stepper = self.stepper
        arrays, parts = self.store.gather(self.functions, "fn."), {}
        for name, (save, _) in self.parts.items():
            part_arrays, parts[name] = _split(save(), f"part.{name}")
            arrays.update(part_arrays)
        path = self.folder / f"step_{stepper.step:07d}.npz"
        if self.comm.rank == 0:
            meta = {"format": FORMAT, "reason": reason, "stepper": stepper.state(), "parts": parts,
                    "functions": sorted(self.functions), "case": self.case, "provenance": self.provenance,
                    "ranks": self.comm.size, "written": time.strftime("%Y-%m-%dT%H:%M:%S"),
                    "elapsed_s": self.elapsed_before + time.perf_counter() - self.segment_start,
                    "restarts": self.restarts}
            arrays["meta"] = np.array(json.dumps(meta))

        def write():
            _write_npz(path, arrays)
            for old in checkpoints_in(self.run_folder)[: -self.settings.keep]:  # (only once the new one is in)
                old.unlink()

        on_rank0(self.comm, write)
        self.last_save = (stepper.step, time.perf_counter())
        log.debug("checkpoint %s (%s): step %d, t = %.6g", path.name, reason, stepper.step, stepper.t)
        return path

    def begin_segment(self):
        """The stepper's loop starts (a run, or a restart's segment): stop_after_steps counts from here."""
        self.segment_steps = 0

    def after_step(self):
        """After an accepted step: checkpoint when due, and stop (RunInterrupted) when asked to."""
        s = self.settings
        self.segment_steps += 1
        now = time.perf_counter()
        # one reduction: every rank learns of a signal received by any, and the same wall clock
        local = np.array([1.0 if SIGNALS.received else 0.0, now - self.last_save[1], now - self.segment_start])
        flags = np.empty_like(local)
        self.comm.Allreduce(local, flags, op=MPI.MAX)
        signalled, since_save, segment = flags
        reason = None
        if signalled:
            reason = next((name for name in self.comm.allgather(SIGNALS.received) if name), "signal")
        elif s.stop_after_steps and self.segment_steps >= s.stop_after_steps:
            reason = f"checkpoint.stop_after_steps = {s.stop_after_steps}"
        elif s.stop_after_seconds and segment >= s.stop_after_seconds:
            reason = f"checkpoint.stop_after_seconds = {s.stop_after_seconds:g}"
        step = self.stepper.step
        due = (s.every_steps and step - self.last_save[0] >= s.every_steps) or \
              (s.every_seconds and since_save >= s.every_seconds)
        if reason is None and not due:
            return
        path = self.save("stop" if reason else "periodic")
        if reason is not None:
            raise RunInterrupted(reason, step, self.stepper.t, path)

    # ---- frames ----
    def save_frame(self, index, t, functions):
        """Frame ``index`` (its XDMF fields at time t), written once, for a restart to rewrite the XDMF."""
        arrays = {"t": np.array(t), **self.store.gather({f.name: f for f in functions}, "fn.")}
        on_rank0(self.comm, lambda: _write_npz(self.frames_folder / f"frame_{index:05d}.npz", arrays))

    def load_frame(self, index, functions):
        """Set ``functions`` from frame ``index``; returns its time, or None when it was not stored."""
        path = self.frames_folder / f"frame_{index:05d}.npz"
        if not path.exists():
            return None
        with np.load(path, allow_pickle=False) as data:
            arrays = dict(data)
        self.store.scatter({f.name: f for f in functions}, arrays, "fn.", f"checkpoint frame {path}")
        return float(arrays["t"])

    def drop_frames_from(self, index):
        """Forget frames written after the checkpoint a restart resumes from."""
        if self.comm.rank == 0 and self.frames_folder.is_dir():
            for path in self.frames_folder.glob("frame_*.npz"):
                if int(path.stem.split("_")[1]) >= index:
                    path.unlink()
        self.comm.barrier()

    # ---- reading ----
    def _latest(self):
        """(path, arrays, meta) of the latest checkpoint that reads."""
        path, _, _ = latest_readable(self.run_folder)  # the one check_restart chose and warned about
        if path is None:
            raise CheckpointError(f"checkpoint: none that reads in {self.folder}")
        with np.load(path, allow_pickle=False) as data:
            arrays = dict(data)
        return path, arrays, json.loads(str(arrays.pop("meta")))

    @staticmethod
    def _part(name, arrays, meta):
        prefix = f"part.{name}."
        values = dict(meta["parts"].get(name, {}))
        values.update({k[len(prefix):]: v for k, v in arrays.items() if k.startswith(prefix)})
        return values

    def peek(self, name):
        """Part ``name`` of the latest checkpoint, before :meth:`restore` (what a scene needs to build the
        restored run's mesh)."""
        path, arrays, meta = self._latest()
        if name not in meta["parts"] and not any(k.startswith(f"part.{name}.") for k in arrays):
            raise CheckpointError(f"checkpoint {path}: no part {name!r} in it (written by another set-up)")
        return self._part(name, arrays, meta)

    def restore(self):
        """Load the latest checkpoint of the folder into the stepper, the Functions and the parts."""
        path, arrays, meta = self._latest()
        self.store.scatter(self.functions, arrays, "fn.", f"checkpoint {path}")
        self.stepper.restore(meta["stepper"])
        for name, (_, load) in self.parts.items():
            try:
                load(self._part(name, arrays, meta))
            except (KeyError, ValueError, TypeError, IndexError, AttributeError) as error:
                raise CheckpointError(f"checkpoint {path}: its part {name!r} does not load ({type(error).__name__}: "
                                      f"{error}; a damaged or edited checkpoint)") from None
        self.elapsed_before = meta["elapsed_s"]
        info = {"checkpoint": path.name, "step": meta["stepper"]["step"], "t": meta["stepper"]["t"],
                "ranks_before": meta["ranks"], "written": meta["written"], "elapsed_s_before": meta["elapsed_s"],
                "git_revision_before": (meta.get("provenance") or {}).get("git_revision")}
        self.restarts = [*meta["restarts"], info]
        if self.run_dir is not None:
            self.run_dir.restart_info = {**info, "source": str(self.run_dir.resumed_from),
                                         "earlier": meta["restarts"]}
        self.last_save = (self.stepper.step, time.perf_counter())
        now = (self.provenance or {}).get("git_revision")
        if now and info["git_revision_before"] and now != info["git_revision_before"]:
            log.warning("restart: the checkpoint was written by revision %s, this is %s",
                        info["git_revision_before"], now)
        log.info("restart from %s: step %d, t = %.6g (written on %d rank%s)", path, info["step"], info["t"],
                 meta["ranks"], "" if meta["ranks"] == 1 else "s")
        return info
