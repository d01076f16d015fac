"""Checkpoint and restart of time-dependent runs: a run stopped at a step and restarted equals the
uninterrupted run (serial: to round-off; on 2 ranks from a serial checkpoint: to solver tolerance),
SIGTERM leaves a resumable DIR.partial, and restarts that cannot be honoured exit 2."""

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import CASES, ROOT, csv_columns, h5_datasets

from fem_granular.solve.checkpoint import case_differences, match_points

EXIT_INTERRUPTED = 4
A1 = CASES / "collapse" / "a1.yaml"
# the coarsest a = 1 mesh, a short run with frequent frames and checkpoints; dt from the local error, whose
# estimate needs three levels and the two previous steps (the iteration count's control needs a subset of that)
COLLAPSE = ["--set", "h_over_d=1.75", "--set", "t_end=0.15", "--set", "fields_every=0.05", "--set", "every_steps=5",
            "--set", "plots=false", "--set", "time.control=error"]
STOP_AT = 11  # dt is still growing there, and BDF2 needs its previous states
COLUMN = CASES / "vibrocell" / "column_V3_gd.yaml"
VIBRO = ["--set", "mode=transient", "--set", "cells_y=40", "--set", "transient.t_end=1", "--set", "transient.dt=0.01",
         "--set", "every_steps=4", "--set", "plots=false"]
TIMINGS = ("wall_s", "setup_s", "solve_s", "solve_wall_s")


def _rows(path):
    with open(path) as handle:
        return list(csv.DictReader(handle))


def _summary(folder):
    return json.loads((folder / "summary.json").read_text())


def _assert_same_scalars(a, b, rtol, atol=0.0):
    """Every float of summary ``a`` (but the timings) in ``b`` to rtol/atol; ints, bools and strings equal."""
    for key, value in a.items():
        if isinstance(value, float) and key not in TIMINGS:
            assert b[key] == pytest.approx(value, rel=rtol, abs=atol), key
        elif isinstance(value, (int, bool, str)) and key not in ("case_file",):
            assert b[key] == value, key


@pytest.fixture(scope="module")
def collapse(tmp_path_factory, cli):
    """An uninterrupted coarse collapse, the same run stopped after STOP_AT steps, and its restart."""
    root = tmp_path_factory.mktemp("restart")
    full, cut = root / "full", root / "cut"
    result = cli(["run", A1, *COLLAPSE, "-o", full])
    assert result.returncode == 0, result.stderr
    result = cli(["run", A1, *COLLAPSE, "--set", f"stop_after_steps={STOP_AT}", "-o", cut])
    assert result.returncode == EXIT_INTERRUPTED, result.stderr
    partial = root / "cut.partial"
    stopped = {"marker": (partial / "INCOMPLETE.txt").read_text(), "stderr": result.stderr,
               "checkpoints": sorted(p.name for p in (partial / "checkpoint").glob("step_*.npz"))}
    shutil.copytree(partial, root / "serial_checkpoint.partial")  # for the 2-rank restart
    result = cli(["run", A1, *COLLAPSE, "--restart", partial])
    assert result.returncode == 0, result.stderr
    return root, stopped


def test_stopped_run_leaves_a_resumable_partial_folder(collapse):
    _, stopped = collapse
    assert stopped["checkpoints"] == ["step_0000010.npz", "step_0000011.npz"]  # every 5 steps, the stop; keep 2
    marker = stopped["marker"]
    assert f"after step {STOP_AT}" in marker and "--restart" in marker and "cut.partial" in marker
    assert "resume with: fem-granular run" in stopped["stderr"]


def test_restarted_collapse_equals_the_uninterrupted_run(collapse):
    root, _ = collapse
    full, restarted = root / "full", root / "cut"
    assert not (root / "cut.partial").exists() and not (restarted / "INCOMPLETE.txt").exists()
    a, b = _summary(full), _summary(restarted)
    assert b["restart"]["step"] == STOP_AT and b["restart"]["t"] > 0 and "restart" not in a
    assert a["steps"] == b["steps"] and a["newton_iterations"] == b["newton_iterations"]
    _assert_same_scalars(a, b, rtol=1e-12)
    da, db = csv_columns(full / "diagnostics.csv"), csv_columns(restarted / "diagnostics.csv")
    assert list(da) == list(db) and len(da["t"]) == a["steps"] + 1  # continuous: one row per step
    for key in da:
        assert np.allclose(db[key], da[key], rtol=1e-12, atol=1e-15), key
    assert _rows(full / "profiles.csv") == _rows(restarted / "profiles.csv")
    # the XDMF series is rewritten whole: every frame, the ones before the stop included
    fa, fb = h5_datasets(full / "fields.h5"), h5_datasets(restarted / "fields.h5")
    assert sorted(fa) == sorted(fb) and len([k for k in fa if k.startswith("Function/psi/")]) == 4
    for key in fa:
        assert np.allclose(fb[key], fa[key], rtol=1e-12, atol=1e-14), key


def test_restart_on_two_ranks_from_a_serial_checkpoint(collapse, cli):
    root, _ = collapse
    two = root / "two_ranks"
    result = cli(["run", A1, *COLLAPSE, "--restart", root / "serial_checkpoint.partial", "-o", two], ranks=2)
    assert result.returncode == 0, result.stderr
    a, b = _summary(root / "full"), _summary(two)
    assert b["provenance"]["mpi_ranks"] == 2 and b["restart"]["ranks_before"] == 1
    assert b["steps"] == a["steps"]
    # Newton stops at snes_rtol = 1e-8, so 1 and 2 ranks differ in the last digits of what they sum: a plain
    # 2-rank run differs from the serial one by 1e-9 in energy_residual (dolfinx 0.9; 1e-15 with 0.11), and
    # the 2-rank restart from the serial checkpoint equals that plain 2-rank run to 2e-16
    _assert_same_scalars({k: v for k, v in a.items() if k != "newton_iterations"}, b, rtol=1e-6, atol=1e-8)
    da, db = csv_columns(root / "full" / "diagnostics.csv"), csv_columns(two / "diagnostics.csv")
    for key in ("volume", "Ek_r", "Ek_z", "front", "height", "u_max", "energy_residual"):
        assert np.allclose(db[key], da[key], rtol=1e-6, atol=1e-8), key
    assert (root / "serial_checkpoint.partial").exists()  # --output: the source is left as it was


@pytest.mark.slow
def test_a_stopped_sweep_restarts_keeping_finished_points(tmp_path, cli):
    """A sweep stopped in its first point resumes it from the checkpoint, runs the rest, equals the
    uninterrupted sweep, and a second restart keeps every finished point untouched."""
    grid = ["--grid", "aspect_ratio=0.5,1"]
    full, cut = tmp_path / "full", tmp_path / "cut"
    result = cli(["sweep", A1, *grid, *COLLAPSE, "-o", full])
    assert result.returncode == 0, result.stderr
    result = cli(["sweep", A1, *grid, *COLLAPSE, "--set", f"stop_after_steps={STOP_AT}", "-o", cut])
    assert result.returncode == EXIT_INTERRUPTED, result.stderr
    assert "--restart" in result.stderr and not cut.exists()
    # the points run largest first (a = 1), so that one is stopped
    assert (tmp_path / "cut.partial" / "aspect_ratio=1.partial" / "INCOMPLETE.txt").exists()
    result = cli(["sweep", A1, *grid, *COLLAPSE, "--restart", tmp_path / "cut.partial"])
    assert result.returncode == 0, result.stderr
    assert "aspect_ratio=1 resumes" in result.stderr
    assert not (tmp_path / "cut.partial").exists()
    ref, got = _rows(full / "sweep.csv"), _rows(cut / "sweep.csv")
    assert [r["aspect_ratio"] for r in got] == [r["aspect_ratio"] for r in ref]
    for a, b in zip(ref, got):
        for key in ("runout", "final_height", "mass_drift", "steps"):
            assert float(b[key]) == pytest.approx(float(a[key]), rel=1e-9, abs=1e-13), key

    def point_files():
        return {str(p.relative_to(cut)): p.stat().st_mtime_ns for p in cut.glob("aspect_ratio=*/*") if p.is_file()}

    before = point_files()
    assert len(before) > 4
    result = cli(["sweep", A1, *grid, *COLLAPSE, "--restart", cut])
    assert result.returncode == 0, result.stderr
    assert result.stderr.count("kept (finished with the same case)") == 2
    assert point_files() == before
    assert _rows(cut / "sweep.csv") == got
    # a changed case is not kept: the point runs again
    result = cli(["sweep", A1, "--grid", "aspect_ratio=1", *COLLAPSE, "--set", "t_end=0.1", "--restart", cut])
    assert result.returncode == 0, result.stderr
    assert "kept" not in result.stderr and float(_rows(cut / "sweep.csv")[0]["t_final"]) == pytest.approx(0.1, abs=0.02)
    # a sweep folder that does not exist: exit 2, one line, nothing written
    result = cli(["sweep", A1, *grid, *COLLAPSE, "--restart", tmp_path / "nowhere"])
    assert result.returncode == 2 and "no such sweep folder" in result.stderr
    assert not list(tmp_path.glob("nowhere*"))


def test_sigterm_leaves_a_checkpoint_and_the_incomplete_marker(tmp_path):
    out = tmp_path / "run"
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    args = [sys.executable, "-m", "fem_granular", "run", str(A1), *COLLAPSE, "--set", "every_steps=2",
            "--set", "t_end=1", "-o", str(out)]
    process = subprocess.Popen(args, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    checkpoints = tmp_path / "run.partial" / "checkpoint"
    deadline = time.monotonic() + 120
    while not list(checkpoints.glob("step_*.npz")) and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert process.poll() is None, "the run ended before its first checkpoint"
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == EXIT_INTERRUPTED, stderr
    assert "SIGTERM" in stderr and "resume with" in stderr
    partial = tmp_path / "run.partial"
    marker = (partial / "INCOMPLETE.txt").read_text()
    assert "SIGTERM" in marker and f"--restart {partial}" in marker
    step = int(marker.split("after step ")[1].split(",")[0])
    assert (checkpoints / f"step_{step:07d}.npz").exists() and not out.exists()
    assert len(_rows(partial / "diagnostics.csv")) == step + 1


@pytest.fixture(scope="module")
def vibrocell(tmp_path_factory, cli):
    root = tmp_path_factory.mktemp("vibrocell_restart")
    result = cli(["run", COLUMN, *VIBRO, "-o", root / "full"])
    assert result.returncode == 0, result.stderr
    result = cli(["run", COLUMN, *VIBRO, "--set", "stop_after_steps=7", "-o", root / "cut"])
    assert result.returncode == EXIT_INTERRUPTED, result.stderr
    return root


def test_vibrocell_transient_restart_equals_uninterrupted(vibrocell, cli):
    root = vibrocell
    shutil.copytree(root / "cut.partial", root / "again.partial")
    result = cli(["run", COLUMN, *VIBRO, "--restart", root / "again.partial"])
    assert result.returncode == 0, result.stderr
    a, b = _summary(root / "full"), _summary(root / "again")
    assert b["restart"]["step"] == 7 and a["steps"] == b["steps"]
    _assert_same_scalars(a, b, rtol=1e-12)
    assert _rows(root / "full" / "history.csv") == _rows(root / "again" / "history.csv")
    assert _rows(root / "full" / "profiles.csv") == _rows(root / "again" / "profiles.csv")


def test_a_finished_run_extends_to_a_later_end_time(vibrocell, cli):
    """--restart DIR of a finished run continues from its last checkpoint (the end state) to the new t_end."""
    root = vibrocell
    shutil.copytree(root / "full", root / "longer")
    result = cli(["run", COLUMN, *VIBRO, "--set", "transient.t_end=1.5", "--restart", root / "longer"])
    assert result.returncode == 0, result.stderr
    before, after = _rows(root / "full" / "history.csv"), _rows(root / "longer" / "history.csv")
    assert after[: len(before)] == before and len(after) > len(before)
    assert float(after[-1]["t"]) == pytest.approx(1.5) and _summary(root / "longer")["steps"] == len(after)


def test_bad_restarts_exit_2_and_leave_the_folder_alone(vibrocell, cli, tmp_path):
    missing = cli(["run", COLUMN, *VIBRO, "--restart", tmp_path / "nowhere"])
    assert missing.returncode == 2, missing.stderr
    assert "no such run folder" in missing.stderr and "nowhere.partial" in missing.stderr
    partial = vibrocell / "cut.partial"
    before = {p.name: p.stat().st_mtime_ns for p in partial.rglob("*")}
    changed = cli(["run", COLUMN, *VIBRO, "--set", "restitution=0.9", "--restart", partial])
    assert changed.returncode == 2, changed.stderr
    line = changed.stderr.strip().splitlines()[-1]
    assert "physics.restitution" in line and "0.98" in line and "0.9" in line and "may change only" in line
    steady = cli(["run", COLUMN, "--restart", partial])
    assert steady.returncode == 2 and "mode" in steady.stderr
    assert {p.name: p.stat().st_mtime_ns for p in partial.rglob("*")} == before
    empty = tmp_path / "empty"
    empty.mkdir()
    nothing = cli(["run", COLUMN, *VIBRO, "--restart", empty])
    assert nothing.returncode == 2 and "has no checkpoint" in nothing.stderr


def test_points_match_by_position_under_round_off_and_reordering():
    rng = np.random.default_rng(3)
    saved = rng.uniform(0, 2, (500, 2))
    order = rng.permutation(500)[:300]
    wanted = saved[order] + rng.uniform(-1e-13, 1e-13, (300, 2))
    assert np.array_equal(match_points(saved, wanted, 1e-9), order)
    stranger = np.vstack([wanted, [[5.0, 5.0]]])
    assert match_points(saved, stranger, 1e-9)[-1] == -1


def test_a_restart_with_another_scene_says_so(vibrocell, cli):
    result = cli(["run", CASES / "incline" / "single_first_order.yaml", "--restart", vibrocell / "cut.partial"])
    assert result.returncode == 2, result.stderr
    line = result.stderr.strip().splitlines()[-1]
    assert "'vibrocell' run" in line and "'incline' case" in line and "differs" not in line


def test_a_corrupt_newest_checkpoint_falls_back_to_the_older_one(vibrocell, cli):
    """A damaged newest checkpoint (a disk that filled while it was written) is passed over, with a
    warning naming it, and the run resumes from the older kept one: still equal to the full run."""
    root = vibrocell
    shutil.copytree(root / "cut.partial", root / "damaged.partial")
    files = sorted((root / "damaged.partial" / "checkpoint").glob("step_*.npz"))
    assert len(files) == 2
    newest = files[-1]
    newest.write_bytes(newest.read_bytes()[: newest.stat().st_size // 2])
    result = cli(["run", COLUMN, *VIBRO, "--restart", root / "damaged.partial"])
    assert result.returncode == 0, result.stderr
    assert f"{newest.name} does not read" in result.stderr and f"older {files[0].name}" in result.stderr
    after = _summary(root / "damaged")
    assert after["restart"]["checkpoint"] == files[0].name
    assert _rows(root / "full" / "history.csv") == _rows(root / "damaged" / "history.csv")


def test_a_key_newer_than_the_checkpoint_is_no_difference_at_its_default():
    """A checkpoint written before a key existed resumes while the case keeps that key's default (which
    is the older behaviour); any other value, or a changed old key, is still a difference."""
    saved = {"time": {"dt": 0.001}, "title": "x"}
    defaults = {"time": {"dt": 0.001, "linearisation": "newton"}, "title": ""}
    same = {"time": {"dt": 0.001, "linearisation": "newton"}, "title": "y"}
    assert case_differences(saved, same, ("title",), defaults) == []
    lagged = {"time": {"dt": 0.001, "linearisation": "lagged"}, "title": "x"}
    assert case_differences(saved, lagged, ("title",), defaults) == [("time.linearisation", "(absent)", "lagged")]
    assert case_differences(saved, same, ("title",)) == [("time.linearisation", "(absent)", "newton")]
    finer = {"time": {"dt": 0.0005, "linearisation": "newton"}, "title": "x"}
    assert case_differences(saved, finer, ("title",), defaults) == [("time.dt", 0.001, 0.0005)]
