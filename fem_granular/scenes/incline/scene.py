"""Run an incline case: solve (laminar start, Xi_2 continuation, figure family), diagnose, write."""

import logging
import time

import numpy as np
from dolfinx import fem
from mpi4py import MPI

from fem_granular.errors import AdmissibilityError
from fem_granular.output.profiles import LineProfile, gather_nodal
from fem_granular.scenes.incline import closures as c
from fem_granular.scenes.incline.problem import InclineProblem, interval_mesh
from fem_granular.solve.continuation import march

log = logging.getLogger("fem_granular.incline")

class InclineSolution:
    """Profiles and scalar diagnostics of one converged solve (identical on every rank)."""

    def __init__(self, problem):
        self.model = problem.model
        self.p = p = problem.parameters()
        nodal = {}
        for (V, dofs), name in zip(problem.subspaces, problem.names):
            f = fem.Function(V)
            f.x.array[:] = problem.w.x.array[dofs]
            y, nodal[name] = gather_nodal(f)
        self.y = y
        self.profiles = {name: LineProfile(y, v, problem.degree) for name, v in nodal.items()}
        n = nodal["n"]
        T = nodal.get("T", np.zeros_like(n))
        fields = {"u": nodal["u"], "n": n, "nu": p.nu_m * n, "porosity": 1 - p.nu_m * n,
                  "tke": c.turbulent_kinetic_energy(n), "T": T}
        fields["dT"] = np.zeros_like(n) if self.model == "laminar" else self.profiles["T"].derivative_at_nodes()
        if self.model == "first_order":
            fields["e"] = nodal["e"]
        fields["dissipation"] = c.dissipation(self.model, n, fields["dT"], nodal.get("e"), p)
        self.fields = fields
        self.G_n = c.normal_stress_slope(n, T, p)

        scalars = {
            "u_plane": fields["u"][0], "u_surface": fields["u"][-1],
            "porosity_plane": fields["porosity"][0], "porosity_surface": fields["porosity"][-1],
            "k_surface": fields["tke"][-1], "k_plane": fields["tke"][0],
        }
        if self.model == "laminar":
            scalars.update(dissipation_plane=0.0, dissipation_surface=0.0)
        else:
            slope0, slope1 = problem.plane_and_surface_slopes()
            scalars.update(T_plane=T[0], T_surface=T[-1], dT_plane=slope0, dT_surface=slope1, T_min=T.min())
            e = nodal.get("e", np.full_like(n, np.nan))
            # at the boundaries T' from the T equation's fluxes, more accurate than the nodal derivative
            scalars.update(dissipation_plane=c.dissipation(self.model, n[0], slope0, e[0], p),
                           dissipation_surface=c.dissipation(self.model, n[-1], slope1, e[-1], p))
            if self.model == "first_order":
                first_integral = e - p.kappa * T
                scalars.update(e_surface=e[-1], e_min=e.min(),
                               first_integral_error=float(np.abs(first_integral - first_integral[0]).max()))
        scalars["G_n_max"] = self.G_n.max()
        self.scalars = {k: float(v) for k, v in scalars.items()}

    def check_admissible(self, label):
        """Raise AdmissibilityError naming the field, where, and the bound (nothing is clipped)."""
        p = self.p
        f = self.fields
        checks = [("G_n", self.G_n, lambda v: v < 0, "< 0 (well-posedness of (47))"),
                  ("n", f["n"], lambda v: v < c.n_inf(p), f"< n_inf = {c.n_inf(p):.6g}")]
        if self.model != "laminar":
            checks.append(("T", f["T"], lambda v: v > 0, "> 0"))
        if self.model == "first_order":
            checks.append(("e", f["e"], lambda v: v >= 0, ">= 0"))
        for name, values, ok, bound in checks:
            bad = ~ok(values)
            if bad.any():
                i = int(np.argmax(bad))
                raise AdmissibilityError(
                    f"{label}: inadmissible solution: {name} = {values[i]:.6g} at y = {self.y[i]:.6g} "
                    f"(must be {bound}); {int(bad.sum())} of {len(values)} nodes violate it",
                    quantity=name, value=float(values[i]), where=f"y = {self.y[i]:.6g}", bound=bound)


def _march_parameter(problem, name, start, target, steps, min_fraction):
    return march(problem.solve, lambda v: problem.set(**{name: v}), start, target, steps=steps,
                 min_fraction=min_fraction, save=problem.save, restore=problem.restore, name=name)


def build_problems(case, comm=MPI.COMM_WORLD):
    """Mesh, laminar problem and model problem for a case (forms compiled here, once).

    The laminar problem is always built: its solution is the turbulent models' starting point.
    """
    msh = interval_mesh(case.mesh.cells, comm)
    params = case.physics.parameters()
    options = dict(case.solver.petsc_options)
    laminar = InclineProblem(msh, "laminar", params, case.mesh.degree, options)
    model = laminar if case.physics.model == "laminar" else InclineProblem(msh, case.physics.model, params,
                                                                         case.mesh.degree, options)
    return {"mesh": msh, "laminar": laminar, "model": model}


def solve_family(case, problems=None, comm=MPI.COMM_WORLD):
    """Solve the case's model (and the laminar limit) at every figure value; returns a dict.

    The first solve starts from the laminar solution with Xi_2 = 0 and marches Xi_2 to its target;
    each later figure value is reached by continuation from the previous one. ``problems`` (from
    :func:`build_problems` for the same mesh, degree and model) are reused when given.
    """
    phys = case.physics
    problems = problems or build_problems(case, comm)
    msh, laminar, model = problems["mesh"], problems["laminar"], problems["model"]
    p0 = phys.parameters()
    for problem in {id(laminar): laminar, id(model): model}.values():
        problem.set(**vars(p0))
    cont = case.continuation
    vary = case.figure.vary if case.figure else None
    points = list(case.figure.values) if case.figure else [None]
    results = []
    previous = None
    for point in points:
        t0 = time.perf_counter()
        label = f"{vary}={point}" if vary else "case"
        iterations = 0
        if previous is None:
            start = c.plane_conditions(p0)
            laminar.set(**({vary: point} if vary else {}))
            laminar.set_initial(u=lambda y: start["u"] + 0 * y, n=lambda y: start["n"] + 0 * y)
            iterations += laminar.solve({"model": "laminar", **({vary: point} if vary else {})})
        else:
            iterations += sum(i for _, i in _march_parameter(laminar, vary, previous, point, 1, cont.min_fraction))
        lam = InclineSolution(laminar)
        lam.check_admissible(f"laminar, {label}")
        if model is not laminar:
            if previous is None:
                model.set(**({vary: point} if vary else {}))
                plane = c.plane_conditions(model.parameters())
                model.set_initial(u=lam.profiles["u"].at, n=lam.profiles["n"].at, T=lambda y: plane["T"] + 0 * y)
                if phys.model == "first_order":
                    model.set_initial(e=lambda y: plane["e"] + 0 * y)
                # Xi_2 = 0 decouples the energy equation: march the production in from there.
                iterations += sum(i for _, i in _march_parameter(model, "Xi_2", 0.0, phys.Xi_2, cont.steps,
                                                                 cont.min_fraction))
            else:
                iterations += sum(i for _, i in _march_parameter(model, vary, previous, point, 1, cont.min_fraction))
            sol = InclineSolution(model)
            sol.check_admissible(f"{phys.model}, {label}")
        else:
            sol = lam
        wall = time.perf_counter() - t0
        log.info("incline %s %s: u_surface=%.8g dissipation_plane=%.8g (%d Newton iterations, %.3f s)",
                 phys.model, label, sol.scalars["u_surface"], sol.scalars["dissipation_plane"], iterations, wall)
        results.append({"value": point, "solution": sol, "laminar": lam, "newton_iterations": iterations,
                        "wall_s": wall, "fields_snapshot": model.save()})
        previous = point
    return {"mesh": msh, "model": model, "laminar": laminar, "vary": vary, "results": results}


def run(case, run_dir):
    """Solve the case and write its folder's contents; returns the summary's scalar part."""
    from fem_granular.scenes.incline.report import write_outputs

    t0 = time.perf_counter()
    family = solve_family(case, comm=run_dir.comm)
    solve_wall = time.perf_counter() - t0
    return write_outputs(case, family, run_dir, solve_wall)
