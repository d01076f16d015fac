"""Faults and hostile input: no data lost, no false success, no hang. One test per defect found,
each of which failed before its fix (the numbers are the defects of the fault report)."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from conftest import CASES, ROOT, _mpirun_prefix, without_launcher_report

from fem_granular.case import CaseError, load_case
from fem_granular.cli import point_name
from fem_granular.output.run_dir import MARKER, OutputPathError, RunDirectory
from fem_granular.solve.continuation import march

INCLINE = CASES / "incline" / "single_first_order.yaml"
COLUMN = CASES / "vibrocell" / "column_V3_gd.yaml"
COLLAPSE = CASES / "collapse" / "a1.yaml"
PROMPT_S = 120  # a probe that must be refused or stop promptly


def _tree(folder):
    """Every path under ``folder`` with its size and mtime (what a run must not touch)."""
    return {str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns) for p in Path(folder).rglob("*")}


def _one_line_refusal(result, *words):
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr + result.stdout, result.stderr
    lines = [line for line in without_launcher_report(result.stderr).splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("fem-granular: error:"), result.stderr
    for word in words:
        assert word in lines[0], (word, lines[0])
    return lines[0]


# ---- 1. data loss --------------------------------------------------------------------------------

def test_output_dot_keeps_the_users_files(tmp_path, cli):
    work = tmp_path / "p"
    work.mkdir()
    (work / "keep").write_text("x")
    (work / "c.yaml").write_text(INCLINE.read_text())
    before = _tree(work)
    _one_line_refusal(cli(["run", "c.yaml", "--output", "."], cwd=work), "current directory")
    case = yaml.safe_load(INCLINE.read_text())
    case["output"] = {"directory": "."}
    (work / "c.yaml").write_text(yaml.safe_dump(case))
    before = _tree(work)
    _one_line_refusal(cli(["run", "c.yaml"], cwd=work), "current directory")
    assert _tree(work) == before and not (tmp_path / "p.partial").exists()


def test_a_folder_that_is_not_a_run_is_never_replaced(tmp_path, cli):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("years of work")
    _one_line_refusal(cli(["run", INCLINE, "-o", mine]), "not a fem-granular run folder")
    assert (mine / "thesis.tex").read_text() == "years of work" and not (tmp_path / "mine.partial").exists()
    partial = tmp_path / "other.partial"  # a user's folder that happens to end in .partial
    partial.mkdir()
    (partial / "data").write_text("y")
    _one_line_refusal(cli(["run", INCLINE, "-o", tmp_path / "other"]), "not a fem-granular run folder")
    assert (partial / "data").read_text() == "y"


def test_a_finished_run_is_replaced_by_the_next(tmp_path, cli):
    out = tmp_path / "run"
    for _ in range(2):
        result = cli(["run", INCLINE, "-o", out])
        assert result.returncode == 0, result.stderr
    assert (out / MARKER).is_file() and (out / "summary.json").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]  # no staging or replaced copy left over


def test_an_output_folder_holding_the_case_file_is_refused(tmp_path, cli):
    out = tmp_path / "out"
    RunDirectory(out).finish({"x": 1})  # a finished run of ours, with the user's case file put inside
    (out / "c.yaml").write_text(INCLINE.read_text())
    _one_line_refusal(cli(["run", out / "c.yaml", "-o", out]), "c.yaml")
    assert (out / "c.yaml").exists()


def test_sweep_values_cannot_leave_the_sweep_folder(tmp_path, cli):
    victim = tmp_path / "v2"
    victim.mkdir()
    (victim / "keep").write_text("z")
    result = cli(["sweep", INCLINE, "--grid", "title=x/../../v2", "--output", tmp_path / "out" / "sw"],
                 cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert (victim / "keep").read_text() == "z"
    points = [p for p in (tmp_path / "out" / "sw").iterdir() if p.is_dir()]
    assert len(points) == 1 and "/" not in points[0].name and (points[0] / "summary.json").exists()


def test_point_names_are_safe_and_distinct():
    assert point_name({"sigma": 0.9}) == "sigma=0.9"
    names = {point_name({"title": t}) for t in ("a/b", "a:b", "a b", "..", "/", "é")}
    assert len(names) == 6
    assert all("/" not in n and not n.startswith(".") and len(n) <= 120 for n in names)
    assert len(point_name({"title": "x" * 500})) <= 120


# ---- 2. NaN states reported as success --------------------------------------------------------

@pytest.mark.parametrize("override", ["initial.Theta=1e300", "base.V_star=1e200"])
def test_a_non_finite_state_is_a_failure(tmp_path, cli, override):
    out = tmp_path / "run"
    result = cli(["run", COLUMN, "--set", override, "-o", out], timeout=PROMPT_S)
    assert result.returncode == 3, result.stderr
    assert "not finite" in result.stderr and "Traceback" not in result.stderr
    assert not out.exists() and (tmp_path / "run.partial" / "FAILED.txt").exists()


@pytest.mark.parametrize("override", ["initial.Theta=-5", "initial.Theta=0", "initial.Theta=.nan",
                                      "base.V_star=.inf"])
def test_impossible_initial_values_are_bad_input(tmp_path, cli, override):
    out = tmp_path / "run"
    _one_line_refusal(cli(["run", COLUMN, "--set", override, "-o", out]), override.split("=")[0])
    assert not out.exists() and not (tmp_path / "run.partial").exists()


# ---- 3. MPI: an error on one rank reaches every rank ------------------------------------------

@pytest.mark.parametrize("where", ["file", "under_file", "unwritable"])
def test_bad_output_paths_end_every_rank(tmp_path, cli, where):
    target = tmp_path / "afile"
    target.write_text("mine")
    output = {"file": target, "under_file": target / "sub", "unwritable": Path("/proc/fem_granular_probe/out")}[where]
    start = time.monotonic()
    result = cli(["run", INCLINE, "-o", output], ranks=2, timeout=PROMPT_S)
    _one_line_refusal(result, str(output))
    assert time.monotonic() - start < PROMPT_S and target.read_text() == "mine"


def test_an_error_on_one_rank_ends_the_job(tmp_path):
    """Rank 1 fails while rank 0 waits in a collective: the failing rank ends the job (MPI_Abort)."""
    script = ("from mpi4py import MPI\nimport fem_granular.cli as cli\ncli.AGREE_TIMEOUT_S = 2\n"
              "comm = MPI.COMM_WORLD\nagree = comm.Dup()\n"
              "if comm.rank == 0:\n    comm.barrier()\n"
              "else:\n    raise SystemExit(cli._finish_together(3, 'fem-granular: error: rank 1 only', agree))\n")
    command = [*_mpirun_prefix(2), sys.executable, "-c", script]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    result = subprocess.run(command, capture_output=True, text=True, timeout=PROMPT_S, env=env)
    assert result.returncode != 0 and "rank 1 only" in result.stderr


# ---- 4. non-finite parameters, endless continuation --------------------------------------------

@pytest.mark.parametrize("override", ["physics.Xi_2=inf", "physics.Xi_2=.inf", "physics.kappa=.inf",
                                      "physics.G_x=.nan", "sigma=1e400"])
def test_non_finite_numbers_are_bad_input(tmp_path, cli, override):
    _one_line_refusal(cli(["run", INCLINE, "--set", override, "-o", tmp_path / "r"], timeout=PROMPT_S),
                      "finite number")


def test_continuation_refuses_a_non_finite_target():
    with pytest.raises(ValueError, match="finite"):
        march(lambda context: 1, lambda value: None, 0.0, float("inf"))


# ---- 5. concurrent runs into one folder -----------------------------------------------------

def test_a_second_run_into_a_busy_folder_is_refused(tmp_path, cli):
    out = tmp_path / "run"
    holder = RunDirectory(out)  # this process holds the folder, as a running run does
    result = cli(["run", INCLINE, "-o", out])
    _one_line_refusal(result, "in use by another run", f"pid {os.getpid()}")
    assert sorted(p.name for p in holder.staging.iterdir()) == [MARKER]
    holder.fail(RuntimeError("test"))  # released: a killed run's folder is free again
    result = cli(["run", INCLINE, "-o", out])
    assert result.returncode == 0, result.stderr


def test_the_lock_is_taken_in_this_process_too(tmp_path):
    out = tmp_path / "run"
    RunDirectory(out)
    with pytest.raises(OutputPathError, match="in use"):
        RunDirectory(out)


# ---- 6. tracebacks where exit 2 is owed ------------------------------------------------------

@pytest.mark.parametrize("content", [b"scene: incline\ntitle: caf\xe9\n", bytes(range(256)) * 4, b"\xff\xfe\x00"])
def test_case_files_that_are_not_utf8(tmp_path, cli, content):
    path = tmp_path / "c.yaml"
    path.write_bytes(content)
    _one_line_refusal(cli(["run", path, "-o", tmp_path / "r"]), "not UTF-8")
    assert not (tmp_path / "r").exists()


def test_an_output_name_too_long_for_partial(tmp_path, cli):
    out = tmp_path / ("a" * 250)
    _one_line_refusal(cli(["run", INCLINE, "-o", out]), "255")


@pytest.mark.parametrize("case, override", [(COLLAPSE, "mesh.width=inf"), (COLUMN, "cell.height=inf"),
                                            (COLUMN, "initial.Theta=nan"), (COLLAPSE, "physics.mu_inf=inf")])
def test_values_validate_accepted_and_the_run_crashed_on(tmp_path, cli, case, override):
    _one_line_refusal(cli(["validate", case, "--set", override]), override.split("=")[0])


# ---- 7. a signal during a steady solve ---------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_during_pseudo_time_exits_4(tmp_path, sig):
    out = tmp_path / "run"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    process = subprocess.Popen([sys.executable, "-m", "fem_granular", "run", COLUMN, "--set", "mesh.cells_y=20000",
                                "-o", out], stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT)
    log = tmp_path / "run.partial" / "run.log"
    deadline = time.monotonic() + PROMPT_S
    while not (log.exists() and "step" in log.read_text()):  # inside the pseudo-time loop
        assert process.poll() is None and time.monotonic() < deadline
        time.sleep(0.2)
    process.send_signal(sig)
    sent = time.monotonic()
    _, stderr = process.communicate(timeout=PROMPT_S)
    assert process.returncode == 4, stderr
    assert time.monotonic() - sent < 30
    assert "Traceback" not in stderr and "Caught signal" not in stderr and "SNES reason" not in stderr
    assert "no resumable state" in stderr
    assert "Interrupted" in (tmp_path / "run.partial" / "INCOMPLETE.txt").read_text() and not out.exists()


# ---- 8. problem size ------------------------------------------------------------------------------

@pytest.mark.parametrize("case, overrides, key", [
    (COLLAPSE, ["mesh.width=1e4"], "mesh.width = 10000"),
    (CASES / "vibrocell" / "walls_V3_gd.yaml", ["mesh.cells_x=2000", "mesh.cells_y=100000"], "mesh.cells_y = 100000"),
])
def test_a_problem_too_large_is_refused_before_any_mesh(tmp_path, cli, case, overrides, key):
    out = tmp_path / "r"
    start = time.monotonic()
    result = cli(["run", case, *[part for o in overrides for part in ("--set", o)], "-o", out], timeout=PROMPT_S)
    _one_line_refusal(result, key, "dofs", "memory")
    assert time.monotonic() - start < 60 and not out.exists() and not (tmp_path / "r.partial").exists()


def test_max_dofs_is_the_users_to_set(tmp_path, cli):
    out = tmp_path / "r"
    _one_line_refusal(cli(["run", INCLINE, "--max-dofs", "100", "-o", out]), "--max-dofs")
    result = cli(["run", INCLINE, "--max-dofs", "100000", "-o", out])
    assert result.returncode == 0, result.stderr


# ---- 9. validation gaps ------------------------------------------------------------------------

def test_duplicate_yaml_keys_are_refused(tmp_path, cli):
    path = tmp_path / "c.yaml"
    path.write_text("scene: incline\nphysics:\n  sigma: 0.9\n  sigma: 0.8\n")
    _one_line_refusal(cli(["validate", path]), "'sigma' appears twice", "line 3")


@pytest.mark.parametrize("override", ["mesh.degree=true", "mesh.cells=false", "continuation.steps=true"])
def test_booleans_are_not_numbers(override):
    with pytest.raises(CaseError, match="boolean"):
        load_case(INCLINE, [override])


def test_dt_min_may_not_exceed_the_steps():
    with pytest.raises(CaseError, match="dt_min"):
        load_case(COLLAPSE, ["time.dt_min=0.5"])


def test_a_petsc_option_never_read_is_an_error(tmp_path, cli):
    from fem_granular.compat import petsc_option_used

    if petsc_option_used("no_such_option_anywhere") is None:
        pytest.skip("this petsc4py cannot tell which options were read (Options.used is new in 3.25)")
    out = tmp_path / "r"
    result = cli(["run", INCLINE, "--set", "solver.petsc_options.bogus_opt=1", "-o", out])
    assert result.returncode == 2, result.stderr
    assert "bogus_opt" in result.stderr.splitlines()[-1] and "unused database option" not in result.stderr
    assert not out.exists() and not (tmp_path / "r.partial").exists()
    good = cli(["run", INCLINE, "--set", "solver.petsc_options.snes_max_it=60", "-o", out])
    assert good.returncode == 0, good.stderr


def test_a_repeated_grid_key_is_refused(tmp_path, cli):
    _one_line_refusal(cli(["sweep", INCLINE, "--grid", "sigma=0.9", "--grid", "physics.sigma=0.8",
                           "-o", tmp_path / "sw"]), "already a grid axis")
    assert not (tmp_path / "sw").exists()


# ---- 10. messages ------------------------------------------------------------------------------

def test_nan_is_called_not_finite():
    with pytest.raises(CaseError, match="finite number") as error:
        load_case(COLUMN, ["physics.restitution=.nan"])
    assert "<=" not in str(error.value)


def test_a_block_named_as_a_value_lists_its_keys():
    with pytest.raises(CaseError, match="block") as error:
        load_case(INCLINE, ["mesh=5"])
    assert "mesh.cells" in str(error.value) and "no such key" not in str(error.value)


def test_the_summary_of_a_run_names_no_non_finite_value(tmp_path, cli):
    out = tmp_path / "r"
    result = cli(["run", INCLINE, "-o", out])
    assert result.returncode == 0, result.stderr
    text = (out / "summary.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    assert json.loads(text)["provenance"]["fem_granular"]


def test_a_sweep_with_failed_points_is_not_a_finished_sweep(tmp_path, cli):
    """A sweep whose points failed exits 3 and stays DIR.partial (sweep.csv says which; FAILED.txt gives
    the resume command) instead of becoming a final DIR with a summary.json."""
    out = tmp_path / "sw"
    result = cli(["sweep", INCLINE, "--grid", "sigma=0.9,1.0", "--set", "solver.petsc_options.snes_max_it=1",
                  "-o", out])
    assert result.returncode == 3, result.stderr
    partial = tmp_path / "sw.partial"
    assert not out.exists() and (partial / "sweep.csv").exists()
    failed = (partial / "FAILED.txt").read_text()
    assert "2 of 2 points failed" in failed and "--restart" in failed
