"""fem-granular: run, validate, sweep case files; print the case-file JSON Schema.

Exit codes: 0 success, 2 bad case file or arguments (nothing written), 3 a solve failed or its
result is inadmissible (the run folder is left as DIR.partial with FAILED.txt), 4 a time-dependent
run stopped at a step by SIGINT/SIGTERM or a checkpoint.stop_after_* limit: DIR.partial holds a
checkpoint and INCOMPLETE.txt; resume it with ``run CASE --restart DIR.partial`` (any rank count).
"""

import argparse
import hashlib
import importlib
import itertools
import json
import logging
import re
import shlex
import signal
import sys
import time
import traceback
from pathlib import Path

from mpi4py import MPI

from fem_granular.case import CaseError, load_case, resolve_key, scene_models
from fem_granular.case.loader import parse_value

from fem_granular.run import EXIT_BAD_CASE, EXIT_INTERRUPTED, EXIT_SOLVE_FAILED, _yaml, preflight, run_case
from fem_granular.scenes import with_bench, with_stability

log = logging.getLogger("fem_granular")


def _print0(*args, file=sys.stdout, end="\n"):
    if MPI.COMM_WORLD.rank == 0:
        print(*args, file=file, end=end, flush=True)


def _positive_int(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} is not a number of unknowns (at least 1)")
    return value


class _Version(argparse.Action):
    """--version: fem_granular's version and git revision, and the versions of what it runs on."""

    def __init__(self, option_strings, dest, **kwargs):
        super().__init__(option_strings, dest, nargs=0, help="print the versions and exit")

    def __call__(self, parser, namespace, values, option_string=None):
        import dolfinx
        from petsc4py import PETSc

        import fem_granular
        from fem_granular.output.provenance import git_revision

        petsc = ".".join(str(v) for v in PETSc.Sys.getVersion())
        mpi = " ".join(MPI.Get_library_version().split()[:3])
        _print0(f"fem-granular {fem_granular.__version__} (git {git_revision()}), dolfinx {dolfinx.__version__}, "
                f"PETSc {petsc}, {mpi}, Python {sys.version.split()[0]}")
        parser.exit()


def _parser():
    parser = argparse.ArgumentParser(prog="fem-granular", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action=_Version)
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run a case file")
    run.add_argument("case", help="YAML case file")
    run.add_argument("--output", "-o", help="output folder (default: output.directory, else results/<case name>)")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="override a case key: dotted path or unique bare name, e.g. --set sigma=0.8")
    run.add_argument("--max-dofs", type=_positive_int, default=None, metavar="N",
                     help="refuse a case estimated above N unknowns (default 5 000 000; a case whose estimated "
                          "memory exceeds the machine's is refused whatever N)")
    run.add_argument("--restart", metavar="DIR",
                     help="continue the time-dependent run in DIR (or DIR.partial) from its last checkpoint, on any "
                          "number of ranks; the case must be the checkpoint's (t_end, output, checkpoint may change); "
                          "results go to DIR unless --output names another folder")

    validate = sub.add_parser("validate", help="check a case file and print it resolved")
    validate.add_argument("case")
    validate.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    validate.add_argument("--max-dofs", type=_positive_int, default=None, metavar="N", help="as for run")

    schema = sub.add_parser("schema", help="list a scene's case keys (key, type, default, bounds, unit, meaning), or "
                                           "print the JSON Schema of case files")
    schema.add_argument("scene", nargs="?", choices=sorted(scene_models()),
                        help="the scene whose keys to list (without: the JSON Schema of every scene)")
    schema.add_argument("--json", action="store_true", help="the scene's JSON Schema instead of the listing")
    schema.add_argument("--markdown", action="store_true", help="the listing as a Markdown table (the manual's)")

    sweep = sub.add_parser("sweep", help="run a case over a grid of values: one folder per point, one CSV/PNG")
    sweep.add_argument("case")
    sweep.add_argument("--grid", action="append", required=True, metavar="KEY=v1,v2,...",
                       help="a key and its values; several --grid make a tensor grid")
    sweep.add_argument("--output", "-o")
    sweep.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    sweep.add_argument("--max-dofs", type=_positive_int, default=None, metavar="N", help="as for run, for every point")
    sweep.add_argument("--restart", metavar="DIR",
                       help="continue a stopped sweep (DIR or DIR.partial): points finished with the same case are "
                            "kept, a stopped point resumes from its checkpoint, the others run")
    sweep.add_argument("--ranks-per-point", type=_positive_int, default=None, metavar="K",
                       help="under mpirun -n N: run N/K points at a time, each on K ranks (default: every point on "
                            "all N), the largest first as groups become free; the results are those of a serial "
                            "sweep")
    bench = sub.add_parser("bench", help="work-precision benchmark of a scene against its peer solver")
    bench.add_argument("scene", choices=[*with_bench(), "scaling", "sweep"],
                       help="a scene's work-precision bench; scaling: the cost against the dofs of each solver path; "
                            "sweep: a sweep serial, on 2 ranks a point and 2 points at a time")
    bench.add_argument("--quick", action="store_true", help="fewer sizes and repeats (for CI)")
    bench.add_argument("--output", "-o", help="report folder (default bench/out/<scene>)")
    bench.add_argument("--from", dest="source", help="collapse: read finished runs from this folder (a sweep's)")
    bench.add_argument("--gate", choices=["lab", "seed"],
                       help="collapse: only the gate over a sweep, lab (r0/d = 100, cases/collapse/lab: the gate, "
                            "which the full bench also runs) or seed (r0/d = 17.5, cases/collapse/sweep_a.yaml: "
                            "reported, not gated); its points are read from --from DIR or run")
    bench.add_argument("--paths", action="store_true",
                       help="collapse: only its solver paths side by side, the reference (Newton's iteration "
                            "count, the fixed mesh) against local error control and a grain-following mesh, on lab "
                            "a = 5, seed a = 8 and lab a = 2 (--quick: seed a = 0.5)")
    stability = sub.add_parser("stability", help="stability map of a scene: where its methods converge or stop, and why")
    stability.add_argument("scene", choices=with_stability())
    stability.add_argument("--quick", action="store_true", help="a coarse grid (for CI)")
    stability.add_argument("--output", "-o", help="report folder (default bench/out/stability/<scene>)")
    for parser_ in (bench, stability):
        parser_.add_argument("--ranks-per-point", type=_positive_int, default=None, metavar="K",
                             help="under mpirun -n N: N/K points at a time, each on K ranks (the map's points; for "
                                  "bench, the collapse gate's runs only)")
    return parser


def _output_dir(case, case_path, override):
    if override is not None:
        if not override.strip():
            raise CaseError("--output '': an empty folder name; give a folder, e.g. --output results/NAME")
        return Path(override)
    if case.output.directory:
        return Path(case.output.directory)
    return Path("results") / Path(case_path).stem


def cmd_run(args):
    case, raw = load_case(args.case, args.set)
    if not args.restart:
        code, _ = run_case(case, raw, args.case, _output_dir(case, args.case, args.output), overrides=args.set,
                           max_dofs=args.max_dofs)
        return code
    from fem_granular.solve.checkpoint import check_restart

    source, _, _ = check_restart(args.restart, case)  # refused here (exit 2) before anything is written
    out_dir = (_output_dir(case, args.case, args.output) if args.output is not None
               else source.with_name(source.name.removesuffix(".partial")))
    code, _ = run_case(case, raw, args.case, out_dir, resume_from=source, overrides=args.set,
                       max_dofs=args.max_dofs)
    return code


def cmd_validate(args):
    case, _ = load_case(args.case, args.set)
    preflight(case, args.max_dofs)
    _print0(_yaml(case.model_dump(mode="json")), end="")
    _print0(f"{args.case}: valid {case.scene} case", file=sys.stderr)
    return 0


def cmd_schema(args):
    from fem_granular.case.listing import markdown_table, text_listing

    models = scene_models()
    if args.scene and not args.json:
        model = models[args.scene]
        _print0(markdown_table(model) if args.markdown else text_listing(model))
        return 0
    alternatives = [{**model.model_json_schema(), "title": f"{name} case"} for name, model in models.items()
                    if args.scene in (None, name)]
    schema = {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": "fem_granular case file",
              **({"oneOf": alternatives} if len(alternatives) > 1 else alternatives[0])}
    _print0(json.dumps(schema, indent=2))
    return 0


_UNSAFE = re.compile(r"[^A-Za-z0-9._+=-]+")


def point_name(coords):
    """The folder name of a sweep point: ``key=value`` pairs joined by '_', every character outside
    [A-Za-z0-9._+=-] replaced by '_' (so no value can leave the sweep folder: no '/', no '..' alone),
    with a hash of the full text appended when a character was replaced or the name is over 120 long."""
    text = "_".join(f"{key}={value}" for key, value in coords.items())
    name = _UNSAFE.sub("_", text).strip(".") or "point"
    if name != text or len(name) > 120:  # the hash keeps two values that differ only in what was replaced apart
        name = f"{name[:100]}-{hashlib.sha1(text.encode()).hexdigest()[:8]}"
    return name


def _parse_grid(scene, grids):
    axes = []
    for grid in grids:
        if "=" not in grid:
            raise CaseError(f"--grid {grid!r}: expected KEY=v1,v2,...")
        key, text = grid.split("=", 1)
        path = resolve_key(scene, key.strip())
        if any(path == other for _, other, _ in axes):
            raise CaseError(f"--grid {grid!r}: {path} is already a grid axis; give its values in one --grid")
        values = [parse_value(v) for v in text.split(",") if v.strip()]
        if not values:
            raise CaseError(f"--grid {grid!r}: no values")
        axes.append((key.strip(), path, values))
    return axes


def cmd_sweep(args):
    import yaml

    from fem_granular.output.run_dir import RunDirectory

    base, raw = load_case(args.case, args.set)
    axes = _parse_grid(base.scene, args.grid)
    points = []
    for combo in itertools.product(*[values for _, _, values in axes]):
        assignments = [f"{path}={yaml.safe_dump(v, default_flow_style=True).strip().removesuffix('...').strip()}"
                       for (_, path, _), v in zip(axes, combo)]
        case, raw_point = load_case(args.case, [*args.set, *assignments])  # every point validated first
        coords = dict(zip([k for k, _, _ in axes], combo))
        points.append((point_name(coords), coords, case, raw_point))
    from fem_granular.output.log import points_progress
    from fem_granular.parallel import Groups

    groups = Groups(args.ranks_per_point)
    sizes = {}
    for name, _, case, _ in points:  # every point refused or accepted before the first runs
        sizes[name] = preflight(case, args.max_dofs, ranks=groups.comm.size, share=groups.per_node)["dofs"]
    names = [name for name, _, _, _ in points]
    if len(set(names)) != len(names):
        twice = next(name for name in names if names.count(name) > 1)
        raise CaseError(f"--grid: two points would share the folder {twice!r}; give distinct values")
    if args.restart:
        from fem_granular.solve.checkpoint import restart_folder

        source = restart_folder(args.restart, "sweep")  # refused here (exit 2) before anything is written
        root = (_output_dir(base, args.case, args.output) if args.output is not None
                else source.with_name(source.name.removesuffix(".partial")))
        sweep_dir = RunDirectory(root, resume_from=source, protect=(args.case,))
    else:
        sweep_dir = RunDirectory(_output_dir(base, args.case, args.output), protect=(args.case,))
    root = sweep_dir.final
    from fem_granular.solve import stop

    def work(point, comm):
        # the CLI holds the stop flag over the whole sweep (main), so a signal during one point is not
        # forgotten by the next: the group stops at this point, or before its next one starts
        name, coords, case, raw_point = point
        code, summary = _sweep_point(sweep_dir, name, coords, case, raw_point, args, bool(args.restart), groups)
        stopped = code == EXIT_INTERRUPTED or stop.pending(comm) is not None
        row = {**coords, "status": "ok" if code == 0 else "stopped" if code == EXIT_INTERRUPTED else "failed"}
        if summary:
            row.update({k: v for k, v in summary.items() if isinstance(v, (int, float)) and not isinstance(v, bool)})
        return row, stopped

    progress = points_progress(lambda line: _print0(line, file=sys.stderr), "sweep", len(points))

    try:
        results = groups.map(points, work, cost=lambda point: sizes[point[0]], stop=lambda result: result[1],
                             progress=progress)
    finally:
        groups.free()
    stopped = MPI.COMM_WORLD.bcast(None if results is None else
                                   (len(results) < len(points) or any(s for _, (_, s) in results)), root=0)
    command = shlex.join(["fem-granular", "sweep", str(args.case),
                          *[part for grid in args.grid for part in ("--grid", grid)],
                          *[part for item in args.set for part in ("--set", item)],
                          *(["--ranks-per-point", str(args.ranks_per_point)] if args.ranks_per_point else []),
                          "--restart", str(sweep_dir.staging)])
    if stopped:
        done = 0 if results is None else sum(row["status"] == "ok" for _, (row, _) in results)
        done = MPI.COMM_WORLD.bcast(done, root=0)
        sweep_dir.interrupted(f"Interrupted ({stop.SIGNALS.received or 'signal'}) with {done} of {len(points)} "
                              f"points done.\nResume the sweep with:\n  {command}\n")
        _print0(f"sweep stopped ({done} of {len(points)} points done); resume the sweep with:\n  {command}",
                file=sys.stderr)
        return EXIT_INTERRUPTED
    rows = MPI.COMM_WORLD.bcast(None if results is None else [row for _, (row, _) in results], root=0)
    failed = sum(row["status"] != "ok" for row in rows)
    keys = list(dict.fromkeys(k for row in rows for k in row))
    sweep_dir.write_csv("sweep.csv", {k: [row.get(k, "") for row in rows] for k in keys})
    if base.output.plots and MPI.COMM_WORLD.rank == 0:
        from fem_granular.output.plots import scalar_chart

        first = axes[0][0]
        ok = [row for row in rows if row["status"] == "ok"]
        numeric_axis = all(isinstance(row[first], (int, float)) for row in ok)
        scalars = [k for k in keys if k not in [a for a, _, _ in axes] and k not in ("status",)
                   and not k.endswith(("wall_s", "dofs", "cells", "degree")) and k != "newton_iterations"]
        second = axes[1][0] if len(axes) > 1 else None  # one line per value of the second axis, labelled
        if ok and numeric_axis and scalars:
            scalar_chart(sweep_dir.path("sweep.png"), [row[first] for row in ok], first,
                         {k: [row.get(k, float("nan")) for row in ok] for k in scalars[:12]},
                         title=f"{base.scene} sweep ({len(ok)} of {len(rows)} points)",
                         curves=[row[second] for row in ok] if second else None, curve_label=second or "")
    if failed:  # the sweep is not done: it stays DIR.partial (sweep.csv says which points), resumable
        names = [name for (name, _, _, _), row in zip(points, rows) if row["status"] != "ok"]
        sweep_dir.fail(RuntimeError(f"{failed} of {len(rows)} points failed ({', '.join(names)}); their folders "
                                    f"hold FAILED.txt. Run them again with:\n  {command}"))
        _print0(f"sweep: {failed} of {len(rows)} points failed; results in {sweep_dir.staging}", file=sys.stderr)
        return EXIT_SOLVE_FAILED
    sweep_dir.finish({"case_file": args.case, "grid": {k: v for k, _, v in axes}, "points": rows,
                      "failed_points": failed})
    _print0(f"sweep: {len(rows)} of {len(rows)} points succeeded -> {root}", file=sys.stderr)
    return 0


def _sweep_point(sweep_dir, name, coords, case, raw_point, args, restarting, groups):
    """One sweep point on its group's communicator: kept when a restart finds it finished with the same
    case, resumed from its checkpoint when it was stopped, else run."""
    from fem_granular.case.blocks import RESULT_NEUTRAL
    from fem_granular.solve.checkpoint import CheckpointError, check_restart, differences_from

    final, partial = sweep_dir.path(name), sweep_dir.path(name + ".partial")
    extra = {"sweep_point": coords}
    comm = groups.comm
    say = (lambda text: print(text, file=sys.stderr, flush=True)) if comm.rank == 0 else (lambda text: None)
    on_group = {"comm": comm, "share": groups.per_node, "max_dofs": args.max_dofs}
    if restarting:
        done = final / "summary.json"
        if done.exists():  # kept only when nothing that shapes the result differs (not even the end time)
            summary = json.loads(done.read_text())
            if not differences_from(summary.get("case", {}), case, RESULT_NEUTRAL):
                say(f"sweep: {name} kept (finished with the same case)")
                return 0, summary
        if (partial / "checkpoint").is_dir():
            try:
                check_restart(partial, case)
            except CheckpointError as error:
                say(f"sweep: {name} runs again: {error}")
            else:
                say(f"sweep: {name} resumes from {partial}")
                return run_case(case, raw_point, args.case, final, extra=extra, resume_from=partial,
                                overrides=args.set, **on_group)
    return run_case(case, raw_point, args.case, final, extra=extra, **on_group)


def _report(args, default, work):
    """Run ``work(folder)`` into a report folder (bench, stability) with a run folder's protection: a
    user's folder or file is refused before anything is computed, the report is written into
    DIR.partial and moved into place when done. Returns (work's result, the final folder)."""
    from fem_granular.output.provenance import provenance
    from fem_granular.output.run_dir import RunDirectory

    if args.output is not None and not args.output.strip():
        raise CaseError("--output '': an empty folder name; give a folder, e.g. --output bench/out/NAME")
    report = RunDirectory(Path(args.output) if args.output is not None else default)
    try:
        result = work(report.staging)
    except KeyboardInterrupt:
        report.interrupted(f"Interrupted (SIGINT) during '{args.command}'; run it again.\n")
        raise
    except Exception as error:
        report.fail(error)
        raise
    passed = result.get("passed") if isinstance(result, dict) else None
    final = report.finish({"command": args.command, "scene": args.scene, "quick": args.quick, "passed": passed,
                           "provenance": provenance()})
    return result, final


def cmd_bench(args):
    from fem_granular.output.log import setup_logging

    setup_logging("WARNING")
    module = importlib.import_module(f"fem_granular.bench.{args.scene}")
    extra = {key: value for key, value in (("source", args.source), ("which", args.gate)) if value}
    if extra and args.scene != "collapse":
        raise CaseError(f"bench --from/--gate: only the collapse has a sweep over a to read, not {args.scene}")
    if args.paths:
        if args.scene != "collapse" or extra:
            given = args.scene + (" with --from/--gate" if extra else "")
            raise CaseError(f"bench --paths: the collapse's solver paths, alone (given: {given}); allowed: "
                            "bench collapse --paths [--quick]")
        extra["paths"] = True
    if args.ranks_per_point is not None:
        if not args.gate:
            raise CaseError("bench --ranks-per-point: only with --gate (the collapse gate's runs); a work-precision "
                            "bench times its runs, and runs side by side would share the cores")
        from fem_granular.parallel import Groups

        extra["groups"] = Groups(args.ranks_per_point)
    result, out = _report(args, Path("bench") / "out" / args.scene,
                          lambda folder: module.run(folder, quick=args.quick,
                                                    log=lambda line: _print0(line, file=sys.stderr), **extra))
    _print0(f"bench: report in {out / 'report.md'}", file=sys.stderr)
    if isinstance(result, dict) and result.get("passed") is False:  # a gate, or the paths' goals, failed
        what = "a solver path missed its goal" if args.paths else "the gate FAILED"
        _print0(f"bench: {what} (report.md lists each check)", file=sys.stderr)
        return 1
    return 0


def cmd_stability(args):
    """Exit 0 once the map is computed: failed points are part of the product, not an error."""
    from fem_granular.output.log import setup_logging

    setup_logging("ERROR")  # each failed point is reported in the map, not logged as an error
    from fem_granular.parallel import Groups

    module = importlib.import_module(f"fem_granular.stability.{args.scene}")
    groups = Groups(args.ranks_per_point)
    _, out = _report(args, Path("bench") / "out" / "stability" / args.scene,
                     lambda folder: module.run(folder, quick=args.quick,
                                               log=lambda line: _print0(line, file=sys.stderr), groups=groups))
    _print0(f"stability: report in {out / 'report.md'}", file=sys.stderr)
    return 0


COMMANDS = {"run": cmd_run, "validate": cmd_validate, "schema": cmd_schema, "sweep": cmd_sweep, "bench": cmd_bench,
            "stability": cmd_stability}


EXIT_INTERNAL = 1
AGREE_TIMEOUT_S = 20.0
"""How long a rank that failed waits for the others before it ends them all (an error that reached
only some ranks would otherwise leave the rest waiting in a collective forever)."""


def _one_line(error):
    return " ".join(str(error).split())


def _finish_together(code, message, comm=MPI.COMM_WORLD):
    """Every rank ends here. When all arrive (a non-blocking barrier, polled), rank 0 prints the first
    message and all return the worst code; a rank left waiting ends the whole job (MPI_Abort), so an
    error found on one rank never hangs the others."""
    if comm.size == 1:
        if message:
            print(message, file=sys.stderr, flush=True)
        return code
    request = comm.Ibarrier()
    deadline = time.monotonic() + AGREE_TIMEOUT_S
    while not request.Test():
        if code and time.monotonic() > deadline:  # (a rank that succeeded waits as long as the others work)
            if message:
                print(f"[rank {comm.rank}] {message}", file=sys.stderr, flush=True)
            print(f"[rank {comm.rank}] fem-granular: the other ranks did not finish with this one; ending the job",
                  file=sys.stderr, flush=True)
            comm.Abort(code or EXIT_INTERNAL)
        time.sleep(0.01)
    outcomes = comm.allgather((code, message))
    if comm.rank == 0:
        shown = next((m for c, m in outcomes if m), None)
        if shown:
            print(shown, file=sys.stderr, flush=True)
    return max(c for c, _ in outcomes)


def _check_text(argv):
    """Arguments that are not UTF-8 (bytes the shell passed through) are refused before any library sees them."""
    for arg in argv:
        try:
            arg.encode("utf-8")
        except UnicodeEncodeError:
            raise CaseError(f"argument {arg.encode('utf-8', 'backslashreplace').decode()!r}: not UTF-8 text") from None


HOLDS_STOP_FLAG = ("run", "sweep")
"""Commands that take SIGINT/SIGTERM as 'stop at the next step' from their first line to their last, so
that no signal falls between two runs (a sweep's points) or after the last step (the default handler
would kill the process there, exit 143)."""


def _without_petsc_signal_handler():
    """Ask PETSc, before it starts, not to install signal handlers of its own (PETSC_OPTIONS)."""
    import os

    options = os.environ.get("PETSC_OPTIONS", "")
    if "-no_signal_handler" not in options.split():
        os.environ["PETSC_OPTIONS"] = f"{options} -no_signal_handler".strip()


def main(argv=None):
    args = _parser().parse_args(argv)
    comm = MPI.COMM_WORLD
    agree = comm.Dup() if comm.size > 1 else comm  # the final agreement's own communicator: it cannot match
    try:                                           # a collective that another rank is still waiting in
        _check_text(sys.argv[1:] if argv is None else argv)
        if args.command in HOLDS_STOP_FLAG:
            if argv is None:  # the program: PETSc leaves the signals to it (its handler, popped at PetscFinalize,
                _without_petsc_signal_handler()  # would put the default back while MPI finalises)
            from fem_granular.solve import stop  # (dolfinx and PETSc load here, after the arguments are checked)

            if argv is None:  # the program itself: the signals stay taken until the process exits
                stop.SIGNALS.hold()
                code, message = COMMANDS[args.command](args), None
            else:  # (called from Python: the caller's handlers come back)
                with stop.SIGNALS:
                    code, message = COMMANDS[args.command](args), None
            if code == 0 and stop.SIGNALS.received:  # (it came after the last step: nothing was left to stop)
                message = (f"fem-granular: {stop.SIGNALS.received} received after the {args.command} had "
                           "finished: its results are complete")
            stop.SIGNALS.ended = True
            if argv is None:  # the work is done: a signal while the interpreter and MPI finalise is ignored
                for sig in stop.STOP_SIGNALS:  # (Python keeps SIG_IGN at its end, unlike its own handlers)
                    signal.signal(sig, signal.SIG_IGN)
        else:
            code, message = COMMANDS[args.command](args), None
    except CaseError as error:
        code, message = EXIT_BAD_CASE, f"fem-granular: error: {_one_line(error)}"
    except KeyboardInterrupt:
        code, message = EXIT_INTERRUPTED, f"fem-granular: interrupted (SIGINT) during '{args.command}'; nothing kept"
    except BrokenPipeError:  # (the reader of stdout went away: `fem-granular schema collapse | head`)
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        code, message = 0, None
    except Exception:  # a bug: the traceback, and no rank left waiting for this one
        traceback.print_exc()
        sys.stderr.flush()
        if comm.size > 1:
            comm.Abort(EXIT_INTERNAL)
        return EXIT_INTERNAL
    return _finish_together(code, message, agree)
