"""Task-parallel runs (fem_granular.parallel): under ``mpirun -n 2 --ranks-per-point 1`` a sweep or a
stability map runs two points at a time and gives what the serial run gives; every point runs once,
the largest first; a failing point fails only itself. Run with the interpreter's own launcher (the
venv's MPICH, or Debian's Open MPI in the trixie root)."""

import csv
import json
import subprocess
import sys

import pytest
from conftest import CASES, ROOT, _mpirun_prefix

INCLINE = CASES / "incline" / "single_first_order.yaml"


def _env():
    import os

    return dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))


def _run(args, ranks=1, timeout=600):
    command = [sys.executable, "-m", "fem_granular", *map(str, args)]
    if ranks > 1:
        command = [*_mpirun_prefix(ranks), *command]
    return subprocess.run(command, capture_output=True, text=True, cwd=ROOT, env=_env(), timeout=timeout)


def _rows(path):
    with open(path) as handle:
        return list(csv.DictReader(handle))


def _same_numbers(a, b, rtol):
    assert [r["sigma"] for r in a] == [r["sigma"] for r in b]
    for x, y in zip(a, b):
        for key, value in x.items():
            if key.endswith("wall_s") or key in ("status",):
                continue
            try:
                u, v = float(value), float(y[key])
            except ValueError:
                assert value == y[key], key
                continue
            assert abs(u - v) <= rtol * max(abs(u), abs(v), 1e-12), (key, u, v)


def test_groups_hand_out_every_point_once_largest_first(tmp_path):
    script = tmp_path / "groups.py"
    script.write_text(
        "import json, sys\nfrom mpi4py import MPI\nfrom fem_granular.parallel import Groups\n"
        "groups = Groups(1)\nitems = [3, 9, 1, 7, 5, 2, 8]\nstarted = []\n"
        "import time\n"
        # (each point takes 0.2 s, so that one group cannot take them all before the other asks)
        "def work(item, comm):\n    started.append(item)\n    time.sleep(0.2)\n"
        "    return item * item, comm.size, MPI.COMM_WORLD.rank\n"
        "out = groups.map(items, work, cost=float)\nall_started = MPI.COMM_WORLD.gather(started, root=0)\n"
        "if MPI.COMM_WORLD.rank == 0:\n    json.dump({'out': out, 'started': all_started}, open(sys.argv[1], 'w'))\n")
    result = subprocess.run([*_mpirun_prefix(2), sys.executable, str(script), str(tmp_path / "out.json")],
                            capture_output=True, text=True, env=_env(), timeout=300)
    assert result.returncode == 0, result.stderr
    data = json.loads((tmp_path / "out.json").read_text())
    items = [3, 9, 1, 7, 5, 2, 8]
    assert [index for index, _ in data["out"]] == list(range(len(items)))  # every point once, in their order
    assert [value[0] for _, value in data["out"]] == [x * x for x in items]
    assert all(value[1] == 1 for _, value in data["out"])  # each on a communicator of its own (1 rank)
    started = sorted(data["started"][0] + data["started"][1])
    assert started == sorted(items) and data["started"][0] and data["started"][1]  # both groups worked
    for part in data["started"]:  # each group took its points largest first
        assert part == sorted(part, reverse=True)


def test_a_sweep_two_points_at_a_time_equals_the_serial_sweep(tmp_path):
    grid = ["--grid", "sigma=0.8,0.85,0.9,1.0", "--set", "plots=false"]
    serial = _run(["sweep", INCLINE, *grid, "-o", tmp_path / "serial"])
    assert serial.returncode == 0, serial.stderr
    parallel = _run(["sweep", INCLINE, *grid, "--ranks-per-point", "1", "-o", tmp_path / "parallel"], ranks=2)
    assert parallel.returncode == 0, parallel.stderr
    _same_numbers(_rows(tmp_path / "serial" / "sweep.csv"), _rows(tmp_path / "parallel" / "sweep.csv"), 1e-9)
    for point in (tmp_path / "parallel").glob("sigma=*"):  # each point's own log, from its group's rank 0
        summary = json.loads((point / "summary.json").read_text())
        assert summary["provenance"]["mpi_ranks"] == 1 and "fem-granular incline" in (point / "run.log").read_text()
    assert "points done" in parallel.stderr


def test_a_failing_point_fails_only_itself(tmp_path):
    """varsigma = 10 fails at sigma = 0.05 (the stability map's continuation fails there) and converges at sigma =
    1 (no plane source): the sweep fails (exit 3) with the converged point's results in sweep.csv."""
    result = _run(["sweep", INCLINE, "--grid", "sigma=0.05,1.0", "--set", "varsigma=10", "--set",
                   "plots=false", "--ranks-per-point", "1", "-o", tmp_path / "sw"], ranks=2)
    assert result.returncode == 3, result.stderr
    rows = {r["sigma"]: r["status"] for r in _rows(tmp_path / "sw.partial" / "sweep.csv")}
    assert rows["0.05"] == "failed" and rows["1.0"] == "ok"


def test_a_stability_map_on_groups_equals_the_serial_map(tmp_path):
    serial = _run(["stability", "incline", "--quick", "-o", tmp_path / "serial"])
    assert serial.returncode == 0, serial.stderr
    parallel = _run(["stability", "incline", "--quick", "--ranks-per-point", "1", "-o", tmp_path / "parallel"],
                    ranks=2)
    assert parallel.returncode == 0, parallel.stderr
    a, b = (_rows(tmp_path / name / "sigma_varsigma.csv") for name in ("serial", "parallel"))
    assert [(r["x"], r["y"], r["variant"], r["status"], r["reason"]) for r in a] == \
        [(r["x"], r["y"], r["variant"], r["status"], r["reason"]) for r in b]
    for x, y in zip(a, b):
        if x["u_surface"]:
            assert float(x["u_surface"]) == pytest.approx(float(y["u_surface"]), rel=1e-9)


@pytest.mark.parametrize("args", [["sweep", INCLINE, "--grid", "sigma=0.8,0.9", "--ranks-per-point", "3"],
                                  ["bench", "incline", "--ranks-per-point", "1"]])
def test_ranks_per_point_that_cannot_be_honoured(tmp_path, args):
    result = _run([*args, "-o", tmp_path / "out"], ranks=2)
    assert result.returncode == 2 and "ranks-per-point" in result.stderr, result.stderr
    assert not (tmp_path / "out").exists()
