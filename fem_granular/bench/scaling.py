"""Cost against problem size: `fem-granular bench scaling`.

The collapse at a = 1 at the lab grain scale (cases/collapse/lab/a1.yaml, r0/d = 100) on meshes from
h = 5 d (its converged mesh) to h = 0.625 d (about 12k to 800k dofs), each a separate ``bench.scale``
process marching the same first steps of the collapse, serially:

(a) the cost per Newton iteration of the default path (assembly and the MUMPS LU factorisation,
    the triangular solves) and the process's peak memory against the dofs, with the fitted
    exponents (least squares in log-log, 95 % intervals);
(b) at the last state of each march, the same Jacobian solved by each linear-solver path of
    :data:`LINEAR_PATHS` (case options a user can put in ``solver.petsc_options``): iterations,
    time from a cold start (factorisation or multigrid set-up included) and the residual reached;
(c) the same paths at h = 3.5 d against the viscosity contrast: the light phase's viscosity
    ``two_phase.eta_air`` from 100 times below the case's to 100 times above.
"""

import math
import time
from pathlib import Path

import numpy as np

from fem_granular.bench import load_average, scale_out, write_rows

CASE = "lab/a1.yaml"
SIZES = (5.0, 3.5, 2.5, 1.75, 1.25, 0.9, 0.625)
"""h / d of the full bench (h >= d/4 keeps Jop's law well posed); --quick runs the first two."""
STEPS = 12
"""Time steps of each march (the same for every mesh)."""
ETA_AIR = (5e-7, 5e-6, 5e-5, 5e-4, 5e-3)
"""The light phase's viscosities of (c); the case's is 5e-5."""

_SCHUR = {"ksp_type": "fgmres", "ksp_rtol": 1e-8, "ksp_max_it": 500, "ksp_gmres_restart": 200,
          "pc_type": "fieldsplit", "pc_fieldsplit_detect_saddle_point": True, "pc_fieldsplit_type": "schur",
          "pc_fieldsplit_schur_fact_type": "full", "pc_fieldsplit_schur_precondition": "selfp",
          "fieldsplit_0_ksp_type": "preonly", "fieldsplit_1_ksp_type": "preonly"}
LINEAR_PATHS = {
    "LU (MUMPS), the default": {"ksp_type": "preonly", "pc_type": "lu", "pc_factor_mat_solver_type": "mumps"},
    "Schur fieldsplit, GAMG on u, Jacobi on S": {**_SCHUR, "fieldsplit_0_pc_type": "gamg",
                                                 "fieldsplit_1_pc_type": "jacobi"},
    "Schur fieldsplit, exact blocks (LU on u and on S's pre)": {
        **_SCHUR, "fieldsplit_0_pc_type": "lu", "fieldsplit_0_pc_factor_mat_solver_type": "mumps",
        "fieldsplit_1_pc_type": "lu", "fieldsplit_1_pc_factor_mat_solver_type": "mumps"},
}
"""The linear-solver paths compared on one Jacobian. The Schur complement is preconditioned by
PETSc's selfp, A11 - A10 diag(A00)^-1 A01 (the viscosity-weighted pressure mass matrix measured
worse: 145 iterations against 37 at 14k dofs, the inertia of the light phase dominating there).
The exact-block path isolates the Schur approximation: its iterations are the floor of any
multigrid variant."""


def linear_paths(solver, paths=LINEAR_PATHS):
    """Solve the Jacobian at ``solver``'s current state with each path; [{path, iterations, reason,
    seconds, relative_residual}] (collective)."""
    from petsc4py import PETSc

    A, b = solver.linearise()
    rows = []
    for k, (name, options) in enumerate(paths.items()):
        prefix = f"fg_linear{k}_"
        db = PETSc.Options()
        for key, value in options.items():
            db[prefix + key] = value
        ksp = PETSc.KSP().create(solver.comm)
        ksp.setOptionsPrefix(prefix)
        ksp.setOperators(A)
        ksp.setFromOptions()
        dx = b.duplicate()
        t0 = time.perf_counter()
        ksp.solve(b, dx)
        seconds = time.perf_counter() - t0
        r = b.duplicate()
        A.mult(dx, r)
        r.axpy(-1.0, b)
        rows.append({"path": name, "iterations": ksp.getIterationNumber(), "reason": int(ksp.getConvergedReason()),
                     "seconds": seconds, "relative_residual": r.norm() / b.norm()})
        for key in options:
            db.delValue(prefix + key)
        for obj in (ksp, dx, r):
            obj.destroy()
    return rows


def fit_exponent(x, y):
    """(exponent, its 95 % half-width) of y ~ x^k by least squares in log-log (None with < 3 points)."""
    lx, ly = np.log(np.asarray(x, float)), np.log(np.asarray(y, float))
    if len(lx) < 2:
        return None, None
    k, c = np.polyfit(lx, ly, 1)
    if len(lx) < 3:
        return float(k), None
    from scipy import stats

    resid = ly - (k * lx + c)
    se = math.sqrt(float(resid @ resid) / (len(lx) - 2) / float(((lx - lx.mean()) ** 2).sum()))
    return float(k), float(stats.t.ppf(0.975, len(lx) - 2) * se)


COST_PARTS = (("assembly (F and J)", ("residual_s", "jacobian_s")), ("LU factorisation", ("factor_s",)),
              ("triangular solves", ("triangular_s",)), ("SNES in all", ("snes_s",)))


def size_row(result):
    """One mesh's row: dofs, per-Newton-iteration costs, peak memory, each linear path's numbers."""
    b = result["breakdown"]
    newton = max(b["newton_iterations"], 1)
    row = {"h_over_d": result["h_over_d"], "dofs": result["dofs"], "steps": result["steps"],
           "newton_iterations": b["newton_iterations"], "memory_mb": result["memory_max_mb"]}
    for label, keys in COST_PARTS:
        row[f"{label} per iteration [s]"] = sum(b[k] for k in keys) / newton
    for path in result.get("linear_paths", []):
        row[f"{path['path']}: iterations"] = iterations_label(path)
        row[f"{path['path']}: seconds"] = path["seconds"]
    return row


def iterations_label(path):
    """A path's iteration count when it converged, "no (n)" when it stopped at n iterations unconverged."""
    return path["iterations"] if path["reason"] > 0 else f"no ({path['iterations']})"


def _iterations(value):
    return f"{value} its" if isinstance(value, int) or str(value).isdigit() else str(value)


def chart(path, rows, fits):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fem_granular.output.plots import save

    fig, (ax, am) = plt.subplots(1, 2, figsize=(11, 4.3))
    dofs = [r["dofs"] for r in rows]
    for label, _ in COST_PARTS:
        k, hw = fits[label]
        ax.loglog(dofs, [r[f"{label} per iteration [s]"] for r in rows], "o-",
                  label=f"{label}: dofs^{k:.2f}" + (f" +- {hw:.2f}" if hw else ""))
    for name in LINEAR_PATHS:
        if name.startswith("LU"):
            continue
        pts = [(r["dofs"], r[f"{name}: seconds"]) for r in rows
               if isinstance(r.get(f"{name}: iterations"), int)]
        if pts:
            ax.loglog(*zip(*pts), "s--", label=f"one solve: {name}")
    ax.set_xlabel("dofs")
    ax.set_ylabel("wall time [s]")
    ax.set_title(f"collapse {CASE}: cost per Newton iteration (serial)", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    k, hw = fits["memory"]
    am.loglog(dofs, [r["memory_mb"] for r in rows], "o-", label=f"peak memory: dofs^{k:.2f}"
              + (f" +- {hw:.2f}" if hw else ""))
    am.set_xlabel("dofs")
    am.set_ylabel("peak resident memory [MB]")
    am.grid(alpha=0.3, which="both")
    am.legend(fontsize=8)
    fig.tight_layout()
    save(fig, path)


def run(out_dir, quick=False, log=print):
    from mpi4py import MPI

    from fem_granular.case import CaseError

    if MPI.COMM_WORLD.size > 1:  # (scale_out starts its serial jobs itself; it cannot inside an MPI job)
        raise CaseError("bench scaling runs each mesh as its own serial process: run it without mpirun")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t_start, load = time.perf_counter(), load_average()
    results = []
    for h in SIZES[:2] if quick else SIZES:
        (result,) = scale_out(["collapse", 1.0, h, 4 if quick else STEPS, "--case", CASE, "--linear"], ranks=(1,),
                              log=log)
        result["h_over_d"] = h
        results.append(result)
        for path in result.get("linear_paths", []):
            log(f"[bench] h = {h:g} d, {result['dofs']} dofs, {path['path']}: {path['iterations']} iterations "
                f"(reason {path['reason']}), {path['seconds']:.3g} s, |r|/|b| = {path['relative_residual']:.1e}")
    contrast = []
    for eta in ETA_AIR[1:3] if quick else ETA_AIR:
        (result,) = scale_out(["collapse", 1.0, SIZES[1], 4 if quick else STEPS, "--case", CASE, "--linear",
                               "--set", f"two_phase.eta_air={eta}"], ranks=(1,), log=log)
        contrast.append({"eta_air": eta, **{f"{p['path']}: iterations": iterations_label(p)
                                            for p in result["linear_paths"]}})
    rows = [size_row(r) for r in results]
    write_rows(out_dir / "scaling.csv", rows)
    dofs = [r["dofs"] for r in rows]
    fits = {label: fit_exponent(dofs, [r[f"{label} per iteration [s]"] for r in rows]) for label, _ in COST_PARTS}
    fits["memory"] = fit_exponent(dofs, [r["memory_mb"] for r in rows])
    chart(out_dir / "scaling.png", rows, fits)

    def exponent(name):
        k, hw = fits[name]
        return f"{k:.2f}" + (f" +- {hw:.2f}" if hw else "")

    lines = [f"# Cost against problem size (collapse {CASE}, a = 1, serial)", "",
             f"{load}; {len(rows)} meshes, {STEPS if not quick else 4} steps each; "
             f"{time.perf_counter() - t_start:.0f} s in all.", "",
             "| h/d | dofs | Newton | " + " | ".join(f"{label} per iteration [s]" for label, _ in COST_PARTS)
             + " | peak memory [MB] |", "|" + "---|" * (4 + len(COST_PARTS))]
    for r in rows:
        lines.append(f"| {r['h_over_d']:g} | {r['dofs']} | {r['newton_iterations']} | "
                     + " | ".join(f"{r[f'{label} per iteration [s]']:.3g}" for label, _ in COST_PARTS)
                     + f" | {r['memory_mb']:.0f} |")
    lines += ["", "Fitted exponents (cost ~ dofs^k, 95 %): "
              + "; ".join(f"{label} {exponent(label)}" for label, _ in COST_PARTS)
              + f"; peak memory {exponent('memory')}.", "",
              "## Linear-solver paths on the last Jacobian of each march", "",
              "| dofs | " + " | ".join(LINEAR_PATHS) + " |", "|" + "---|" * (1 + len(LINEAR_PATHS))]
    for r in rows:
        cells = [f"{_iterations(r.get(f'{name}: iterations', '-'))}, "
                 f"{r.get(f'{name}: seconds', float('nan')):.3g} s" for name in LINEAR_PATHS]
        lines.append(f"| {r['dofs']} | " + " | ".join(cells) + " |")
    lines += ["", "(\"no (n)\": not converged to 1e-8 in n iterations; times from a cold start.)", "",
              f"## Against the viscosity contrast (h = {SIZES[1]:g} d; the case's eta_air is 5e-5)", "",
              "| eta_air | " + " | ".join(LINEAR_PATHS) + " |", "|" + "---|" * (1 + len(LINEAR_PATHS))]
    lines += [f"| {c['eta_air']:g} | " + " | ".join(str(c[f"{name}: iterations"]) for name in LINEAR_PATHS) + " |"
              for c in contrast]
    (out_dir / "report.md").write_text("\n".join(lines) + "\n")
    write_rows(out_dir / "contrast.csv", contrast)
    return {"rows": rows, "fits": fits, "contrast": contrast}
