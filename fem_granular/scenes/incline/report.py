"""Outputs of an incline run: profiles CSV, XDMF fields, the paper-style PNG, summary scalars."""

from fem_granular.output.fields import FieldWriter
from fem_granular.output.plots import COLOURS, profile_panels
from fem_granular.scenes.incline import closures as c

PROFILE_FIELDS = ("u", "n", "nu", "porosity", "T", "dT", "e", "tke", "dissipation")
"""The columns of profiles.csv, in order (InclineSolution.profiles keys)."""

PANELS = [("porosity", "porosity 1 - ν"), ("u", "velocity u"), ("tke", "turbulent kinetic energy k"),
          ("dissipation", "turbulent dissipation")]
SYMBOLS = {"sigma": "σ", "varsigma": "ς", "varsigma_prime": "ς'"}


def _headline(case, results):
    if case.figure is None:
        return results[0]
    base = getattr(case.physics, case.figure.vary)
    return min(results, key=lambda r: abs(r["value"] - base))


def write_outputs(case, family, run_dir, solve_wall):
    model_name = case.physics.model
    vary = family["vary"]
    results = family["results"]

    # Profiles, long format: one row per (curve, node).
    columns = {k: [] for k in ("model", "parameter", "value", "y", *PROFILE_FIELDS)}
    curves = []
    for i, r in enumerate(results):
        members = [(model_name, r["solution"])]
        if model_name != "laminar" and case.figure is not None and case.figure.laminar:
            members.append(("laminar", r["laminar"]))
        for name, sol in members:
            for j, y in enumerate(sol.y):
                columns["model"].append(name)
                columns["parameter"].append(vary or "")
                columns["value"].append(r["value"] if vary else "")
                columns["y"].append(y)
                for field in PROFILE_FIELDS:
                    columns[field].append(sol.fields[field][j] if field in sol.fields else "")
            label = f"{SYMBOLS[vary]} = {r['value']:g}" if vary else model_name
            curves.append({"label": label if name != "laminar" else f"{label} (laminar)",
                           "colour": COLOURS[i % len(COLOURS)], "dashed": name == "laminar", "y": sol.y,
                           "fields": {k: v for k, v in sol.fields.items()
                                      if not (name == "laminar" and k == "dissipation")}})
    run_dir.write_csv("profiles.csv", columns)

    if case.output.xdmf:
        problem = family["model"]
        f = problem.fields
        p = problem.p
        expressions = {"u": f.u, "n": f.n, "nu": p.nu_m * f.n, "porosity": 1 - p.nu_m * f.n,
                       "tke": c.turbulent_kinetic_energy(f.n)}
        if model_name != "laminar":
            expressions["T"] = f.T
            expressions["dissipation"] = c.dissipation(model_name, f.n, f.T.dx(0), f.e, p)
        if model_name == "first_order":
            expressions["e"] = f.e
        # One file; its "time" is the figure parameter's value (0 for a single solve).
        with FieldWriter(run_dir.path("fields.xdmf"), family["mesh"], expressions) as writer:
            for r in results:
                problem.restore(r["fields_snapshot"])
                writer.write(r["value"] if vary else 0.0)

    if case.output.plots and run_dir.comm.rank == 0:
        title = case.title or f"incline, {model_name.replace('_', '-')} model"
        profile_panels(run_dir.path("profiles.png"), PANELS, curves, depth_label="y (0 plane, 1 free surface)",
                       title=title)

    head = _headline(case, results)
    points = []
    for r in results:
        entry = {"model": model_name}
        if vary:
            entry[vary] = r["value"]
        entry.update(r["solution"].scalars)
        entry["newton_iterations"] = r["newton_iterations"]
        entry["wall_s"] = r["wall_s"]
        entry["laminar"] = r["laminar"].scalars
        points.append(entry)
    summary = {"scene": "incline", "model": model_name}
    summary.update(head["solution"].scalars)
    summary["laminar_u_surface"] = head["laminar"].scalars["u_surface"]
    summary["newton_iterations"] = sum(r["newton_iterations"] for r in results)
    summary["dofs"] = family["model"].dofs
    summary["cells"] = case.mesh.cells
    summary["degree"] = case.mesh.degree
    summary["solve_wall_s"] = solve_wall
    if vary:
        summary["figure"] = {"vary": vary, "headline": {vary: head["value"]}, "points": points}
    summary["plane_conditions"] = {k: float(v) for k, v in _plane(head["solution"].p).items()}
    return summary


def _plane(p):
    plane = c.plane_conditions(p)
    return {"T_0": plane["T"], "e_0": plane["e"], "n_b": plane["n"]}
