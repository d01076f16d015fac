"""Shared fixtures: the CLI as a subprocess (serial or under mpirun) and case files in tmp dirs."""

# The dolfinx wheel needs libmpi loaded by mpi4py before dolfinx or petsc4py is imported.
from mpi4py import MPI  # noqa: F401

import gc
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "cases"


def _mpirun_prefix(ranks):
    """The launcher that matches this interpreter's MPI: the venv's MPICH, else the system's."""
    venv_mpirun = Path(sys.executable).parent / "mpirun"
    launcher = str(venv_mpirun) if venv_mpirun.exists() else shutil.which("mpirun")
    if launcher is None:
        pytest.fail("no mpirun found next to the interpreter or on PATH")
    version = subprocess.run([launcher, "--version"], capture_output=True, text=True).stdout
    extra = []
    if "Open MPI" in version or "OpenRTE" in version or "prte" in version.lower():
        extra = ["--allow-run-as-root", "--oversubscribe"]
    return [launcher, *extra, "-n", str(ranks)]


_RUNTIME_LINE = re.compile(r"^\[[\w.-]+:\d+\] ")  # Open MPI's runtime: "[host:pid] PMIX ERROR: ..."


def without_launcher_report(stderr):
    """stderr less what the launcher itself prints: Open MPI's prterun frames a report between lines of
    dashes ("prterun detected that one or more processes exited with non-zero status ...") whenever a
    rank exits non-zero, and its runtime sometimes adds a "[host:pid] PMIX ERROR" line as the job ends.
    They are mpirun's, not the program's, so a count of the program's lines skips them."""
    kept, inside = [], False
    for line in stderr.splitlines(keepends=True):
        if set(line.strip()) == {"-"} and len(line.strip()) > 20:
            inside = not inside
            continue
        if not inside and not _RUNTIME_LINE.match(line):
            kept.append(line)
    return "".join(kept)


@pytest.fixture(autouse=True)
def _free_meshes():
    """Collect each test's reference cycles: every dolfinx mesh holds a few MPI communicators, and
    MPICH has 2048 per process, so a few hundred meshes left to the cyclic collector abort the run."""
    yield
    gc.collect()


CLI_TIMEOUT = 1800  # s per subprocess


def csv_columns(path):
    """A CSV file as {column: float array}."""
    import csv

    import numpy as np

    with open(path) as handle:
        rows = list(csv.DictReader(handle))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def h5_datasets(path):
    """Every dataset of an HDF5 file (an XDMF's heavy data) as {path: array}."""
    import h5py

    out = {}
    with h5py.File(path) as h5:
        h5.visititems(lambda name, item: out.__setitem__(name, item[()]) if isinstance(item, h5py.Dataset) else None)
    return out


def run_summary(cli, args, out, ranks=1):
    """`fem-granular run ARGS -o OUT` through ``cli``: it must exit 0 (its stderr is the failure
    message); returns the run's summary.json."""
    result = cli(["run", *args, "-o", out], ranks=ranks)
    assert result.returncode == 0, result.stderr
    return json.loads((Path(out) / "summary.json").read_text())


@pytest.fixture(scope="session")
def cli():
    """cli(args, ranks=1, cwd=None) -> CompletedProcess of `python -m fem_granular args`. The timeout
    only guards against a hang: on a 2-core machine three times slower than the one the tests were
    timed on, the planar a = 1.42 run took more than 600 s under load."""

    def run(args, ranks=1, cwd=None, timeout=CLI_TIMEOUT):
        env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
        command = [sys.executable, "-m", "fem_granular", *map(str, args)]
        if ranks > 1:
            command = _mpirun_prefix(ranks) + command
        return subprocess.run(command, capture_output=True, text=True, cwd=cwd or ROOT, env=env, timeout=timeout)

    return run


@pytest.fixture
def write_case(tmp_path):
    """write_case(dict or text, name) -> path of a case file in a fresh tmp dir."""

    def write(content, name="case.yaml"):
        path = tmp_path / name
        path.write_text(content if isinstance(content, str) else yaml.safe_dump(content))
        return path

    return write


def assert_bad_case(cli, path, out, words):
    """`run` of a bad case exits 2 with one stderr line holding every word, and writes nothing."""
    result = cli(["run", path, "--output", out])
    assert result.returncode == 2, result.stderr
    message = result.stderr.strip().splitlines()
    assert len(message) == 1, result.stderr
    for word in words:
        assert word in message[0], (word, message[0])
    assert not out.exists() and not out.with_name(out.name + ".partial").exists()
