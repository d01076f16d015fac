"""Collapse bench: work-precision of the 2D mu(I) run at a = 1, its scale-out, and the gate against a.

`fem-granular bench collapse --from DIR` took 21 min at load 4-9 on 2 cores with the fine reference
read from storage (computing it takes about 19 min more; running the gate cases instead of --from,
about 35 min more):

(a) work-precision: runout and final height at a = 1 (cases/collapse/a1.yaml) over the mesh size h,
    the time step cap (dt_max), the CFL number and the time scheme (BE vs BDF2), and the peer, the 1D
    depth-averaged model over its cells per r0, run in the same process. Errors are relative to a
    fine 2D reference (h = 0.7 d = r0/25, 2.5 times finer than the cases' r0/10) computed by the
    bench and stored with its provenance in bench/data/collapse_reference_*.json (keyed by the
    whole resolved case, so any change to the physics or the defaults recomputes it).
    Against the peer: fem_granular with Basilisk's model (the max floor) over h, and Basilisk's stored
    axisymmetric a = 1 levels (scripts/basilisk/, wall times of this machine), both against one reference,
    fem_granular with that model at h = 0.7 d: peer_work_precision.csv and .png.
(b) scale-out: a = 5 at h = r0/10 for a fixed number of steps, serial against `mpirun -n 2`.
(c) the gate at the experiments' grain scale: cases/collapse/lab/a*.yaml, a = 0.5-20 at r0/d = 100 (or
    finished runs read with --from DIR, a sweep's folder or the case files' runs): table, power-law fits
    with their 95 % intervals (bench/collapse_gate.py), gate.csv, runout_law.png, deposit_law.png and the
    cheapest adequate model per a. `--gate lab` runs only this part; `--gate seed` reports the seed's
    scale (sweep_a.yaml, r0/d = 17.5) against the same laws without gating on it.

--quick (CI): a = 0.5, two meshes, BE vs BDF2, two dt caps and the depth-averaged peer against the
finer quick mesh; no scale-out; the gate only with --from.
"""

import csv
import hashlib
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mpi4py import MPI

from fem_granular.bench import (ACCURACY_TARGET, breakdown, breakdown_line, cheapest, load_average, scale_out,
                                scale_out_lines, work_precision_chart, write_rows)
from fem_granular.bench.collapse_gate import LUBE_RATIO, lab_gate
from fem_granular.case import load_case
from fem_granular.scenes.collapse.deposit import front_stop_time, mean_thickness
from fem_granular.scenes.collapse.report import deposit_law_plot, laws, run_depth_averaged, runout_law_plot

ROOT = Path(__file__).resolve().parents[2]


def case_name(a):
    """The case file (and run folder) of aspect ratio a: a0p5, a1, a12, ..."""
    return "a" + f"{a:g}".replace(".", "p")


@dataclass(frozen=True)
class Sweep:
    """A sweep over a: its file under cases/collapse (points read as aspect_ratio=<a>), the aspect ratios, and
    whether the gate decides on it. The case files <folder>/a<a>.yaml are its points, whose runs ``--from``
    also reads (folders a0p5, a1, ...)."""

    path: str
    aspect_ratios: tuple
    gated: bool
    scale: str

    @property
    def cases(self):
        folder = Path(self.path).parent
        return {a: str(folder / f"{case_name(a)}.yaml") for a in self.aspect_ratios}


SWEEPS = {
    "lab": Sweep("lab/sweep.yaml", (0.5, 0.75, 1.0, 1.25, 2.0, 3.0, 5.0, 8.0, 12.0, 20.0), True,
                 "the experiments' grain scale (r0 = 3.5 cm, d = 0.35 mm, r0/d = 100)"),
    "seed": Sweep("sweep_a.yaml", (0.5, 1.0, 2.0, 5.0, 8.0), False,
                  "the seed's grains and column (r0 = 3.5 cm, d = 2 mm, r0/d = 17.5)"),
}
"""lab: the gate (bench/collapse_gate.py); seed: the DEM's scale, reported against the laws, not gated."""
CASES = SWEEPS["seed"].cases
DATA = Path(__file__).resolve().parent / "data"
HEADLINE = ("runout", "final_height")

# (method, overrides) of each work-precision run; the mesh curve at the case defaults (BDF2,
# dt_max 2e-2, CFL 0.5), the others at h = r0/10 unless they say otherwise
FULL_RUNS = [*(("2D BDF2: h", f"h = {h:g} d", [f"mesh.h_over_d={h}"]) for h in (1.75, 1.4, 1.0)),
             *(("2D BE: h", f"h = {h:g} d", [f"mesh.h_over_d={h}", "time.scheme=backward_euler"]) for h in (1.75, 1.0)),
             *(("2D BDF2: dt_max", f"dt_max = {dt:g}", ["mesh.h_over_d=1.75", f"time.dt_max={dt}"])
               for dt in (2e-2, 1e-2, 5e-3)),
             *(("2D BDF2: CFL", f"CFL {c:g}", ["mesh.h_over_d=1.75", f"time.cfl={c}"]) for c in (0.5, 0.25))]
FULL_REFERENCE = ["mesh.h_over_d=0.7", "time.dt_max=0.01"]
PEER_MODEL = ["regularisation.floor_exponent=16"]
"""Basilisk's model: Lagree's floor as max(eta, eta_min) (fem_granular's floor_exponent 16 is that max to 4 %)."""
PEER_RUNS = [("2D BDF2, max floor: h", f"h = {h:g} d", [*PEER_MODEL, f"mesh.h_over_d={h}"]) for h in (1.75, 1.4, 1.0)]
PEER_REFERENCE = [*PEER_MODEL, "mesh.h_over_d=0.7", "time.dt_max=0.01"]
PEER_LEVELS = (7, 8)
QUICK_RUNS = [("2D BDF2: h", "h = 1.75 d", ["mesh.h_over_d=1.75"]),
              ("2D BE: h", "h = 1.75 d", ["mesh.h_over_d=1.75", "time.scheme=backward_euler"]),
              ("2D BDF2: dt_max", "dt_max = 0.02", ["mesh.h_over_d=1.75"]),
              ("2D BDF2: dt_max", "dt_max = 0.01", ["mesh.h_over_d=1.75", "time.dt_max=0.01"])]
QUICK_REFERENCE = ["mesh.h_over_d=1.2", "time.dt_max=0.01"]
QUICK_CASE = ("a0p5.yaml", ["time.t_end=1.0"])
"""--quick: a = 0.5 stopped at t = 1 (the front still moving): the headline quantities at t = 1."""
DEPTH_CELLS = {False: (25, 50, 100, 200, 400, 800), True: (25, 100, 400)}
SCALE_JOB = ("collapse", 5, 1.75, 40)
"""a = 5 at h = r0/10 (about 20 000 dofs), 40 time steps."""


def slope(points):
    """Least-squares log-log slope of runout against a."""
    a, r = np.log([p[0] for p in points]), np.log([p[1] for p in points])
    return float(np.polyfit(a, r, 1)[0]) if len(points) >= 2 else math.nan


SMALL_A_SLOPE, LARGE_A_SLOPE = (1.0, 0.15), (0.5, 0.12)
"""The first gate's log-log slopes of the runout, (target, tolerance), for a <= 1.25 and for a >= 3."""


def gate(rows):
    """The first gate (docs/collapse.md §6.5): slopes 1.0 +- 0.15 (a <= 1.25) and 0.5 +- 0.12 (a >= 3); each point in [0.6, 1.6]
    of Lube 2004; volume drift < 0.5 %. Returns (passed, lines)."""
    small = [(r["a"], r["runout"]) for r in rows if r["a"] <= 1.25]
    large = [(r["a"], r["runout"]) for r in rows if r["a"] >= 3]
    lines, ok = [], True
    for name, points, (target, tol) in (("a <= 1.25", small, SMALL_A_SLOPE), ("a >= 3", large, LARGE_A_SLOPE)):
        s = slope(points)
        passed = len(points) >= 2 and abs(s - target) <= tol
        ok &= passed
        lines.append(f"- log-log slope for {name}: {s:.3f} (target {target} +- {tol}) from {len(points)} points: "
                     f"{'pass' if passed else 'FAIL'}")
    radius = slope([(a, 1.0 + runout) for a, runout in large])
    lines.append(f"- not gated: the front radius r_inf/r0 = 1 + runout goes as a^{radius:.3f} for a >= 3 (the "
                 "a^1/2 law of the radius; the excess (r_inf - r0)/r0 has the local slope 0.5 r_inf/(r_inf - r0) "
                 "> 0.5)")
    if len(large) >= 2:
        lines.append("- not gated: " + _thickness_line(large[0], large[-1], sum(LARGE_A_SLOPE)))
    for r in rows:
        ratio = r["runout"] / r["runout_lube"]
        passed = 0.6 <= ratio <= 1.6 and r["mass_drift"] < 5e-3
        ok &= passed
        lines.append(f"- a = {r['a']:g}: runout/Lube = {ratio:.3f}, volume drift {r['mass_drift']:.1e}: "
                     f"{'pass' if passed else 'FAIL'}")
    return ok, lines


def thickness_trend(first, last, bound):
    """How the deposits' mean thickness m = a r0^3/r_inf^2 changes between two points (a, runout): (m1, m2,
    change, Lube's change, the change that puts the excess's two-point slope at ``bound``), changes in %."""
    (a1, e1), (a2, e2) = first, last
    change = lambda m1, m2: 100.0 * (m2 / m1 - 1.0)
    m1, m2 = mean_thickness(a1, e1), mean_thickness(a2, e2)
    lube = change(*(laws(a)["mean_thickness_lube"] for a in (a1, a2)))
    return m1, m2, change(m1, m2), lube, change(m1, mean_thickness(a2, e1 * (a2 / a1) ** bound))


def _thickness_line(first, last, bound):
    m1, m2, change, lube, needed = thickness_trend(first, last, bound)
    percent = lambda x: f"{round(x, 1) + 0.0:+.1f} %"
    return (f"the deposits' mean thickness a r0^3/r_inf^2 goes from {m1:.3f} r0 (a = {first[0]:g}) to {m2:.3f} r0 "
            f"(a = {last[0]:g}), {percent(change)}; Lube's laws give {percent(lube)}; the excess's slope is at most "
            f"{bound:g} only from {percent(needed)} on")


def _row(a, summary, depth):
    ref = laws(a)
    depth_runout = depth["runout"]
    return {"a": a, "runout": summary["runout"], "runout_lube": ref["runout_lube"],
            "ratio": summary["runout"] / ref["runout_lube"], "final_height": summary["final_height"],
            "mean_thickness": mean_thickness(a, summary["runout"]), "mean_thickness_lube": ref["mean_thickness_lube"],
            "height_lube": ref["final_height_lube"], "height_lajeunesse": ref["final_height_lajeunesse"],
            "t_stop": summary["t_stop"], "t_front_stop": summary.get("t_front_stop"), "t_stop_lube": ref["t_stop_lube"],
            "mass_drift": summary["mass_drift"],
            "runout_half_d": summary.get("runout_half_d"), "runout_two_d": summary.get("runout_two_d"),
            "runout_five_d": summary.get("runout_five_d"), "runout_h0_20": summary.get("runout_h0_20"),
            "runout_r0_100": summary.get("runout_r0_100"), "runout_volume_99": summary.get("runout_volume_99"),
            "runout_depth_averaged": depth_runout, "final_height_depth_averaged": depth["final_height"],
            "h_over_d": summary.get("h_over_d"),
            "column_factor": summary.get("column_factor", 1.0), "far_factor": summary.get("far_factor", 0.0),
            "steps": summary["steps"], "dofs": summary["dofs"],
            # a resumed run's wall time counts the segments before its checkpoint too
            "wall_s": summary["wall_s"] + (summary.get("restart") or {}).get("elapsed_s_before", 0.0),
            "ranks": summary.get("provenance", {}).get("mpi_ranks", 1)}


def _find(folder, a):
    for candidate in (folder / f"aspect_ratio={a:g}", folder / f"aspect_ratio={a}", folder / case_name(a)):
        if (candidate / "summary.json").exists():
            summary = json.loads((candidate / "summary.json").read_text())
            history = candidate / "diagnostics.csv"
            if "t_front_stop" not in summary and history.exists():  # a run from before the key
                with history.open() as f:
                    rows = list(csv.DictReader(f))
                summary["t_front_stop"] = front_stop_time([float(r["t"]) for r in rows], [float(r["front"]) for r in rows])
            return summary
    return None


def gate_part(out, log, source=None, which="lab", groups=None):
    """The gate over the sweep ``which`` (SWEEPS: lab, the gate; seed, reported), its points run here (on
    ``groups``, a ``parallel.Groups``: several at a time under --ranks-per-point), or read from ``source``
    (a sweep's folder, or the case files' runs; points not there are left out, and the gate fails on
    them): (rows, passed, report lines);
    :func:`run` writes them (rank 0). ``passed`` is None for a sweep that is not gated."""
    from fem_granular.output.log import points_progress
    from fem_granular.parallel import Groups
    from fem_granular.run import run_case

    sweep = SWEEPS[which]
    missing, other, found = [], [], {}
    path = ROOT / "cases" / "collapse" / sweep.path
    cases = {a: load_case(path, [f"physics.aspect_ratio={a:g}"]) for a in sweep.aspect_ratios}
    for a, (case, _) in cases.items():
        summary = _find(Path(source), a) if source else None
        if summary is None and source:  # a folder was named: read what it holds, run nothing
            missing.append(a)
            continue
        differs = _other_case(summary, case) if source else []
        if differs:  # a run of another case is no evidence for this one
            other.append(f"a = {a:g} ({'; '.join(f'{k}: run {v!r}, sweep {w!r}' for k, v, w in differs[:3])})")
            continue
        found[a] = summary

    def work(a, comm):
        if comm.rank == 0:
            print(f"collapse bench: running {sweep.path} at a = {a:g}", file=sys.stderr, flush=True)
        return run_case(*cases[a], path, out / "runs" / f"aspect_ratio={a:g}", comm=comm,
                        share=groups.per_node)

    groups = groups or Groups()
    to_run = [a for a, summary in found.items() if summary is None]
    progress = points_progress(log, "collapse bench", len(to_run), "gate runs")
    ran = groups.map(to_run, work, cost=lambda a: a, progress=progress)  # (the taller the column, the longer)
    ran = groups.world.bcast(None if ran is None else {to_run[i]: result for i, result in ran}, root=0)
    for a, (code, summary) in ran.items():
        if code:
            raise RuntimeError(f"{sweep.path} at a = {a:g} failed (exit {code}); see {out / 'runs'}")
        found[a] = summary
    rows = []
    for a, summary in found.items():
        case = cases[a][0]
        depth = {"runout": summary.get("runout_depth_averaged"),  # each 2D run reports its cross-check
                 "final_height": summary.get("final_height_depth_averaged")}
        if None in depth.values():
            depth = run_depth_averaged(case)
        rows.append(_row(a, summary, depth))
        log(f"  a = {a:g}: runout {summary['runout']:.3f} (Lube {rows[-1]['runout_lube']:.3f}), "
            f"{summary['wall_s']:.0f} s")
    if sweep.gated:
        passed, lines = lab_gate(rows)
        verdict = f"Gate ({'PASSED' if passed else 'FAILED'}):"
    else:
        passed, lines = None, gate(rows)[1]
        verdict = ("Not gated (the DEM's grain scale; the gate is the lab sweep's, `--gate lab`); the checks of the "
                   "earlier gate, for reference:")
    table = ["| a | h/d | runout | Lube | ratio | d/2 | 2d | 5d | 0.05 h0 | depth-avg | h_inf/r0 | Lube 0.88a^1/6 | "
             "Lajeunesse | mean h/r0 | Lube's | t_stop (front) | 3 sqrt(a) | drift | dofs | steps | wall s |",
             "|" + "---|" * 21]
    fmt = lambda v, f=".3f": "-" if v is None else format(v, f)
    for r in rows:
        column = r["column_factor"] * (r["h_over_d"] or 0.0)  # the column's cell size, in d
        mesh = fmt(r["h_over_d"], "g") + (f" ({column:g} d above the band)" if r["column_factor"] != 1.0 else "")
        if r["far_factor"] > 0:  # in d, like the column's
            mesh += f", far light phase {r['far_factor'] * (r['h_over_d'] or 0.0):g} d"
        table.append(f"| {r['a']:g} | {mesh} | {r['runout']:.3f} | {r['runout_lube']:.2f} | "
                     f"{r['ratio']:.2f} | "
                     f"{fmt(r['runout_half_d'])} | {fmt(r['runout_two_d'])} | {fmt(r['runout_five_d'])} | "
                     f"{fmt(r['runout_h0_20'])} | {r['runout_depth_averaged']:.3f} | "
                     f"{r['final_height']:.3f} | {r['height_lube']:.2f} | {r['height_lajeunesse']:.2f} | "
                     f"{r['mean_thickness']:.3f} | {r['mean_thickness_lube']:.3f} | "
                     f"{fmt(r['t_stop'], '.2f')} ({fmt(r['t_front_stop'], '.2f')}) | {r['t_stop_lube']:.2f} | {r['mass_drift']:.1e} | {r['dofs']} | "
                     f"{r['steps']} | {r['wall_s']:.0f} |")
    origin = (f"Finished runs read from `{source}`" + (f"; not there, so not in the table: a = "
                                                        f"{', '.join(f'{a:g}' for a in missing)}." if missing else ".")
              + (f" Runs of another case than the sweep's, so not in the table: {', '.join(other)}." if other else "")
              if source else f"The points of `cases/collapse/{sweep.path}`, run by this bench (in runs/).")
    report = [f"## {'Gate' if sweep.gated else 'Report'}: runout, height and duration against a, {sweep.scale}", "",
              origin, "",
              "Axisymmetric, markers, each run's mesh (h/d), no-slip bed. "
              "Laws: Lube et al. 2004 (runout 1.24 a / 1.6 a^1/2 [S]; h_inf = 0.88 a^1/6 r0 and t_inf = 3 sqrt(h0/g) "
              "[M]), Lajeunesse et al. 2004 (h_inf = h0 below a = 0.74, 0.74 r0 above [S]). Times in sqrt(r0/g). "
              "Mean h: the column's volume over the deposit's footprint, a r0/(1 + runout)^2, and what Lube's "
              "runout implies.", "",
              *table, "", verdict, "", *lines, "", *_depth_averaged_lines(rows), ""]
    return rows, passed, report


def _other_case(summary, case):
    """How a finished run's resolved case differs from the sweep point's, in what shapes a result (the
    restart rule: keys newer than the run count at their defaults); [] when it is that point's run."""
    from fem_granular.case.blocks import RESULT_NEUTRAL
    from fem_granular.solve.checkpoint import differences_from

    return differences_from(summary.get("case", {}), case, RESULT_NEUTRAL)


DEPTH_AVERAGED_TARGET = 0.05
"""The depth-averaged model is adequate at an a where its runout and height are within 5 % of the 2D run's."""


def _depth_averaged_lines(rows):
    """Per a, whether the 1D depth-averaged model (the same closures, run beside each 2D point) is within
    DEPTH_AVERAGED_TARGET of the 2D runout and height: the cheapest adequate model there."""
    lines = [f"**Cheapest adequate model per a** (the depth-averaged model within {100 * DEPTH_AVERAGED_TARGET:g} % of the 2D "
             "runout and height, else the 2D run):", "",
             "| a | runout 2D | depth-avg | error | h_inf 2D | depth-avg | error | cheapest adequate |", "|" + "---|" * 8]
    for r in rows:
        err_runout = r["runout_depth_averaged"] / r["runout"] - 1.0
        err_height = r["final_height_depth_averaged"] / r["final_height"] - 1.0
        adequate = max(abs(err_runout), abs(err_height)) <= DEPTH_AVERAGED_TARGET
        lines.append(f"| {r['a']:g} | {r['runout']:.3f} | {r['runout_depth_averaged']:.3f} | {100 * err_runout:+.1f} % | "
                     f"{r['final_height']:.3f} | {r['final_height_depth_averaged']:.3f} | {100 * err_height:+.1f} % | "
                     f"{'depth-averaged' if adequate else '2D'} |")
    return lines


def run(out, quick=False, log=print, source=None, which=None, groups=None, paths=False):
    """The whole bench; with ``which`` (a key of SWEEPS) only the gate over that sweep (its runs on
    ``groups``, a ``parallel.Groups``); with ``paths`` only the solver paths side by side
    (bench/collapse_paths.py)."""
    out = Path(out)
    comm = MPI.COMM_WORLD
    t0 = time.perf_counter()
    load = load_average()
    if paths:
        from fem_granular.bench import collapse_paths

        out.mkdir(parents=True, exist_ok=True)
        rows, lines, passed = collapse_paths.run(out, log, quick)
        if comm.rank == 0:
            command = f"fem-granular bench collapse --paths{' --quick' if quick else ''}"
            (out / "report.md").write_text("\n".join(["# Collapse: solver paths", "",
                                                      f"`{command}`: {time.perf_counter() - t0:.0f} s.", "", *lines]))
        return {"paths": rows, "passed": passed}
    if which is not None:
        gate_rows, passed, gate_lines = gate_part(out, log, source, which, groups)
        rows, ref, scaling = [], None, []
    else:
        which = "lab"
        rows, ref = work_precision(quick, log)
        peer_lines = [] if quick else peer_part(out, log)[2]
        scaling = [] if quick else scale_out(SCALE_JOB, log=log)
        gate_rows, passed, gate_lines = gate_part(out, log, source, which) if source or not quick else (None, None, [])
    if comm.rank != 0:
        return {"rows": rows, "reference": ref, "gate": gate_rows, "passed": passed}
    out.mkdir(parents=True, exist_ok=True)
    if not rows:
        _gate_outputs(out, gate_rows, which)
        (out / "report.md").write_text("\n".join([f"# Collapse gate ({which})", "",
                                                  f"`fem-granular bench collapse --gate {which}`: "
                                                  f"{time.perf_counter() - t0:.0f} s, started at {load}.", "",
                                                  *gate_lines]))
        return {"rows": rows, "reference": ref, "gate": gate_rows, "passed": passed}
    write_rows(out / "work_precision.csv", rows)
    _gate_outputs(out, gate_rows, which)
    where = "a = 0.5 at t = 1" if quick else "a = 1"
    work_precision_chart(out / "work_precision.png", rows,
                         [(f"runout ({where})", "error_runout", lambda r: True),
                          (f"final height ({where})", "error_final_height", lambda r: True)],
                         "collapse: work-precision, 2D mu(I) (h, dt, CFL, BE/BDF2) vs the depth-averaged model",
                         ylabel="relative error vs the fine 2D reference")
    wp_lines, best = _work_precision_lines(rows, ref, quick)
    report = ["# Collapse bench" + (" (quick)" if quick else ""), "",
              f"`fem-granular bench collapse{' --quick' if quick else ''}`: {time.perf_counter() - t0:.0f} s "
              f"in all, started at {load}.", "", *wp_lines, "![work-precision](work_precision.png)", "",
              *peer_lines]
    if scaling:
        report += ["## Scale-out: serial against mpirun -n 2", "", *scale_out_lines(scaling), ""]
    report += gate_lines
    (out / "report.md").write_text("\n".join(report))
    return {"rows": rows, "reference": ref, "scaling": scaling, "gate": gate_rows, "passed": passed, "best": best}


def _gate_outputs(out, gate_rows, which):
    if not gate_rows:
        return
    write_rows(out / "gate.csv", gate_rows)
    runout_law_plot(out / "runout_law.png", [(r["a"], r["runout"]) for r in gate_rows], "axisymmetric",
                    f"runout against a (2D mu(I), markers), {SWEEPS[which].scale}",
                    LUBE_RATIO if SWEEPS[which].gated else (0.6, 1.6))
    deposit_law_plot(out / "deposit_law.png", [(r["a"], r["runout"], r["final_height"]) for r in gate_rows],
                     "the deposits against a (2D mu(I), markers)")


# ---- work-precision -------------------------------------------------------------------------
def _case(quick, overrides):
    name, base = QUICK_CASE if quick else ("a1.yaml", [])
    return load_case(ROOT / "cases" / "collapse" / name, [*base, *overrides, "output.xdmf=false"])[0]


# keys added after a stored reference was computed, at the value that reproduces it: left out of the
# fingerprint there, so the reference stays valid
_LATER_KEYS = {("mesh", "column_factor"): 1.0, ("mesh", "far_factor"): 0.0, ("mesh", "far_distance"): 1.0,
               ("mesh", "width_factor"): 1.6, ("mesh", "quadrature_degree"): 6, ("diagnostics", "far_bound"): 0.01,
               ("regularisation", "floor_exponent"): 1.0, ("regularisation", "floor"): "lagree",
               ("physics", "stop_length"): 0.0, ("time", "linearisation"): "newton", ("mesh", "file"): "",
               ("time", "control"): "iterations", ("time", "error_tolerance"): 1e-2, ("time", "error_floor"): 1e-3,
               ("time", "newton_fraction"): 0.2, ("mesh", "follow_grains"): False, ("mesh", "follow_margin"): 4.0,
               ("mesh", "follow_every"): 40}


def _fingerprint(case):
    dump = case.model_dump(mode="json")
    for (block, name), neutral in _LATER_KEYS.items():
        if dump[block].get(name) == neutral:
            del dump[block][name]
    return hashlib.sha256(json.dumps(dump, sort_keys=True).encode()).hexdigest()[:16]


def solve_point(case, comm=MPI.COMM_WORLD):
    """One 2D collapse to arrest (or t_end): headline quantities, cost and where the time went."""
    from fem_granular.scenes.collapse.report import mesh_summary
    from fem_granular.scenes.collapse.scene import CollapseRun

    t0, c0 = time.perf_counter(), time.process_time()
    runner = CollapseRun(case, comm).run()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    last = runner.rows[-1]
    meshes = mesh_summary(runner)
    return {"runout": last["runout"], "final_height": last["height"], "t_final": last["t"],
            "arrested": runner.t_stop is not None, "steps": runner.stepper.step,
            "dofs": round(meshes["dofs_mean"]) if meshes["follow_grains"] else runner.problem.dofs,
            "meshes": meshes.get("meshes", 1), "wall_s": wall, "cpu_s": cpu,
            "breakdown": breakdown([runner.problem.solver], comm, {"setup_s": runner.setup_s})}


def reference(case, quick, log):
    """The fine 2D reference: read from bench/data when stored for exactly this case, else solved
    (and stored, in the full bench)."""
    from fem_granular.output.provenance import provenance

    path = DATA / f"collapse_reference_{_fingerprint(case)}.json"
    if path.exists():
        stored = json.loads(path.read_text())
        log(f"[bench] collapse reference read from {path.name} (computed {stored['provenance'].get('date', '?')}, "
            f"{stored['wall_s']:.0f} s)")
        return stored
    log(f"[bench] collapse reference: solving h = {case.mesh.h_over_d:g} d (stored afterwards)")
    about = {"load": load_average(), "case": case.model_dump(mode="json"), "provenance": provenance()}
    ref = {**solve_point(case), **about}
    ref["breakdown"] = breakdown_line(ref["breakdown"], ref["wall_s"])
    if not quick and MPI.COMM_WORLD.rank == 0:
        DATA.mkdir(exist_ok=True)
        path.write_text(json.dumps(ref, indent=1, default=str))
    return ref


def work_precision(quick, log):
    """The runs first, then the reference (read when stored meanwhile), then the errors."""
    warm = _case(True, ["time.max_steps=2"])
    solve_point(warm)  # JIT outside the timing
    rows, done = [], {}
    for method, setting, overrides in (QUICK_RUNS if quick else FULL_RUNS):
        case = _case(quick, overrides)
        key = _fingerprint(case)
        if key not in done:  # the default point sits on several curves: solve it once
            done[key] = solve_point(case)
        rows.append(_solved_row(method, setting, done[key], log))
    for cells in DEPTH_CELLS[quick]:
        case = _case(quick, [f"depth_averaged_cells={cells}"])
        t0 = time.perf_counter()
        out = run_depth_averaged(case)
        rows.append({"method": "depth-averaged: cells", "setting": f"{cells} cells/r0", "runout": out["runout"],
                     "final_height": out["final_height"], "steps": out["steps"], "dofs": 2 * out["cells"],
                     "wall_s": time.perf_counter() - t0})
        log(f"[bench] collapse depth-averaged {cells}: runout {out['runout']:.4f}, {rows[-1]['wall_s']:.2f} s")
    ref = reference(_case(quick, QUICK_REFERENCE if quick else FULL_REFERENCE), quick, log)
    return _with_errors(rows, ref), ref


def _solved_row(method, setting, point, log):
    """A work-precision row of one solve_point result (logged)."""
    log(f"[bench] collapse {method} {setting}: runout {point['runout']:.4f}, height {point['final_height']:.4f}, "
        f"{point['wall_s']:.1f} s, {point['dofs']} dofs")
    return {"method": method, "setting": setting, **{k: v for k, v in point.items() if k != "breakdown"},
            "breakdown": breakdown_line(point["breakdown"], point["wall_s"])}


def _with_errors(rows, ref):
    """``rows`` with their headline errors relative to ``ref``."""
    for r in rows:
        r.update({f"error_{k}": abs(r[k] / ref[k] - 1) for k in HEADLINE})
    return rows


def basilisk_rows(levels=PEER_LEVELS):
    """Basilisk's stored axisymmetric a = 1 runs at the seed's grains (scripts/basilisk/run, this machine):
    runout at d and height from its final thickness, and its wall time (it runs to t = 6; its front has
    stopped by t = 3.25, fem_granular stops at its energy arrest, t = 3.8)."""
    from fem_granular.scenes.collapse.basilisk import basilisk_deposit

    rows = []
    for level in levels:
        run = basilisk_deposit("axisymmetric", 1.0, 1 / 17.5, level)
        if run is None:
            continue
        source = run["provenance"]
        rows.append({"method": "Basilisk (stored): level", "setting": f"2^{level} cells",
                     "runout": run["summary"]["runout_d"], "final_height": run["summary"]["final_height"],
                     "steps": "-", "dofs": 3 * 4 ** level, "wall_s": source["wall_s"],
                     "breakdown": f"t_end {run['t_end']:g}, load {source['load_average']['mean']:.1f}, "
                                  f"{source['date'][:10]}"})
    return rows


def peer_work_precision(log):
    """fem_granular with Basilisk's model (PEER_MODEL) over h, and Basilisk's stored levels, both against
    one reference: fem_granular with that model on the fine mesh (stored like the main reference)."""
    rows = [_solved_row(method, setting, solve_point(_case(False, overrides)), log)
            for method, setting, overrides in PEER_RUNS]
    rows += basilisk_rows()
    ref = reference(_case(False, PEER_REFERENCE), False, log)
    return _with_errors(rows, ref), ref


def peer_part(out, log):
    """The peer chart, table and report lines: peer_work_precision.{csv,png} in ``out``."""
    rows, ref = peer_work_precision(log)
    if MPI.COMM_WORLD.rank != 0:
        return rows, ref, []
    out.mkdir(parents=True, exist_ok=True)
    write_rows(out / "peer_work_precision.csv", rows)
    work_precision_chart(out / "peer_work_precision.png", rows,
                         [("runout (a = 1, the seed's grains)", "error_runout", lambda r: True),
                          ("final height", "error_final_height", lambda r: True)],
                         "collapse: fem_granular and Basilisk, one model (the max floor), one reference",
                         ylabel="relative error vs fem_granular's fine run")
    lines, _ = _work_precision_lines(rows, ref, False, "Against the peer: Basilisk, the same model (max floor)")
    return rows, ref, [*lines, "![peer work-precision](peer_work_precision.png)", ""]


def _work_precision_lines(rows, ref, quick, heading=None):
    case = "a = 0.5 stopped at t = 1" if quick else "a = 1 (cases/collapse/a1.yaml) to arrest"
    lines = [f"## {heading or 'Work-precision'}: {case}", "",
             f"Reference: 2D, h = {ref['case']['mesh']['h_over_d']:g} d, {ref['dofs']} dofs, {ref['steps']} steps, "
             f"runout {ref['runout']:.5g}, final height {ref['final_height']:.5g} r0; it cost {ref['wall_s']:.0f} s "
             f"({ref['load']}; revision {ref['provenance'].get('git_revision', '?')}).", "",
             "| method | setting | dofs | steps | wall [s] | cpu [s] | runout | final height | err runout | "
             "err height | where the time went |", "|" + "---|" * 11]
    for r in rows:
        cpu = f"{r['cpu_s']:.3g}" if "cpu_s" in r else "-"
        lines.append(f"| {r['method']} | {r['setting']} | {r['dofs']} | {r['steps']} | {r['wall_s']:.3g} | {cpu} | "
                     f"{r['runout']:.4f} | {r['final_height']:.4f} | {r['error_runout']:.2e} | "
                     f"{r['error_final_height']:.2e} | {r.get('breakdown', '')} |")
    best = cheapest(rows, [f"error_{k}" for k in HEADLINE])
    lines += ["", f"**Cheapest adequate model** (both headline quantities within {100 * ACCURACY_TARGET:g} % of the "
              "reference): " + (f"{best['method']} {best['setting']}, {best['wall_s']:.3g} s." if best else
                                "none of the runs; the closest are in the table."), ""]
    return lines, best
