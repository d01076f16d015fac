"""Benchmarks (not tests): work-precision charts and peer comparisons, run by `fem-granular bench`.

Shared here: CSV rows, repeat timing, the solver's time breakdown reduced over ranks, peak memory,
the machine load, the serial-against-``mpirun -n 2`` scale-out (``bench.scale`` jobs run as
subprocesses side by side), the cheapest run meeting an accuracy target and the work-precision chart.
"""

import csv
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from mpi4py import MPI

ACCURACY_TARGET = 0.01
"""Relative accuracy on the headline quantities that the cheapest adequate model must meet."""


def write_rows(path, rows):
    """A CSV of dict rows; the columns are every key met, in first-seen order."""
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=keys)
        writer.writeheader()
        writer.writerows(rows)


def timed(func, repeats=1):
    """(result of the last call, median wall time over ``repeats`` calls)."""
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = func()
        times.append(time.perf_counter() - t0)
    return out, statistics.median(times)


def load_average():
    """The 1-minute load average and the core count, as a phrase for reports."""
    return f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores"


def peak_memory_mb():
    """This process's peak resident memory (VmHWM) in MB."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024.0
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


BREAKDOWN = ("compile_s", "residual_s", "jacobian_s", "factor_s", "triangular_s", "snes_s", "residual_check_s")
COUNTS = ("newton_iterations", "ksp_iterations", "residuals", "jacobians", "solves")


def breakdown(solvers, comm=MPI.COMM_WORLD, extra=None):
    """Where the time of ``solvers`` (NonlinearSolver instances) went: their ``timings`` summed,
    each time the maximum over ranks (the slowest rank sets the wall), counts as on rank 0.
    ``extra`` adds named times of this rank (output, set-up) under the same reduction."""
    total = dict.fromkeys(BREAKDOWN + COUNTS, 0)
    for solver in solvers:
        for key in total:
            total[key] += solver.timings[key]
    total.update(extra or {})
    times = [k for k in total if k.endswith("_s")]
    local = np.array([float(total[k]) for k in times])
    reduced = np.empty_like(local)
    comm.Allreduce(local, reduced, op=MPI.MAX)
    total.update(zip(times, map(float, reduced)))
    return total


def breakdown_line(b, wall=None):
    """One sentence: the times of a breakdown, and what is left of ``wall`` outside the SNES solves."""
    parts = [f"{label} {b[key]:.3g} s" for key, label in (
        ("compile_s", "form compile/JIT load"), ("residual_s", "residual assembly"),
        ("jacobian_s", "Jacobian assembly"), ("factor_s", "LU factorisation"), ("triangular_s", "triangular solves"),
        ("residual_check_s", "steady-residual checks"),
        ("output_s", "output"), ("setup_s", "set-up"), ("interface_s", "interface")) if b.get(key)]
    other = b["snes_s"] - b["residual_s"] - b["jacobian_s"] - b["factor_s"] - b["triangular_s"]
    parts.append(f"other inside SNES (line search, norms) {other:.3g} s")
    if wall is not None:
        before = b.get("setup_s", b["compile_s"])  # the set-up includes the form compilation
        outside = wall - b["snes_s"] - before - b["residual_check_s"]
        parts.append(f"elsewhere (interface, diagnostics, Python) {outside:.3g} s of {wall:.3g} s wall")
    return "; ".join(parts) + (f"; {b['newton_iterations']} Newton, {b['ksp_iterations']} KSP iterations "
                               f"in {b['solves']} solves")


def launcher(ranks):
    """``mpirun -n RANKS`` of this interpreter's MPI: the venv's MPICH beside it, else the one on PATH
    (Debian's Open MPI, which needs leave to run as root and to place more ranks than cores)."""
    beside = Path(sys.executable).with_name("mpirun")
    mpirun = str(beside) if beside.exists() else shutil.which("mpirun") or "mpirun"
    version = subprocess.run([mpirun, "--version"], capture_output=True, text=True).stdout
    extra = ["--allow-run-as-root", "--oversubscribe"] if "Open MPI" in version or "prte" in version.lower() else []
    return [mpirun, *extra, "-n", str(ranks)]


def launcher_env():
    """This environment without the variables of the MPI job that runs the bench (a child job of its own)."""
    return {k: v for k, v in os.environ.items() if not k.startswith(("PMI_", "PMIX_", "OMPI_", "HYDRA_"))}


def scale_out(job_args, ranks=(1, 2), timeout=3600, log=print):
    """Run ``python -m fem_granular.bench.scale JOB_ARGS`` serially and under ``mpirun -n N``, one
    after the other; returns the jobs' JSON results with the load average before each.

    Only from a serial bench (an MPI job cannot start mpirun inside itself)."""
    if MPI.COMM_WORLD.size > 1:
        return []
    env = launcher_env()
    results = []
    for n in ranks:
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "result.json"
            cmd = [sys.executable, "-m", "fem_granular.bench.scale", *map(str, job_args), "--json", str(out)]
            if n > 1:
                cmd = [*launcher(n), *cmd]
            load = os.getloadavg()[0]
            t0 = time.perf_counter()
            done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout)
            if done.returncode or not out.exists():
                raise RuntimeError(f"scale-out job {' '.join(cmd)} failed (exit {done.returncode}): "
                                   f"{done.stderr[-2000:]}")
            result = json.loads(out.read_text())
        result.update(load_before=load, process_wall_s=time.perf_counter() - t0)
        log(f"[bench] scale-out {' '.join(map(str, job_args))} on {n} rank(s): {result['wall_s']:.2f} s, "
            f"peak memory {result['memory_total_mb']:.0f} MB (load before {load:.2f})")
        results.append(result)
    return results


def scale_out_lines(results):
    """Markdown lines of a serial against parallel comparison."""
    if not results:
        return ["(not run: the bench itself ran under MPI)"]
    serial = results[0]
    lines = [f"Job: {serial['job']}; {serial['dofs']} dofs.", "",
             "| ranks | wall [s] | speed-up | per step [s] | steps | Newton | KSP | peak MB per rank (max) | "
             "peak MB total | load before |", "|" + "---|" * 10]
    for r in results:
        lines.append(f"| {r['ranks']} | {r['wall_s']:.3g} | {serial['wall_s'] / r['wall_s']:.2f} | "
                     f"{r['wall_s'] / max(r['steps'], 1):.3g} | {r['steps']} | {r['breakdown']['newton_iterations']} "
                     f"| {r['breakdown']['ksp_iterations']} | {r['memory_max_mb']:.0f} | {r['memory_total_mb']:.0f} | "
                     f"{r['load_before']:.2f} |")
    lines.append("")
    lines += [f"- {r['ranks']} rank(s): " + breakdown_line(r["breakdown"], r["wall_s"]) for r in results]
    return lines


def cheapest(rows, error_keys, target=ACCURACY_TARGET):
    """The fastest row whose every ``error_keys`` entry is finite and <= target (None if none is)."""
    ok = [r for r in rows if all(k in r and np.isfinite(r[k]) and r[k] <= target for k in error_keys)]
    return min(ok, key=lambda r: r["wall_s"]) if ok else None


def work_precision_chart(path, rows, panels, title, xlabel="wall time per answer [s]", ylabel="relative error"):
    """Error against wall time, one curve per ``method`` joined in the rows' order (of resolution:
    a loaded machine can put a finer run left of a coarser one), one panel per (title, error key,
    row filter); a dotted line marks ACCURACY_TARGET."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fem_granular.output.plots import save

    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.3), squeeze=False)
    markers = "os^vD<>ph*"
    for ax, (panel_title, key, keep) in zip(axes[0], panels):
        methods = list(dict.fromkeys(r["method"] for r in rows if keep(r)))
        for i, method in enumerate(methods):
            pts = [(r["wall_s"], r[key]) for r in rows if keep(r) and r["method"] == method
                   and key in r and np.isfinite(r[key]) and r[key] > 0]
            if pts:
                peer = is_peer(method)
                ax.loglog(*zip(*pts), ("--" if peer else "-") + markers[i % len(markers)], label=method,
                          color="k" if peer else None)
        ax.axhline(ACCURACY_TARGET, color="grey", ls=":", lw=1)
        ax.set_title(panel_title, fontsize=10)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    save(fig, path)


PEER_PREFIXES = ("solve_bvp", "FD", "depth-averaged", "Basilisk")


def is_peer(method):
    return method.startswith(PEER_PREFIXES)
