"""Run a vibrocell case: steady state by pseudo-time (2D from the extruded 1D column, side walls
continued from elastic), or a transient run on the shared stepper; then diagnose and write."""

import logging
import time

import numpy as np
import ufl
from mpi4py import MPI

from fem_granular.errors import AdmissibilityError, ConservationError
from fem_granular.output.log import Progress
from fem_granular.output.profiles import LineProfile, gather_nodal
from fem_granular.output.sampling import sample
from fem_granular.scenes.vibrocell.case import walls_of
from fem_granular.scenes.vibrocell.forms import BASE, LEFT, RIGHT, base_flux, stress, viscous_heating, wall_fluxes
from fem_granular.scenes.vibrocell.problem import VibrocellProblem
from fem_granular.scenes.vibrocell.reference import isothermal_temperature
from fem_granular.solve.checkpoint import Checkpointer, rows_from_arrays, rows_to_arrays
from fem_granular.solve.stepping import StepControl, SteppingError, TimeStepper, pseudo_transient

log = logging.getLogger("fem_granular.vibrocell")


FIELD_NAMES = ("density", "velocity", "temperature")
"""The unknown's sub-spaces (l, u, th), as the stall diagnoses name them."""


def initial_temperature(case):
    """The near-elastic isothermal estimate (sqrt 2/3) V*^2/((1 - e^2) Phi) (reference.isothermal_temperature
    with Jenkins-Richman's cooling rate, c* = 0), kept in [1, 1000] and
    hot enough that the starting atmosphere is dilute (phi(0) ~ Phi g/Theta <= 0.3)."""
    if case.initial.Theta != "auto":
        return float(case.initial.Theta)
    e, V = case.physics.restitution, case.base.V_star
    if case.base.type == "thermal":
        return case.base.Theta_base
    dilute = case.column_load * case.physics.gravity / 0.3
    if e >= 1 or V == 0:
        return max(10.0, dilute)
    return min(max(isothermal_temperature(e, case.column_load, V), 1.0, dilute), 1000.0)


def _extreme(problem, index, largest):
    """(value, where) of the largest or smallest owned value of unknown ``index`` (0: l, 2: th), collective;
    ``where`` names the place: "height y = ..." in the column, "(x, y) = (..., ...)" in the cell."""
    comm = problem.mesh.comm
    V, dofs = problem.subspaces[index]
    owned = V.dofmap.index_map.size_local
    values = problem.w.x.array[dofs][:owned]
    sign = 1.0 if largest else -1.0
    local = (sign * float(values.max() if largest else values.min()) if owned else -np.inf, comm.rank)
    value, rank = comm.allreduce(local, op=MPI.MAXLOC)
    i = int(np.argmax(sign * values)) if comm.rank == rank else 0
    x = comm.bcast(V.tabulate_dof_coordinates()[i, :problem.gdim] if comm.rank == rank else None, root=rank)
    x = np.round(x, 12) + 0.0  # (a wall node prints as 0, not 4.6e-17)
    where = f"height y = {x[0]:.4g}" if problem.gdim == 1 else f"(x, y) = ({x[0]:.4g}, {x[1]:.4g})"
    return sign * value, where


def inadmissibility(problem, positivity_only=False):
    """Why the current state lies outside the closures' range, or None: the packing fraction at the rdf
    cap, or a linear unknown (phi or Theta itself, ``numerics``) that is not positive (collective)."""
    from fem_granular.scenes.vibrocell.closures.rdf import PHI_CAP

    for index, name, log_unknown in ((0, "phi", problem.log_density), (2, "Theta", problem.log_temperature)):
        if log_unknown:
            continue  # exp(.) > 0
        smallest, where = _extreme(problem, index, largest=False)
        if not smallest > 0:
            key = "density_unknown" if index == 0 else "temperature_unknown"
            return (f"{name} = {smallest:.4g} at {where} is not positive: the linear unknown "
                    f"(numerics.{key} = linear) has undershot; numerics.{key} = log keeps it positive")
    if positivity_only:
        return None
    l_max, where = _extreme(problem, 0, largest=True)
    phi_max = float(problem.density(l_max))
    if not phi_max <= 1.0:  # (no volume fraction at all: no bed packs beyond 0.74)
        return (f"phi = {phi_max:.4g} at {where} exceeds 1, so it is no volume fraction: the iterate ran past the "
                f"packing limit {PHI_CAP} and diverged, it is not a packed bed; whether and where the bed packs, a "
                "run in physical time (mode: transient) shows")
    if not phi_max < PHI_CAP:
        return (f"phi = {phi_max:.4g} at {where} reaches the packing limit {PHI_CAP} of the radial "
                f"distribution function (random close packing 0.64): the bed has packed and the kinetic-theory "
                f"closures no longer hold; use fewer grains or more base input")
    return None


def check_admissible(problem, label):
    """Raise AdmissibilityError when the state is outside the closures' range (nothing is clipped)."""
    reason = inadmissibility(problem)
    if reason is not None:
        raise AdmissibilityError(f"{label}: inadmissible state: {reason}")


def column_case(case):
    """The 1D column of a 2D case (same height, vertical mesh and physics, elastic walls)."""
    return case.model_copy(update={"cell": case.cell.model_copy(update={"dimension": 1}),
                                   "walls": case.walls.model_copy(update={"e_wall_left": 1.0, "e_wall_right": 1.0}),
                                   "mesh": case.mesh.model_copy(update={"file": ""})})


def steady_state(problem, label, progress=None):
    """Pseudo-time to the steady state from the current one; returns (steps, Newton iterations)."""
    s = problem.case.steady
    tol = s.tol * problem.mass()

    linear = not (problem.log_density and problem.log_temperature)
    if progress is not None:
        progress.reset()

    def on_step(step, dt, r):
        if linear:  # a negative phi or Theta is no state to continue from
            reason = inadmissibility(problem, positivity_only=True)
            if reason is not None:
                raise AdmissibilityError(f"{label}: inadmissible state at pseudo-time step {step}: {reason}")
        if progress is not None and step % 10 == 0:
            progress(step, problem.solver.snes.getIterationNumber(), dt=dt, extra=f"|R|={r:.2e} {label}",
                     residual=r, tolerance=tol)

    try:
        steps, r, its = pseudo_transient(problem.solver, problem.history, s.dt0, tol, dt_max=s.dt_max,
                                         max_steps=s.max_steps, on_step=on_step,
                                         context_name=f"pseudo-time ({label})", inner_rtol=s.inner_rtol,
                                         field_names=FIELD_NAMES)
    except SteppingError as error:
        # a stall at a packed (or negative) state is that state's fault, not the stepping's
        reason = inadmissibility(problem)
        if reason is not None:
            raise AdmissibilityError(f"{label}: no steady state; pseudo-time stopped at an inadmissible state: "
                                     f"{reason} ({error})") from error
        raise
    log.info("steady %s: %d pseudo-time steps, %d Newton iterations, |R| = %.2e", label, steps, its, r)
    return steps, its


def set_column_state(problem, progress=None):
    """Give a 2D ``problem`` the steady state of its 1D column (elastic walls) extruded across the cell:
    the exact 2D state with elastic walls. Returns the column's (pseudo-time steps, Newton iterations)."""
    case = problem.case
    column = VibrocellProblem(column_case(case), comm=problem.mesh.comm, petsc_options=dict(case.solver.petsc_options))
    column.set_atmosphere(initial_temperature(case))
    steps, its = steady_state(column, "1D column start", progress)
    l_col = LineProfile(*gather_nodal(column.field(0)), case.mesh.velocity_degree - 1)
    th_col = LineProfile(*gather_nodal(column.field(2)), case.mesh.velocity_degree - 1)
    problem.set_state(l_col.at, th_col.at)
    return steps, its


def solve_steady(case, comm):
    """The steady state; 2D cells start from their 1D column and continue the walls from elastic."""
    progress = Progress(log, "vibrocell", every=1)
    stats = {"pseudo_steps": 0, "newton_iterations": 0}
    Theta0 = initial_temperature(case)
    if case.dimension == 1:
        problem = VibrocellProblem(case, comm=comm, petsc_options=dict(case.solver.petsc_options))
        problem.set_atmosphere(Theta0)
        steps, its = steady_state(problem, "1D column", progress)
        stats.update(pseudo_steps=steps, newton_iterations=its)
        return problem, stats
    problem = VibrocellProblem(case, comm=comm, petsc_options=dict(case.solver.petsc_options))
    steps, its = set_column_state(problem, progress)
    stats["pseudo_steps"] += steps
    stats["newton_iterations"] += its
    target = (case.walls.e_wall_left, case.walls.e_wall_right)
    stages = 2 if min(target) < 1 else 1
    for k in range(1, stages + 1):
        frac = k / stages
        problem.params.walls.e_left.value = 1 - frac * (1 - target[0])
        problem.params.walls.e_right.value = 1 - frac * (1 - target[1])
        steps, its = steady_state(problem, f"walls {float(problem.params.walls.e_left.value):.3g}/"
                                           f"{float(problem.params.walls.e_right.value):.3g}", progress)
        stats["pseudo_steps"] += steps
        stats["newton_iterations"] += its
    return problem, stats


def diagnostics(problem):
    """Scalars and profiles of the current state (collective; identical on every rank)."""
    case, comm = problem.case, problem.mesh.comm
    s, e, dx, ds = problem.state, problem.params.e, problem.dx, problem.ds
    closure = problem.closure

    integral = problem.integral  # (name, integrand): compiled once per problem
    H, W = case.cell.height, case.cell.width
    out = {}
    mass = problem.mass()
    out["mass"] = mass
    out["mass_error"] = abs(mass - problem.target_mass()) / problem.target_mass()
    J = integral("base_input", lambda: base_flux(closure, s, e, problem.params.base) * ds(BASE))
    Gamma = integral("dissipation", lambda: closure.dissipation(s.phi, s.Theta, e) * dx)
    PdU = integral("pressure_work", lambda: ufl.inner(stress(closure, s, e, problem.gdim), ufl.grad(s.u)) * dx)
    D = 0.0
    if problem.gdim == 2:
        walls = problem.params.walls
        out["wall_loss_left"] = integral("wall_loss_left", lambda: wall_fluxes(closure, s, e, walls)[0] * ds(LEFT))
        out["wall_loss_right"] = integral("wall_loss_right", lambda: wall_fluxes(closure, s, e, walls)[1] * ds(RIGHT))
        D = out["wall_loss_left"] + out["wall_loss_right"]
    out.update(base_input=J, collisional_dissipation=Gamma, pressure_work=PdU,
               viscous_heating=integral("viscous_heating", lambda: viscous_heating(closure, s, e, problem.gdim) * dx))
    out["energy_balance_residual"] = (J - D - Gamma - PdU) / J if J != 0 else None  # (no input: undefined)
    out["kinetic_energy"] = integral("kinetic_energy", lambda: 0.5 * s.phi * ufl.dot(s.u, s.u) * dx)
    out["max_speed"] = comm.allreduce(np.abs(problem.field(1).x.array).max(initial=0.0), op=MPI.MAX)

    # vertical profiles: the 1D column itself, or the centre line and both walls of the cell
    k = case.mesh.velocity_degree - 1
    if problem.gdim == 1:
        y, l = gather_nodal(problem.field(0))
        _, th = gather_nodal(problem.field(2))
        phi, Theta = problem.density(l), problem.temperature(th)
        profiles = {"centre": (y, phi, Theta)}
        column = {"y": y, "phi": phi, "Theta": Theta}
    else:
        ny = max(4 * case.mesh.cells_y, 200)
        y = H * (np.linspace(0, 1, ny + 1)) ** case.mesh.grading
        fl, fth = problem.field(0), problem.field(2)
        profiles = {}
        for name, x in (("centre", W / 2), ("left", 1e-9 * W), ("right", W * (1 - 1e-9))):
            pts = np.column_stack([np.full_like(y, x), y])
            profiles[name] = (y, problem.density(sample(fl, pts)), problem.temperature(sample(fth, pts)))
        # width-averaged column for the bulk numbers
        y_c, phi_c, th_c = profiles["centre"]
        column = {"y": y_c, "phi": phi_c, "Theta": th_c}
    out.update(_column_numbers(column, k))
    out["profiles"] = profiles
    return out


def _column_numbers(col, degree):
    y, phi, Theta = col["y"], col["phi"], col["Theta"]
    i_peak = int(np.argmax(phi))
    # bed height: 99 % of the column's mass lies below it (trapezoidal cumulative integral)
    cumulative = np.concatenate([[0.0], np.cumsum(0.5 * (phi[1:] + phi[:-1]) * np.diff(y))])
    bed = float(np.interp(0.99 * cumulative[-1], cumulative, y))
    # thermal inversion: an interior temperature minimum, where the gas is still a continuum
    valid = phi > 1e-3
    inversion = None
    if valid.sum() > 2:
        yy, tt = y[valid], Theta[valid]
        j = int(np.argmin(tt))
        if 0 < j < len(tt) - 1 and tt[j:].max() > tt[j] * (1 + 1e-3):
            inversion = float(yy[j])
    return {"phi_peak": float(phi[i_peak]), "phi_peak_height": float(y[i_peak]), "bed_height": bed,
            "Theta_base": float(Theta[0]), "Theta_min": float(Theta[valid].min()) if valid.any() else None,
            "inversion_height": inversion, "centre_of_mass": float(np.trapezoid(phi * y, y) / np.trapezoid(phi, y))}


def _with(case, block, **values):
    return case.model_copy(update={block: getattr(case, block).model_copy(update=values)})


def solve_family(case, comm, on_member=None):
    """Every (closure, delta_e) of the case's figure block (or just the case): steady solves, the
    delta_e values reached by continuation from the previous one. Returns the members' results."""
    closures = case.figure.closures or [case.physics.closure]
    deltas = case.figure.delta_e or [None]
    members = []
    for closure in closures:
        member_case = _with(case, "physics", closure=closure)
        if deltas[0] is not None:
            e_left, e_right = walls_of(deltas[0])
            member_case = _with(member_case, "walls", e_wall_left=e_left, e_wall_right=e_right)
        t0 = time.perf_counter()
        problem, stats = solve_steady(member_case, comm)
        for k, delta in enumerate(deltas):
            if k > 0:
                t0 = time.perf_counter()
                e_left, e_right = walls_of(delta)
                problem.params.walls.e_left.value = e_left
                problem.params.walls.e_right.value = e_right
                steps, its = steady_state(problem, f"{closure}, delta_e = {delta:g}", Progress(log, "vibrocell"))
                stats = {"pseudo_steps": steps, "newton_iterations": its}
            member = {"closure": closure, "delta_e": delta, "stats": stats, "wall_s": time.perf_counter() - t0,
                      "dofs": problem.dofs,
                      "walls": (float(problem.params.walls.e_left.value), float(problem.params.walls.e_right.value)),
                      **evaluate(problem)}
            omega, inversion = member["roll"].get("omega_roll"), member["diag"]["inversion_height"]
            log.info("vibrocell %s%s: %s, phi_peak = %.4g, bed height = %.4g, %s", closure,
                     "" if delta is None else f", delta_e = {delta:g}",
                     "no roll (1D column)" if omega is None else f"omega* = {omega:.4g}", member["diag"]["phi_peak"],
                     member["diag"]["bed_height"],
                     "no thermal inversion" if inversion is None else f"thermal inversion at y = {inversion:.4g}")
            if on_member is not None:
                on_member(member, problem)
            members.append(member)
    return members


BALANCE_LIMIT = 1e-4
"""Largest relative mass error, and energy-balance residual of a steady state, a run may report. At the
loosest tolerances the schema allows (steady.tol 1e-5, inner_rtol 1e-4) the 1D column gives 1.0e-5 and
5e-6; at the defaults 9e-9 and 3e-10 (docs/vibrocell.md §4.5)."""


def check_balances(problem, diag, label):
    """Raise ConservationError when the state fails its own balances: the grain mass against the case's
    (every run), and for a steady state the energy balance base input = wall losses + dissipation +
    pressure work."""
    checks = [("mass_error", diag["mass_error"], "the grain mass")]
    if problem.case.mode == "steady" and diag["energy_balance_residual"] is not None:
        checks.append(("energy_balance_residual", diag["energy_balance_residual"], "the energy balance"))
    for name, value, what in checks:
        if not abs(value) <= BALANCE_LIMIT:
            raise ConservationError(f"{label}: {what} is off by {value:.3g} ({name}; at most {BALANCE_LIMIT:g}): the "
                                    "state is not a converged solution (tighten steady.tol or steady.inner_rtol, or "
                                    "see the solver's residuals with output.log_level DEBUG)", check=name,
                                    value=float(value), limit=BALANCE_LIMIT)


def evaluate(problem):
    check_admissible(problem, f"{problem.case.physics.closure}")
    diag = diagnostics(problem)
    check_balances(problem, diag, f"{problem.case.physics.closure}")
    roll, psi = {}, None
    if problem.gdim == 2:
        from fem_granular.scenes.vibrocell.roll import roll_diagnostics, streamfunction

        psi = streamfunction(problem)
        roll = roll_diagnostics(problem, psi)
    return {"diag": diag, "roll": roll, "psi": psi}


def run(case, run_dir):
    from fem_granular.scenes.vibrocell import report

    comm = run_dir.comm
    t0 = time.perf_counter()
    if case.mode == "steady":
        members = solve_family(case, comm, on_member=lambda m, p: report.write_member_fields(case, m, p, run_dir))
        return report.write_steady(case, members, run_dir, time.perf_counter() - t0)
    problem, stats, history = solve_transient(case, comm, run_dir)
    member = {"closure": case.physics.closure, "delta_e": None, "stats": stats, "wall_s": time.perf_counter() - t0,
              "dofs": problem.dofs,
              "walls": (case.walls.e_wall_left, case.walls.e_wall_right), **evaluate(problem)}
    report.write_member_fields(case, member, problem, run_dir)
    return report.write_steady(case, [member], run_dir, time.perf_counter() - t0, history=history)


def set_initial_state(problem):
    """The transient's start, ``initial.profile``: the 1D column extruded, a uniform density or the
    isothermal atmosphere."""
    case = problem.case
    if case.initial.profile == "column":
        set_column_state(problem)
    elif case.initial.profile == "uniform":
        problem.set_uniform(initial_temperature(case))
    else:
        problem.set_atmosphere(initial_temperature(case))


def solve_transient(case, comm, run_dir):
    """Time-dependent run on the shared BDF2/BE stepper from ``initial.profile`` (or a checkpoint)."""
    problem = VibrocellProblem(case, comm=comm, petsc_options=dict(case.solver.petsc_options))
    checkpoint = Checkpointer.for_run(run_dir, case)
    if checkpoint is None or not checkpoint.resuming:  # (a resumed run's state comes from its checkpoint)
        set_initial_state(problem)
    tr = case.transient
    rows = []
    s = problem.state

    def on_step(step, t, dt, its):
        mass = problem.mass()
        thermal = problem.integral("thermal_energy", lambda: s.phi * s.Theta * problem.dx)
        rows.append({"step": step, "t": t, "dt": dt, "newton": its, "mass": mass, "Theta_mean": thermal / mass})
        reason = inadmissibility(problem)  # a packed gas is no state to march on from (nothing is clipped)
        if reason is not None:
            raise AdmissibilityError(f"transient: inadmissible state at t = {t:.6g} (step {step}): {reason}")

    control = StepControl(dt=tr.dt, dt_max=tr.dt_max, adaptive=tr.adaptive, dt_min=tr.dt * 1e-6)
    stepper = TimeStepper(problem.solver, problem.history, control, tr.scheme, t_end=tr.t_end, on_step=on_step,
                          progress=Progress(log, "vibrocell", every=max(1, tr.output_every), t_end=tr.t_end),
                          checkpoint=checkpoint,
                          field_names=FIELD_NAMES)
    if checkpoint is not None:
        checkpoint.add_part("history", lambda: rows_to_arrays(rows), lambda saved: rows.extend(rows_from_arrays(saved)))
        if checkpoint.resuming:
            checkpoint.restore()
    try:
        stepper.run()
    except Exception:  # the folder stays .partial with FAILED.txt; the steps before the failure help diagnose it
        if run_dir is not None:
            from fem_granular.scenes.vibrocell.report import write_history

            write_history(run_dir, rows)
        raise
    return problem, {"steps": stepper.step, "newton_iterations": stepper.newton_iterations,
                     "rejected_steps": stepper.rejected}, rows
