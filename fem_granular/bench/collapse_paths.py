"""The collapse's solver paths side by side: the reference against local error control and a mesh that
follows the grains.

`fem-granular bench collapse --paths` runs each case of :data:`PATH_CASES` on each path of
:data:`PATHS`, one after the other in one process (the JIT warmed first), and reports wall time,
steps, Newton iterations, runout and final height, the new path's speed-up and its differences
from the reference against the goals' tolerances (docs/collapse.md §3.9). ``--quick`` runs the
seed-scale a = 0.5 only.

reference: dt from Newton's iteration count (target 5), each step to snes_rtol 1e-6, on the fixed mesh;
local error: dt from BDF2's error estimate, each Newton to a fraction of it (time.control error);
grain-following mesh: the reference's steps on meshes re-made around the grains (mesh.follow_grains).
"""

import time

from mpi4py import MPI

from fem_granular.bench import breakdown_line, load_average, write_rows
from fem_granular.case import load_case

PATHS = {
    "reference": ["time.control=iterations"],
    "reference, dt_max 0.01": ["time.control=iterations", "time.dt_max=0.01"],
    "local error": ["time.control=error"],
    "grain-following mesh": ["time.control=iterations", "mesh.follow_grains=true"],
    "grain-following mesh, local error": ["time.control=error", "mesh.follow_grains=true"],
}
REFERENCES = ("reference", "reference, dt_max 0.01")
"""name: the case overrides of the path (the others at the case's values). The reference at half its dt
cap shows the reference's own time error, where a case runs it."""

PATH_CASES = [
    # (case file under cases/collapse, label, runout tolerance, height tolerance, speed-up goal, paths)
    ("lab/a5.yaml", "lab a = 5 (r0/d = 100)", 0.02, 0.01, 8.0,
     ("reference", "local error", "grain-following mesh")),
    ("a8.yaml", "seed a = 8 (r0/d = 17.5)", 0.015, 0.01, 5.0, tuple(PATHS)[:4]),
    ("lab/a2.yaml", "lab a = 2 (r0/d = 100)", 0.02, 0.01, None, tuple(PATHS)),
]
QUICK_CASES = [("a0p5.yaml", "seed a = 0.5 (r0/d = 17.5)", 0.02, 0.01, None,
                ("reference", "local error", "grain-following mesh"))]


def run(out, log, quick=False):
    """Rows (one per case and path), the report's lines and whether every goal was met."""
    from fem_granular.bench.collapse import ROOT, solve_point

    warm, _ = load_case(ROOT / "cases" / "collapse" / "a0p5.yaml", ["time.max_steps=4", "output.xdmf=false",
                                                                   "time.control=error"])
    solve_point(warm)  # JIT outside the timing
    load = load_average()
    t0 = time.perf_counter()
    rows = []
    for file, label, runout_tol, height_tol, goal, paths in (QUICK_CASES if quick else PATH_CASES):
        for path in paths:
            case, _ = load_case(ROOT / "cases" / "collapse" / file, [*PATHS[path], "output.xdmf=false"])
            point = solve_point(case)
            log(f"[bench] collapse {label}, {path}: runout {point['runout']:.4f}, height {point['final_height']:.4f}, "
                f"{point['steps']} steps, {point['dofs']} dofs, {point['wall_s']:.1f} s")
            rows.append({"case": file, "label": label, "path": path, "runout_tolerance": runout_tol,
                         "height_tolerance": height_tol, "goal": goal,
                         **{k: v for k, v in point.items() if k != "breakdown"},
                         "newton_iterations": point["breakdown"].get("newton_iterations"),
                         "breakdown": breakdown_line(point["breakdown"], point["wall_s"])})
    _compare(rows)
    if MPI.COMM_WORLD.rank == 0:
        write_rows(out / "paths.csv", rows)
    passed = all(r["met"] for r in rows if "met" in r)
    return rows, _lines(rows, load, time.perf_counter() - t0, quick), passed


def _compare(rows):
    """Each path's speed-up and differences against the reference run of its case; ``met``: within the
    case's tolerances and (where it has one) at or above its speed-up goal."""
    reference = {r["case"]: r for r in rows if r["path"] == "reference"}
    finer = {r["case"]: r for r in rows if r["path"] == "reference, dt_max 0.01"}
    for r in rows:
        ref = reference[r["case"]]
        if r["case"] in finer:  # against the reference's own smaller-step answer
            r["runout_change_finer"] = r["runout"] / finer[r["case"]]["runout"] - 1
            r["height_change_finer"] = r["final_height"] / finer[r["case"]]["final_height"] - 1
        r["speed_up"] = ref["wall_s"] / r["wall_s"]
        r["runout_change"] = r["runout"] / ref["runout"] - 1
        r["height_change"] = r["final_height"] / ref["final_height"] - 1
        if r["path"] not in REFERENCES:
            accurate = abs(r["runout_change"]) <= r["runout_tolerance"] and abs(r["height_change"]) <= r["height_tolerance"]
            r["met"] = accurate and (r["goal"] is None or r["speed_up"] >= r["goal"])


def _lines(rows, load, wall, quick):
    lines = [f"## Solver paths: the reference against local error control and a grain-following mesh"
             f"{' (quick)' if quick else ''}",
             "", f"{wall:.0f} s, one process, started at {load}; each run to arrest.", "",
             ("Changes are against the reference (the goals' tolerances in brackets) and, where it ran, against "
              "the reference at dt_max 0.01 (its own time error)."), "",
             ("| case | path | dofs (mean) | steps | Newton | wall | speed-up (goal) | runout | change (tol.) | h_inf |"
              " change (tol.) | vs dt_max 0.01: runout, h_inf | verdict |"), "|---" * 13 + "|"]
    for r in rows:
        goal = f" ({r['goal']:g}x)" if r["goal"] and "met" in r else ""
        verdict = "" if "met" not in r else ("met" if r["met"] else "NOT met")
        finer = (f"{100 * r['runout_change_finer']:+.2f} %, {100 * r['height_change_finer']:+.2f} %"
                 if "runout_change_finer" in r else "")
        lines.append(f"| {r['label']} | {r['path']} | {r['dofs']} | {r['steps']} | {r['newton_iterations']} | "
                     f"{r['wall_s']:.0f} s | "
                     f"{r['speed_up']:.2f}x{goal} | {r['runout']:.4f} | {100 * r['runout_change']:+.2f} % "
                     f"({100 * r['runout_tolerance']:g} %) | {r['final_height']:.4f} | "
                     f"{100 * r['height_change']:+.2f} % ({100 * r['height_tolerance']:g} %) | {finer} | {verdict} |")
    return lines + [""]
