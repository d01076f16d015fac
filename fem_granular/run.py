"""Running a case from Python: the library the command line wraps.

    from fem_granular.run import load, run
    case = load("cases/vibrocell/column_V3_gd.yaml", {"base.V_star": 4.0})
    result = run(case, "results/column_V4")   # -> Result(code, summary, folder, fields)
    result.summary["phi_peak"], result.fields["phi"]   # a scalar; a dolfinx Function (P1)

``run_case`` is the command line's own entry (exit codes, signals, restarts); :func:`run` is the same
run for a script or a notebook: it returns instead of exiting, and raises nothing for a failed solve
(its ``code`` is 3 and the folder is left ``.partial``, as on the command line).

Exit codes: 0 success, 2 bad case (nothing written), 3 a solve failed or its result is inadmissible,
4 stopped by a signal or a checkpoint limit (resumable).
"""

import logging
import shlex
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

from mpi4py import MPI

from fem_granular.case import CaseError, load_case
from fem_granular.case.loader import case_from_dict
from fem_granular.errors import FemGranularError
from fem_granular.output.run_dir import OutputWriteError
from fem_granular.scenes import get as get_scene

EXIT_BAD_CASE = 2
EXIT_SOLVE_FAILED = 3
EXIT_INTERRUPTED = 4

log = logging.getLogger("fem_granular")


class UnusableEnvironment(CaseError):
    """The environment cannot run a case (a JIT cache or configuration folder that cannot exist): exit 2."""


def check_environment():
    """Refuse (UnusableEnvironment) a run whose form compiler could not keep its cache or read its
    configuration: dolfinx's JIT cache ($XDG_CACHE_HOME/fenics, default ~/.cache/fenics) must be a
    folder that exists or can be made, and FFCx's user configuration ($XDG_CONFIG_HOME/ffcx, default
    ~/.config/ffcx) a path it can look in (FFCx stops on anything but a missing file)."""
    import os

    home = Path.home()
    cache = Path(os.environ.get("XDG_CACHE_HOME") or home / ".cache") / "fenics"
    config = Path(os.environ.get("XDG_CONFIG_HOME") or home / ".config") / "ffcx" / "ffcx_options.json"
    try:
        cache.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise UnusableEnvironment(f"the form compiler's cache folder {cache} cannot be made ({error.strerror}); set "
                                  "XDG_CACHE_HOME (or HOME) to a writable folder") from None
    try:
        config.stat()
    except FileNotFoundError:
        pass
    except OSError as error:
        raise UnusableEnvironment(f"the form compiler's configuration {config} cannot be looked up ({error.strerror}); "
                                  "set XDG_CONFIG_HOME (or HOME) to a folder") from None


def preflight(case, max_dofs=None, ranks=None, share=1):
    """What a run is refused for (CaseError) beyond the schema, checked before anything is written:
    the environment, a mesh.file's groups and box, its estimated size against ``max_dofs`` and the machine
    (``case.size``, on ``ranks``, default all, with 1/``share`` of the node's memory: the part of one of
    ``share`` runs side by side), and its PETSc options. Returns the size estimate."""
    from fem_granular.case.size import check_size, physical_memory

    check_environment()
    spec = case.mesh_file() if hasattr(case, "mesh_file") else None
    if spec is not None:  # a user's mesh: its boundary groups and box, before its size is read from it
        from fem_granular.mesh_files import check_file

        check_file(*spec)
    memory = physical_memory() / share if share > 1 and physical_memory() else None
    size = check_size(case, max_dofs=max_dofs, ranks=ranks or MPI.COMM_WORLD.size, memory=memory)
    if case.solver.petsc_options:  # (PETSc is loaded only to read them)
        from fem_granular.solve.snes import check_petsc_options

        check_petsc_options(case.solver.petsc_options)
    return size


def run_case(case, raw, case_path, out_dir, extra=None, resume_from=None, overrides=(), max_dofs=None, comm=None,
             share=1):
    """Run one validated case into ``out_dir``; returns (exit code, summary or None).

    A case :func:`preflight` refuses and an output folder that may not be written are refused
    (CaseError) before anything is written.

    ``resume_from``: a run folder whose last checkpoint the run continues from (checked by
    ``checkpoint.check_restart``); ``overrides`` (the --set values) go into the resume command
    printed when the run is interrupted. ``comm`` (default COMM_WORLD): the ranks that run it, a
    sweep's group; ``share``: runs side by side on a node (the size guard gives each its part).
    """
    from fem_granular.output.run_dir import RunDirectory
    from fem_granular.solve import stop as stop_signals

    comm = comm or MPI.COMM_WORLD
    preflight(case, max_dofs, ranks=comm.size, share=share)
    before = stop_signals.pending(comm)
    if before is not None:  # (a sweep or a script holding the stop flag: nothing is started after a signal)
        log.warning("%s received before %s started: not started, nothing written", before, out_dir)
        return EXIT_INTERRUPTED, None
    run_dir = RunDirectory(out_dir, comm, resume_from=resume_from, protect=(case_path,))
    try:
        return _run_in(run_dir, case, raw, case_path, out_dir, extra, overrides)
    finally:
        if "fem_granular.solve.snes" in sys.modules:  # (PETSc loaded)
            sys.modules["fem_granular.solve.snes"].forget_all_options()


def _run_in(run_dir, case, raw, case_path, out_dir, extra, overrides):
    """run_case's run in its claimed folder: success, or the folder left as a failure or an interruption."""
    from fem_granular.output.log import setup_logging
    from fem_granular.output.provenance import provenance
    from fem_granular.solve import stop as stop_signals
    from fem_granular.solve.checkpoint import RunInterrupted

    comm = run_dir.comm
    t0 = time.perf_counter()
    try:
        with stop_signals.SIGNALS:
            setup_logging(case.output.log_level, run_dir.path("run.log"), comm)
            scene = get_scene(case.scene)
            log.info("fem-granular %s: %s -> %s (%d rank%s)", case.scene, case_path, out_dir, comm.size,
                     "" if comm.size == 1 else "s")
            run_dir.write_text("case.yaml", _yaml(case.model_dump(mode="json")))
            results = scene.run(case, run_dir)
            summary = {"case_file": str(case_path), **(extra or {}), **results,
                       "wall_s": time.perf_counter() - t0,
                       "provenance": provenance(comm), "case": case.model_dump(mode="json"), "case_as_given": raw}
            if run_dir.restart_info is not None:
                summary["restart"] = run_dir.restart_info
            final = run_dir.finish(summary)
    except CaseError:  # found once the run had begun (a PETSc option never read): nothing is kept
        run_dir.discard()
        raise
    except FemGranularError as error:  # a solve, a march, an inadmissible or non-finite result, a full disk
        run_dir.fail(error)
        log.error("run failed: %s", error)
        log.error("incomplete results left in %s", run_dir.staging)
        return EXIT_SOLVE_FAILED, None
    except OSError as error:  # a write outside the project's writers (HDF5, a plot) on a full disk, say
        failure = OutputWriteError(f"{type(error).__name__}: {error}")
        run_dir.fail(failure)
        log.error("run failed: %s", failure)
        log.error("incomplete results left in %s", run_dir.staging)
        return EXIT_SOLVE_FAILED, None
    except stop_signals.SolveInterrupted as stop:
        run_dir.interrupted(f"Interrupted ({stop.reason}) during {stop.where}. Steady solves keep no resumable "
                            f"state: run the case again.\n")
        log.warning("run stopped (%s) during %s; no resumable state (steady solves are not checkpointed)",
                    stop.reason, stop.where)
        return EXIT_INTERRUPTED, None
    except RunInterrupted as stop:
        command = shlex.join(["fem-granular", "run", str(case_path), "--restart", str(run_dir.staging),
                              *[part for item in overrides for part in ("--set", item)]])
        run_dir.interrupted(f"Interrupted ({stop.reason}) after step {stop.step}, t = {stop.t:.6g}; the state is "
                            f"in checkpoint/{stop.path.name}.\nResume (on any number of ranks) with:\n  {command}\n")
        log.warning("run stopped (%s) after step %d at t = %.6g; checkpoint %s", stop.reason, stop.step, stop.t,
                    stop.path)
        log.warning("resume with: %s", command)
        return EXIT_INTERRUPTED, None
    except Exception as error:
        if not stop_signals.SIGNALS.received:
            raise
        # a stop signal sent to the process group also reaches child processes (the JIT compiler), whose
        # failure surfaces as an exception of its own: that is the interruption, not a bug
        run_dir.interrupted(f"Interrupted ({stop_signals.SIGNALS.received}): a child process was stopped by it "
                            f"({type(error).__name__}); no resumable state from this point: run the case again.\n")
        log.warning("run stopped (%s): %s: %s", stop_signals.SIGNALS.received, type(error).__name__,
                    " ".join(str(error).split())[:200])
        return EXIT_INTERRUPTED, None
    log.info("wrote %s (%.2f s)", final, summary["wall_s"])
    return 0, summary


def _yaml(data):
    import yaml

    return yaml.safe_dump(data, sort_keys=False)


@dataclass
class Result:
    """What :func:`run` returns: the exit code the command line would give, the summary (None unless
    the run succeeded) and the folder its results are in (``DIR.partial`` when it did not finish)."""

    code: int
    summary: Optional[dict]
    folder: Path
    fields: dict = field(default_factory=dict)
    """The fields of the last frame written to XDMF (the end state; the incline: the last figure point),
    as dolfinx Functions on this rank's part of the mesh: name -> Function for ``fields.xdmf``, and
    ``"<stem>/<name>"`` for the other files (a vibrocell family's ``fields_<closure>.xdmf``). Empty when
    ``output.xdmf`` is off or the run failed."""


def load(source, overrides=None):
    """A validated case from a case file's path or a dict, with ``overrides``: a dict of dotted or bare
    keys (``{"physics.theta_deg": 25}``) or a list of ``"KEY=VALUE"`` strings. Raises CaseError."""
    if isinstance(overrides, dict):
        overrides = [f"{key}={_yaml_value(value)}" for key, value in overrides.items()]
    elif overrides is not None and not (isinstance(overrides, (list, tuple)) and
                                        all(isinstance(item, str) for item in overrides)):
        raise CaseError(f"overrides = {overrides!r}: a dict {{key: value}} or a list of 'KEY=VALUE' strings")
    case, raw = (case_from_dict if isinstance(source, dict) else load_case)(source, overrides or ())
    case._origin = {"case_file": "(dict)" if isinstance(source, dict) else str(source),
                    "overrides": list(overrides or ()), "raw": raw}
    return case


def _yaml_value(value):
    import yaml

    return yaml.safe_dump(value, default_flow_style=True).strip().removesuffix("...").strip()


def run(case, out_dir, max_dofs=None):
    """Run a case (from :func:`load`, or a case file's path or a dict to load) into ``out_dir``;
    returns a Result. A bad case raises CaseError before anything is written."""
    if isinstance(case, (str, Path, dict)):
        case = load(case)
    origin = case._origin or {"case_file": "(python: a case model)", "overrides": [],
                              "raw": case.model_dump(mode="json")}
    from fem_granular.output.fields import collect_fields  # (dolfinx: only when a run starts)

    with collect_fields() as files:
        code, summary = run_case(case, origin["raw"], origin["case_file"], Path(out_dir), max_dofs=max_dofs,
                                 overrides=origin["overrides"])
    out = Path(out_dir)
    fields = {} if code else {(name if stem == "fields" else f"{stem}/{name}"): f
                              for stem, functions in files.items() for name, f in functions.items()}
    return Result(code, summary, out if code == 0 else out.with_name(out.name + ".partial"), fields)
