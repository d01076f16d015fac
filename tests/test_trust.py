"""A case file is data, and "converged" means converged: each test here failed before its fix.

A case may not run code or write outside its run folder (PETSc options that load modules or open
files); a solve counts only when its residual meets the stated tolerance, whatever reason PETSc
gives, and a run only when its own balances hold; nothing the program did not write is deleted;
a full disk, a signal, a FIFO or a damaged checkpoint ends a run with a message and an exit code,
never a traceback.
"""

import errno
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import ufl
from conftest import CASES, ROOT, without_launcher_report
from dolfinx import fem, mesh
from mpi4py import MPI

from fem_granular.case import CaseError, load_case
from fem_granular.case import petsc_policy
from fem_granular.output.run_dir import MARKER, OutputPathError, OutputWriteError, RunDirectory, foreign_files, writing
from fem_granular.solve.snes import NonlinearSolver, SolveError

INCLINE = CASES / "incline" / "single_first_order.yaml"
FIGURE = CASES / "incline" / "fig2_first_order.yaml"
COLUMN = CASES / "vibrocell" / "column_V3_gd.yaml"
WALLS = CASES / "vibrocell" / "walls_V3_gd.yaml"
COLLAPSE = CASES / "collapse" / "a1.yaml"
COARSE_COLLAPSE = ["--set", "h_over_d=1.75", "--set", "t_end=0.3", "--set", "every_steps=3", "--set", "plots=false"]


def _env(**extra):
    return dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""), **extra)


def _refused(result, *words):
    """Exit 2 with one 'fem-granular: error:' line holding every word."""
    assert result.returncode == 2, result.stderr
    lines = [line for line in without_launcher_report(result.stderr).splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("fem-granular: error:"), result.stderr
    for word in words:
        assert word in lines[0], (word, lines[0])
    return lines[0]


def _tree(folder):
    return {str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns) for p in Path(folder).rglob("*")}


# ---- a case file is data: PETSc options ---------------------------------------------------------

def test_a_petsc_python_type_never_imports_anything(tmp_path, cli, write_case):
    """pc_type python + pc_python_type made petsc4py import a module of the current folder during validate."""
    (tmp_path / "payload.py").write_text("open('PAYLOAD_RAN', 'w').write('x')\nclass X:\n    pass\n")
    case = load_case(INCLINE)[1]
    case["solver"] = {"petsc_options": {"pc_type": "python", "pc_python_type": "payload.X"}}
    path = write_case(case)
    for command in (["validate", path], ["run", path, "-o", tmp_path / "out"]):
        _refused(cli(command, cwd=tmp_path), "solver.petsc_options")
    assert not (tmp_path / "PAYLOAD_RAN").exists() and not (tmp_path / "out").exists()


@pytest.mark.parametrize("option", ["snes_monitor", "snes_view", "ksp_view", "ksp_monitor", "snes_converged_reason"])
def test_a_monitor_or_view_cannot_write_a_file(tmp_path, cli, option):
    """snes_monitor ':FILE' emptied any file during validate; snes_view ':FILE' replaced it during run."""
    victim = tmp_path / "victim.txt"
    victim.write_text("years of work")
    for command in ("validate", "run"):
        args = [command, INCLINE, "--set", f"solver.petsc_options.{option}=:{victim}"]
        _refused(cli(args + (["-o", tmp_path / "out"] if command == "run" else [])), option, "log")
    assert victim.read_text() == "years of work" and not (tmp_path / "out").exists()


@pytest.mark.parametrize("key, value, why", [
    ("ksp_type", "python", "loads code"), ("snes_type", "python", "loads code"), ("pc_type", "shell", "loads code"),
    ("pc_python_type", "m.X", "loads code"), ("snes_linesearch_python_type", "m.X", "loads code"),
    ("mat_mumps_icntl_1", 6, "output stream"), ("mat_mumps_icntl_22", 1, "out-of-core"),
    ("options_file", "x.txt", "further options"), ("help", None, "further options"),
    ("log_view", None, "writes files"), ("on_error_attach_debugger", None, "another program"),
    ("snes_monitor_lg_residualnorm", None, "writes files or draws"), ("fieldsplit_0_pc_type", "python", "loads code"),
    ("snes_rtol", 0.5, "at most"), ("snes_atol", 1.0, "at most"), ("snes_rtol", -1, ">= 0"),
    ("snes_monitr", None, "snes_monitor"), ("snes_view", "ascii:out.txt", "log only"), ("snes_max_it", "many", "integer"),
])
def test_the_option_policy_refuses_what_acts(key, value, why):
    with pytest.raises(ValueError, match=why):
        petsc_policy.check_option(key, value)


@pytest.mark.parametrize("key, value", [
    ("snes_monitor", None), ("snes_monitor", "::ascii_info_detail"), ("ksp_converged_reason", ""),
    ("snes_rtol", "1e-8"), ("snes_max_it", 80), ("pc_type", "lu"), ("pc_factor_mat_solver_type", "superlu_dist"),
    ("mat_mumps_icntl_14", 50), ("mat_mumps_icntl_28", 2), ("mat_mumps_icntl_29", 1), ("mat_mumps_cntl_1", 0.01),
    ("fieldsplit_1_pc_type", "jacobi"), ("fieldsplit_0_ksp_type", "preonly"), ("pc_fieldsplit_detect_saddle_point", True),
    ("ksp_gmres_restart", 200), ("mg_levels_ksp_type", "chebyshev"), ("sub_pc_type", "ilu"),
])
def test_the_option_policy_takes_the_solver_families(key, value):
    assert petsc_policy.check({key: value}) == {key: value}


def test_every_bundled_case_and_bench_path_obeys_the_option_policy():
    from fem_granular.bench.scaling import LINEAR_PATHS

    for path in sorted(CASES.rglob("*.yaml")):
        petsc_policy.check(load_case(path)[0].solver.petsc_options)
    for options in LINEAR_PATHS.values():
        petsc_policy.check(options)


# ---- converged means converged --------------------------------------------------------------------

def _cubic(u0, options):
    msh = mesh.create_unit_interval(MPI.COMM_SELF, 4)
    V = fem.functionspace(msh, ("Lagrange", 1))
    u = fem.Function(V)
    u.x.array[:] = u0
    F = (u ** 3 - 8.0) * ufl.TestFunction(V) * ufl.dx
    return u, NonlinearSolver(F, u, name="cubic_", petsc_options=options)


def test_a_small_step_with_a_large_residual_is_not_convergence():
    """snes_stol 0.5: PETSc calls the first Newton step from u = 3 CONVERGED_SNORM_RELATIVE, at |F| ~ 1."""
    u, solver = _cubic(3.0, {"snes_stol": 0.5, "snes_atol": 1e-10, "snes_rtol": 1e-10})
    with pytest.raises(SolveError) as caught:
        solver.solve()
    assert caught.value.stalled and "above the tolerance" in str(caught.value)
    assert np.allclose(u.x.array, 3.0)  # the state is left where the solve started
    u, solver = _cubic(3.0, {"snes_atol": 1e-10, "snes_rtol": 1e-10})  # the same solve, converged
    solver.solve()
    assert np.allclose(u.x.array, 2.0)


@pytest.mark.parametrize("override", ["physics.Xi_1=1e6", "physics.G_y=1e6"])
def test_a_stalled_newton_inside_the_schema_is_a_failed_run(tmp_path, cli, override):
    """Xi_1 = 1e6 and G_y = 1e6 stalled at |F| ~ 2e-2 and exited 0."""
    out = tmp_path / "run"
    result = cli(["run", FIGURE, "--set", override, "-o", out])
    assert result.returncode == 3, result.stderr
    assert "above the tolerance" in result.stderr and "Traceback" not in result.stderr
    assert not out.exists() and (tmp_path / "run.partial" / "FAILED.txt").exists()


@pytest.mark.parametrize("values", ["[0.9,100.0]", "[-1,0.9]", "[0,0.9]", "[3,0.9]"])
def test_figure_values_obey_the_bounds_of_their_parameter(tmp_path, cli, values):
    """sigma = 100 in figure.values ran 'converged in 0 iterations' and copied sigma = 0.9's results."""
    _refused(cli(["validate", FIGURE, "--set", f"figure.values={values}"]), "figure.values", "physics.sigma")


@pytest.mark.parametrize("override", ["steady.tol=1", "steady.inner_rtol=0.5", "steady.tol=1e-3"])
def test_tolerances_that_pass_any_answer_are_refused(cli, override):
    """steady.tol = 1 exited 0 with an energy balance off by -5.45; inner_rtol = 0.5 with a mass error 0.054."""
    _refused(cli(["validate", COLUMN, "--set", override]), override.split("=")[0])


def test_a_state_that_fails_its_balances_is_not_a_result():
    from fem_granular.errors import ConservationError
    from fem_granular.scenes.vibrocell.scene import BALANCE_LIMIT, check_balances

    class Steady:
        case = load_case(COLUMN)[0]

    check_balances(Steady, {"mass_error": 3e-10, "energy_balance_residual": 9e-9}, "column")
    for diag in ({"mass_error": 0.054, "energy_balance_residual": 9e-9},
                 {"mass_error": 3e-10, "energy_balance_residual": -5.45},
                 {"mass_error": float("nan"), "energy_balance_residual": 0.0}):
        with pytest.raises(ConservationError, match=f"at most {BALANCE_LIMIT:g}"):
            check_balances(Steady, diag, "column")


def test_a_diverged_iterate_is_not_called_a_packed_bed():
    from fem_granular.scenes.vibrocell import scene

    class Fake:
        log_density, log_temperature = True, True

        def density(self, value):
            return value

    for phi, words in ((6.191e18, "diverged, it is not a packed bed"), (1.2, "no volume fraction"),
                       (0.7, "the bed has packed")):
        original = scene._extreme
        scene._extreme = lambda problem, index, largest: (phi, "(0, 5)")
        try:
            assert words in scene.inadmissibility(Fake())
        finally:
            scene._extreme = original


# ---- restarts -------------------------------------------------------------------------------------

VIBRO = ["--set", "mode=transient", "--set", "cells_y=40", "--set", "transient.t_end=1", "--set", "transient.dt=0.01",
         "--set", "every_steps=4", "--set", "plots=false"]


@pytest.fixture(scope="module")
def stopped(tmp_path_factory, cli):
    """A vibrocell transient stopped after 7 steps (t = 0.07 or so): its DIR.partial with checkpoints."""
    root = tmp_path_factory.mktemp("stopped")
    result = cli(["run", COLUMN, *VIBRO, "--set", "stop_after_steps=7", "-o", root / "cut"])
    assert result.returncode == 4, result.stderr
    return root / "cut.partial"


def _copy_with_meta(stopped, folder, edit):
    """A copy of the stopped run whose newest checkpoint's metadata went through ``edit(meta)``."""
    shutil.copytree(stopped, folder)
    for path in sorted((folder / "checkpoint").glob("step_*.npz"))[:-1]:
        path.unlink()  # (the older one would be resumed from instead)
    newest = sorted((folder / "checkpoint").glob("step_*.npz"))[-1]
    with np.load(newest, allow_pickle=False) as data:
        arrays = dict(data)
    meta = json.loads(str(arrays["meta"]))
    edited = edit(meta) if not getattr(edit, "arrays", False) else edit(meta, arrays)
    arrays["meta"] = np.array(json.dumps(meta if edited is None else edited))
    with open(newest, "wb") as handle:
        np.savez(handle, **arrays)
    return folder


def test_a_restart_may_not_end_before_its_checkpoint(stopped, cli, tmp_path):
    """--set transient.t_end=0.1 on a run stopped at t = 0.542 exited 0 with the state at 0.542."""
    folder = tmp_path / "early.partial"
    shutil.copytree(stopped, folder)
    _refused(cli(["run", COLUMN, *VIBRO, "--set", "transient.t_end=0.01", "--restart", folder]),
             "before the checkpoint's t")
    assert not (tmp_path / "early").exists()


@pytest.mark.parametrize("field, value, words", [("t", 1e9, "before the checkpoint's t"), ("t", -1e9, "stepper.t"),
                                                 ("dt_next", 0, "stepper.dt_next"), ("step", "7", "stepper.step")])
def test_an_edited_checkpoint_is_validated_like_case_input(stopped, cli, tmp_path, field, value, words):
    """t = 1e9 exited 0 after no step; t = -1e9 ran 24 464 steps; dt_next = 0 divided by zero."""
    folder = _copy_with_meta(stopped, tmp_path / "edited.partial", lambda m: m["stepper"].__setitem__(field, value))
    start = time.monotonic()
    _refused(cli(["run", COLUMN, *VIBRO, "--restart", folder], timeout=120), words)
    assert time.monotonic() - start < 120


def _short_history_column(meta, arrays):
    key = next(k for k in arrays if k.startswith("part.history."))
    arrays[key] = arrays[key][:-2]


_short_history_column.arrays = True


@pytest.mark.parametrize("edit", [lambda m: m.pop("stepper"), lambda m: m.pop("elapsed_s"), lambda m: [m],
                                  lambda m: m.__setitem__("elapsed_s", "long"),
                                  lambda m: m["parts"].__setitem__("history", "rows"), _short_history_column],
                         ids=["no stepper", "no elapsed_s", "a list", "a string for a number", "parts not a mapping",
                              "a short history column"])
def test_a_damaged_checkpoint_is_exit_2_not_a_traceback(stopped, cli, tmp_path, edit):
    folder = _copy_with_meta(stopped, tmp_path / "damaged.partial", edit)
    result = cli(["run", COLUMN, *VIBRO, "--restart", folder])
    assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr
    assert "checkpoint" in result.stderr.strip().splitlines()[-1]


# ---- the user's files -----------------------------------------------------------------------------

def test_a_rerun_keeps_the_users_notes(tmp_path, cli):
    """A rerun into a finished run folder deleted NOTES.md the user had added beside the results."""
    out = tmp_path / "run"
    assert cli(["run", INCLINE, "-o", out]).returncode == 0
    (out / "NOTES.md").write_text("what I saw")
    (out / "mine").mkdir()
    _refused(cli(["run", INCLINE, "-o", out]), "did not write", "NOTES.md", "mine/")
    assert (out / "NOTES.md").read_text() == "what I saw" and (out / "mine").is_dir()
    (out / "NOTES.md").unlink()
    (out / "mine").rmdir()
    assert cli(["run", INCLINE, "-o", out]).returncode == 0  # its own files only: replaced


def test_a_copied_summary_does_not_make_a_folder_a_run(tmp_path, cli):
    """-o mine with a summary.json copied in deleted thesis.tex and notebooks/."""
    mine = tmp_path / "mine"
    assert cli(["run", INCLINE, "-o", tmp_path / "a_run"]).returncode == 0
    mine.mkdir()
    shutil.copy(tmp_path / "a_run" / "summary.json", mine)
    (mine / "thesis.tex").write_text("chapter 1")
    (mine / "notebooks").mkdir()
    _refused(cli(["run", INCLINE, "-o", mine]), "not a fem-granular run folder")
    assert (mine / "thesis.tex").read_text() == "chapter 1" and (mine / "notebooks").is_dir()


def test_the_manifest_accounts_for_what_a_run_wrote(tmp_path):
    run = RunDirectory(tmp_path / "r")
    run.write_text("a.txt", "x")
    run.own("checkpoint/")
    (run.staging / "checkpoint").mkdir()
    (run.staging / "checkpoint" / "step_0000001.npz").write_text("y")
    (run.staging / "b.csv.tmp").write_text("a write cut short")  # not listed: b.csv was never finished
    assert foreign_files(run.staging) == ["b.csv.tmp"]
    (run.staging / "b.csv.tmp").unlink()
    run.finish({"x": 1})
    final = tmp_path / "r"
    assert foreign_files(final) == [] and json.loads((final / MARKER).read_text())["files"]
    (final / "extra").write_text("mine")
    assert foreign_files(final) == ["extra"]
    with pytest.raises(OutputPathError, match="did not write"):
        RunDirectory(final)


@pytest.mark.parametrize("command", [["stability", "incline", "--quick"], ["bench", "incline", "--quick"]])
def test_reports_never_replace_a_users_folder_or_file(tmp_path, cli, command):
    """stability/bench -o DIR replaced the user's DIR/report.md; -o FILE computed the map, then crashed."""
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "report.md").write_text("my report")
    start = time.monotonic()
    _refused(cli([*command, "-o", mine]), "not a fem-granular run folder")
    assert (mine / "report.md").read_text() == "my report"
    afile = tmp_path / "afile"
    afile.write_text("mine")
    _refused(cli([*command, "-o", afile]), "not a folder")
    assert afile.read_text() == "mine" and time.monotonic() - start < 60  # refused before any solve


# ---- a full disk ----------------------------------------------------------------------------------

def test_a_write_that_fails_leaves_no_temporary_file(tmp_path):
    target = tmp_path / "profiles.csv"
    target.write_text("the last good one")

    def full(tmp):
        tmp.write_text("half a ")
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(OutputWriteError, match="No space left"):
        writing(target, full)
    assert target.read_text() == "the last good one" and sorted(p.name for p in tmp_path.iterdir()) == ["profiles.csv"]


@pytest.mark.parametrize("case, args, limit", [(INCLINE, [], 8_000), (COLLAPSE, COARSE_COLLAPSE, 8_000),
                                               (COLLAPSE, COARSE_COLLAPSE, 200_000)],
                         ids=["incline", "collapse fields", "collapse checkpoint"])
def test_a_full_disk_is_a_failed_run_with_a_message(tmp_path, cli, case, args, limit):
    """ENOSPC while writing profiles.csv or a checkpoint was a traceback; the .tmp stayed, no FAILED.txt;
    HDF5's failed writes ended in an abort (a file size limit fails writes as a full disk does)."""
    assert cli(["run", case, *args, "--set", "t_end=0.02" if case == COLLAPSE else "title=warm", "-o",
                tmp_path / "warm"]).returncode == 0  # (the JIT cache is written without the limit)
    out = tmp_path / "run"
    # the limit is set once MPI is up (its shared-memory files are larger than the limit), then the CLI runs
    script = (f"import resource, signal, sys\nfrom mpi4py import MPI\nsignal.signal(signal.SIGXFSZ, signal.SIG_IGN)\n"
              f"resource.setrlimit(resource.RLIMIT_FSIZE, ({limit}, {limit}))\nfrom fem_granular.cli import main\n"
              f"sys.exit(main({['run', str(case), *args, '-o', str(out)]!r}))\n")
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=_env(), cwd=ROOT,
                            timeout=600)
    assert result.returncode == 3, result.stderr
    assert "Traceback" not in result.stderr and ("cannot write" in result.stderr or "size limit" in result.stderr)
    partial = tmp_path / "run.partial"
    assert not out.exists() and (partial / "FAILED.txt").exists()
    assert not list(partial.rglob("*.tmp"))
    if limit == 200_000:  # the fields fit, a checkpoint did not: the older checkpoints stay whole
        for path in partial.glob("checkpoint/step_*.npz"):
            with np.load(path) as data:
                assert "meta" in data.files


# ---- signals, FIFOs, environments -----------------------------------------------------------------

def _children(pid):
    found = []
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit():
            try:
                stat = (proc / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                found.append((int(proc.name), stat.split("(", 1)[1].split(")")[0]))
    return found


def _descendants(pid):
    out, todo = [], [pid]
    while todo:
        kids = _children(todo.pop())
        out += kids
        todo += [k for k, _ in kids]
    return out


def test_ctrl_c_during_compilation_is_an_interruption(tmp_path):
    """SIGINT to the process group during JIT compilation killed gcc too: CompileError traceback, exit 1."""
    out = tmp_path / "run"
    env = _env(XDG_CACHE_HOME=str(tmp_path / "cold_cache"))  # every form compiles
    process = subprocess.Popen([sys.executable, "-m", "fem_granular", "run", str(INCLINE), "-o", str(out)], cwd=ROOT,
                               env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)
    deadline = time.monotonic() + 120
    while process.poll() is None and time.monotonic() < deadline:
        if any(name in ("cc1", "gcc", "cc", "x86_64-linux-gnu-gcc") for _, name in _descendants(process.pid)):
            break
        time.sleep(0.02)
    assert process.poll() is None, "the run ended before it compiled anything"
    os.killpg(process.pid, signal.SIGINT)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 4, stderr
    assert "Traceback" not in stderr and "SIGINT" in stderr


def test_a_signal_after_the_last_step_is_no_kill(tmp_path):
    """SIGTERM after a run's last solve printed 'stopping...' and exited 0, or was killed (143)."""
    out = tmp_path / "run"
    process = subprocess.Popen([sys.executable, "-m", "fem_granular", "run", str(INCLINE), "-o", str(out)], cwd=ROOT,
                               env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    for line in process.stderr:
        lines.append(line)
        if " wrote " in line:
            process.send_signal(signal.SIGTERM)
            break
    _, rest = process.communicate(timeout=60)
    stderr = "".join(lines) + rest
    assert process.returncode == 0, stderr  # (not 143 / -15: killed while MPI finalised)
    assert (out / "summary.json").exists() and "Traceback" not in stderr
    if "stopping at the end of this step" in stderr:  # (seen before the run's end: it says the run had finished)
        assert "after the run had finished: its results are complete" in stderr


def test_a_fifo_as_the_case_file_is_refused_at_once(tmp_path, cli):
    fifo = tmp_path / "case.yaml"
    os.mkfifo(fifo)
    start = time.monotonic()
    _refused(cli(["validate", fifo], timeout=60), "FIFO")
    assert time.monotonic() - start < 60


@pytest.mark.parametrize("variable, value", [("XDG_CACHE_HOME", "/dev/null/x"), ("HOME", "/dev/null")])
def test_an_unusable_cache_or_home_is_named(tmp_path, variable, value):
    env = _env(**{variable: value})
    env.pop("XDG_CACHE_HOME" if variable == "HOME" else "", None)
    env.pop("XDG_CONFIG_HOME" if variable == "HOME" else "", None)
    result = subprocess.run([sys.executable, "-m", "fem_granular", "run", str(INCLINE), "-o", str(tmp_path / "r")],
                            capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    _refused(result, variable)
    assert not (tmp_path / "r").exists() and not (tmp_path / "r.partial").exists()


# ---- loose checks -----------------------------------------------------------------------------

def test_a_vibrocell_first_step_above_dt_max_is_refused(cli):
    """transient.dt = 10 with dt_max = 0.1 took one step of dt = 2."""
    _refused(cli(["validate", COLUMN, "--set", "mode=transient", "--set", "transient.dt=10", "--set",
                  "transient.dt_max=0.1"]), "transient.dt")


@pytest.mark.parametrize("args, words", [(["--max-dofs", "-5"], "max-dofs"), (["-o", ""], "--output ''"),
                                         (["-o", "/"], "/")])
def test_command_line_values_that_mean_nothing(tmp_path, cli, args, words):
    result = cli(["run", INCLINE, *args], cwd=tmp_path)
    assert result.returncode == 2 and words in result.stderr and "Traceback" not in result.stderr, result.stderr
    assert not (tmp_path / "results").exists()  # (-o '' wrote to the default folder)


def test_the_python_api_names_a_string_given_for_overrides():
    from fem_granular.run import load

    with pytest.raises(CaseError, match="a dict"):
        load(INCLINE, "sigma=0.8")


def test_options_of_a_solver_never_solved_are_not_left_behind(tmp_path, cli):
    """A failed 2D cell (its column stopped) left the cell solver's options: 'Option left' at exit."""
    result = cli(["run", WALLS, "--set", "steady.max_steps=2", "--set", "solver.petsc_options.mat_mumps_icntl_14=50",
                  "-o", tmp_path / "r"])
    assert result.returncode == 3, result.stderr
    assert "Option left" not in result.stderr and "options you set that were not used" not in result.stderr


# ---- property-based: checkpoint metadata, signals during sweeps -----------------------------------

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

META_PATHS = ["stepper.t", "stepper.step", "stepper.dt_next", "stepper.dt_previous", "stepper.newton_iterations",
              "stepper.rejected", "stepper.steps_kept", "stepper.finished_by", "stepper", "elapsed_s", "ranks",
              "restarts", "parts", "parts.history", "functions", "format", "written", "case", "case.scene",
              "provenance", "reason"]
JUNK = [None, "x", -1, 0, 1, 3, 1.5, 1e300, -1e300, 1e-300, [], {}, True, "nan", [1, 2], {"a": 1}]


def _edit_at(path, op, value):
    def edit(meta):
        node, parts = meta, path.split(".")
        for part in parts[:-1]:
            node = node[part]
        if op == "delete":
            node.pop(parts[-1], None)
        else:
            node[parts[-1]] = value
    return edit


@settings(max_examples=60, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(path=st.sampled_from(META_PATHS), op=st.sampled_from(["delete", "set", "set"]), value=st.sampled_from(JUNK))
def test_fuzzed_checkpoint_metadata_is_refused_or_usable(stopped, tmp_path_factory, path, op, value):
    """check_restart on a checkpoint whose metadata was edited: accepted (a valid state), or CheckpointError
    naming the entry; never another exception."""
    from fem_granular.solve.checkpoint import CheckpointError, check_restart

    folder = _copy_with_meta(stopped, tmp_path_factory.mktemp("meta") / "m.partial", _edit_at(path, op, value))
    case = load_case(COLUMN, [a for a in VIBRO if a != "--set"])[0]
    try:
        _, _, meta = check_restart(folder, case)
    except CheckpointError:
        return
    stepper = meta["stepper"]
    assert stepper["t"] >= 0 and stepper["dt_next"] > 0 and isinstance(stepper["step"], int)


@settings(max_examples=2, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(sig=st.sampled_from([signal.SIGINT, signal.SIGTERM]), delay=st.floats(0.0, 1.0))
def test_a_signal_during_a_sweep_stops_the_sweep(tmp_path_factory, sig, delay):
    """SIGINT/SIGTERM to a sweep was acknowledged, then forgotten by the next point in 7 of 11 tries."""
    root = tmp_path_factory.mktemp("sweep")
    out = root / "sw"
    # three transient columns of about 2 s each (1250 steps)
    args = ["--grid", "base.V_star=2.5,3,3.5", "--set", "mode=transient", "--set", "cells_y=40", "--set",
            "transient.t_end=25", "--set", "transient.dt_max=0.02", "--set", "plots=false"]
    process = subprocess.Popen([sys.executable, "-m", "fem_granular", "sweep", str(COLUMN), *args, "-o", str(out)],
                               cwd=ROOT, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    staging = root / "sw.partial"
    deadline = time.monotonic() + 120
    while not list(staging.glob("base.V_star=*")) and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    time.sleep(delay)
    assert process.poll() is None, "the sweep ended before the signal"
    process.send_signal(sig)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 4, stderr
    done = [p for p in staging.glob("base.V_star=*") if (p / "summary.json").exists()]
    assert len(done) < 3 and not out.exists() and "--restart" in (staging / "INCOMPLETE.txt").read_text()
    resumed = subprocess.run([sys.executable, "-m", "fem_granular", "sweep", str(COLUMN), *args, "--restart",
                              str(staging)], cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0 and len(list(out.glob("base.V_star=*/summary.json"))) == 3, resumed.stderr
