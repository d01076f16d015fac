"""Task-parallel sweeps: `fem-granular bench sweep`.

Four coarse collapse points (``cases/collapse/a1.yaml --grid aspect_ratio=0.5,0.75,1,1.25 --set
h_over_d=1.4``) swept three ways, one after the other on the same machine: serially; under
``mpirun -n 2`` with every point on both ranks (MUMPS's own parallelism); and under ``mpirun -n 2
--ranks-per-point 1`` (two points at a time, ``fem_granular.parallel``). The report gives the wall
times, their ratios to the serial sweep and the largest difference of any result in ``sweep.csv``
(the points are the same runs, so they must agree to the solver's round-off). ``--quick``: two
points, to t = 0.3.
"""

import csv
import subprocess
import sys
import time
from pathlib import Path

from fem_granular.bench import launcher, launcher_env, load_average, write_rows

ROOT = Path(__file__).resolve().parents[2]
CASE = ROOT / "cases" / "collapse" / "a1.yaml"
GRID = "aspect_ratio=0.5,0.75,1,1.25"
QUICK_GRID = "aspect_ratio=0.5,1"
SETTINGS = ["--set", "h_over_d=1.4", "--set", "plots=false", "--set", "xdmf=false"]
QUICK_SETTINGS = ["--set", "h_over_d=1.75", "--set", "t_end=0.3", "--set", "plots=false", "--set", "xdmf=false"]
WAYS = (("serial", 1, None), ("2 ranks on every point", 2, None), ("2 points at a time (--ranks-per-point 1)", 2, 1))
TIMINGS = ("wall_s", "setup_s", "solve_s", "solve_wall_s", "depth_averaged_wall_s")


def _numbers(path):
    """{(grid value, column): float} of a sweep.csv, timings aside."""
    with open(path) as handle:
        rows = list(csv.DictReader(handle))
    out = {}
    for row in rows:
        for key, value in row.items():
            if key.endswith(TIMINGS) or key in ("status",):
                continue
            try:
                out[row["aspect_ratio"], key] = float(value)
            except (TypeError, ValueError):
                pass
    return out


def largest_difference(a, b):
    """Largest relative difference (absolute below 1e-12) over the results two sweeps share."""
    worst = 0.0
    for key in a.keys() & b.keys():
        x, y = a[key], b[key]
        worst = max(worst, abs(x - y) / max(abs(x), abs(y), 1e-12))
    return worst


SPIN = "import time\nt = time.perf_counter()\ns = 0\nfor i in range(20_000_000):\n    s += i\n" \
       "print(time.perf_counter() - t)\n"


def machine_speed_up(processes=2):
    """What this machine gives two processes: a CPU-bound loop run alone, then ``processes`` of it side by
    side; their throughput against one (2.0 on two free cores; less when the cores are shared, or are
    hyperthreads of one)."""
    alone = float(subprocess.run([sys.executable, "-c", SPIN], capture_output=True, text=True).stdout)
    started = [subprocess.Popen([sys.executable, "-c", SPIN], stdout=subprocess.PIPE, text=True)
               for _ in range(processes)]
    side_by_side = max(float(p.communicate()[0]) for p in started)
    return processes * alone / side_by_side


def run(out_dir, quick=False, log=print):
    out_dir = Path(out_dir)
    grid, settings = (QUICK_GRID, QUICK_SETTINGS) if quick else (GRID, SETTINGS)
    rows, reference = [], None
    capacity = machine_speed_up()
    log(f"[bench] sweep: this machine runs two CPU-bound processes {capacity:.2f}x as fast as one ({load_average()})")
    for label, ranks, per_point in WAYS:
        folder = out_dir / label.split(" (")[0].replace(" ", "_")
        command = [sys.executable, "-m", "fem_granular", "sweep", str(CASE), "--grid", grid, *settings,
                   "-o", str(folder)]
        if per_point:
            command += ["--ranks-per-point", str(per_point)]
        if ranks > 1:
            command = [*launcher(ranks), *command]
        load = load_average()
        t0 = time.perf_counter()
        done = subprocess.run(command, capture_output=True, text=True, timeout=7200, env=launcher_env())
        wall = time.perf_counter() - t0
        if done.returncode:
            raise RuntimeError(f"bench sweep: {' '.join(command)} failed (exit {done.returncode}): {done.stderr[-2000:]}")
        numbers = _numbers(folder / "sweep.csv")
        reference = reference or numbers
        rows.append({"way": label, "ranks": ranks, "ranks_per_point": per_point or ranks, "wall_s": wall,
                     "speed_up": rows[0]["wall_s"] / wall if rows else 1.0,
                     "largest_difference": largest_difference(reference, numbers), "load_before": load})
        log(f"[bench] sweep {label}: {wall:.1f} s ({rows[-1]['speed_up']:.2f}x), largest difference from the "
            f"serial sweep {rows[-1]['largest_difference']:.1e} ({load})")
    write_rows(out_dir / "sweep_bench.csv", rows)
    lines = ["# Task-parallel sweep", "",
             f"`fem-granular bench sweep{' --quick' if quick else ''}`: `{CASE.relative_to(ROOT)}` over `{grid}` "
             f"with `{' '.join(settings)}`, swept three ways one after the other.", "",
             "| way | ranks | ranks per point | wall s | speed-up | largest difference | load before |",
             "|---|---|---|---|---|---|---|"]
    lines += [f"| {r['way']} | {r['ranks']} | {r['ranks_per_point']} | {r['wall_s']:.1f} | {r['speed_up']:.2f} | "
              f"{r['largest_difference']:.1e} | {r['load_before']} |" for r in rows]
    best = rows[-1]
    lines += ["", f"Two points at a time: {best['speed_up']:.2f}x the serial sweep; every result in `sweep.csv` "
              f"within {best['largest_difference']:.1e} of it (relative). This machine itself runs two CPU-bound "
              f"processes {capacity:.2f}x as fast as one (a loop alone, then two side by side, just before): the "
              f"sweep reaches {best['speed_up'] / capacity:.0%} of what the cores give two processes.", ""]
    (out_dir / "report.md").write_text("\n".join(lines))
    return {"rows": rows, "machine_speed_up": capacity}
