"""The shared time stepper: BE and BDF2 reach their orders, dt adapts, pseudo-time finds steady states."""

import numpy as np
import pytest
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI

from fem_granular.solve import NonlinearSolver
from fem_granular.solve.stepping import (LocalErrorControl, StepControl, TimeHistory, TimeStepper, bdf2_error_factor,
                                        bdf_coefficients, lagrange_weights, pseudo_transient)


def test_bdf2_coefficients_are_exact_for_quadratics():
    dt, dtp = 0.3, 0.2
    a0, a1, a2 = bdf_coefficients("bdf2", dt, dtp)
    t = np.array([-dtp, 0.0, dt])
    for f, df in ((lambda s: 1 + 0 * s, 0.0), (lambda s: s, 1.0), (lambda s: s * s, 2 * dt)):
        assert a0 * f(t[2]) + a1 * f(t[1]) + a2 * f(t[0]) == pytest.approx(df, abs=1e-12)
    assert bdf_coefficients("bdf2", dt, None) == bdf_coefficients("backward_euler", dt)


def _heat(scheme, dt, adaptive=False, max_it=None, lagged=False, error_tolerance=None):
    """u_t = u'' + u^2 - u_ex^2 + f with u_ex = exp(-t) sin(pi x) (nonlinear, so Newton does work).
    ``lagged``: u^2 taken as u* u with the history's extrapolated u*, one linear solve per step.
    ``error_tolerance``: dt from BDF2's local error (relative to max|u|, floor 1e-3 of it)."""
    msh = mesh.create_interval(MPI.COMM_WORLD, 64, [0.0, 1.0])
    V = fem.functionspace(msh, ("Lagrange", 3))
    u = fem.Function(V, name="u")
    x = ufl.SpatialCoordinate(msh)[0]
    t = fem.Constant(msh, 0.0)
    exact = ufl.exp(-t) * ufl.sin(ufl.pi * x)
    f = -exact + ufl.pi**2 * exact
    u.interpolate(lambda X: np.sin(np.pi * X[0]))
    history = TimeHistory(u)
    v = ufl.TestFunction(V)
    square = history.extrapolated() * u if lagged else u**2
    F = (history.ddt() * v + ufl.inner(ufl.grad(u), ufl.grad(v)) - (square - exact**2 + f) * v) * ufl.dx
    facets = mesh.locate_entities_boundary(msh, 0, lambda X: np.isclose(X[0], 0) | np.isclose(X[0], 1))
    bc = fem.dirichletbc(0.0, fem.locate_dofs_topological(V, 0, facets), V)
    options = {"snes_max_it": max_it} if max_it else {}
    if lagged:
        options["snes_type"] = "ksponly"
    solver = NonlinearSolver(F, u, [bc], name="heat_", petsc_options=options)
    error = None
    if error_tolerance is not None:
        owned = np.arange(V.dofmap.index_map.size_local)
        error = LocalErrorControl(owned, error_tolerance, 1e-3 * error_tolerance, MPI.COMM_WORLD)
    stepper = TimeStepper(solver, history, StepControl(dt=dt, adaptive=adaptive, dt_min=1e-6, error=error),
                          scheme, t_end=1.0, time_constant=t)
    stepper.run()
    err = fem.assemble_scalar(fem.form((u - exact) ** 2 * ufl.dx))
    return np.sqrt(MPI.COMM_WORLD.allreduce(err)), stepper


@pytest.mark.parametrize("scheme, order", [("backward_euler", 1), ("bdf2", 2)])
def test_time_order(scheme, order):
    errors = np.array([_heat(scheme, dt)[0] for dt in (0.1, 0.05, 0.025)])
    rates = np.log2(errors[:-1] / errors[1:])
    assert np.all(np.abs(rates - order) < 0.15), (errors, rates)


def test_lagged_bdf2_keeps_second_order():
    """The linearly implicit scheme (coefficients at u* = u^n + (dt/dt_prev)(u^n - u^(n-1))) is still second
    order with BDF2 (first order only on its first, backward Euler, step), at one linear solve per step."""
    runs = [_heat("bdf2", dt, lagged=True) for dt in (0.1, 0.05, 0.025)]
    errors = np.array([err for err, _ in runs])
    rates = np.log2(errors[:-1] / errors[1:])
    assert np.all(np.abs(rates - 2) < 0.2), (errors, rates)
    assert all(stepper.newton_iterations == stepper.step for _, stepper in runs)
    newton = _heat("bdf2", 0.025)[0]
    assert errors[-1] < 3 * newton  # lagging costs accuracy of the same order, not a lower order


def test_extrapolation_is_linear_in_time_and_waits_for_two_steps():
    msh = mesh.create_interval(MPI.COMM_WORLD, 4, [0.0, 1.0])
    u = fem.Function(fem.functionspace(msh, ("Lagrange", 1)))
    u.x.array[:] = 2.0
    history = TimeHistory(u)  # the initial state u^n = 2: no slope yet, u* = u^n
    star = history.extrapolated()
    history.set_coefficients("bdf2", 0.1, 0.2)
    assert np.allclose(star.x.array, 2.0)
    u.x.array[:] = 5.0
    history.store()  # u^(n-1) = 2, u^n = 5 over dt_prev = 0.2: u* at dt = 0.1 is 5 + 0.5 * 3
    history.set_coefficients("bdf2", 0.1, 0.2)
    assert np.allclose(star.x.array, 6.5)


@pytest.mark.parametrize("steps", [(0.1, 0.1, 0.1), (0.3, 0.1, 0.2), (0.05, 0.2, 0.07)])
def test_bdf2_error_estimate_is_exact_for_cubics(steps):
    """u' = 3 t^2 (u = t^3, its third derivative constant): from exact levels, -C (u - u_pred) is BDF2's
    error at any step ratios."""
    dt, h1, h2 = steps
    t = 1.0 - np.array([h1 + h2, h1, 0.0])
    a0, a1, a2 = bdf_coefficients("bdf2", dt, h1)
    u = (3 * (1.0 + dt) ** 2 - a1 * t[2] ** 3 - a2 * t[1] ** 3) / a0
    w = lagrange_weights((0.0, -h1, -h1 - h2), dt)
    predicted = w[0] * t[2] ** 3 + w[1] * t[1] ** 3 + w[2] * t[0] ** 3
    assert (1.0 + dt) ** 3 - u == pytest.approx(-bdf2_error_factor(dt, h1, h2) * (u - predicted), rel=1e-9)
    if dt == h1 == h2:
        assert bdf2_error_factor(dt, h1, h2) == pytest.approx(2 / 11)


def test_local_error_control_meets_its_tolerance_at_the_rate_of_bdf2():
    """dt from the local error: the global error falls as tol^(2/3) (local error ~ tol at order 2, steps ~
    tol^(-1/3)) and stays below the tolerance; Newton stops on its update, so it takes fewer iterations
    per step than the residual test to 1e-12."""
    runs = {tol: _heat("bdf2", 1e-3, adaptive=True, error_tolerance=tol) for tol in (1e-4, 1.5625e-6)}
    (err_coarse, coarse), (err_fine, fine) = runs[1e-4], runs[1.5625e-6]
    assert np.log(err_coarse / err_fine) / np.log(64) == pytest.approx(2 / 3, abs=0.08), (err_coarse, err_fine)
    assert fine.step > 2 * coarse.step  # (4 x beyond the start-up from dt = 1e-3, doubling a step)
    assert err_coarse < 1e-4 * np.sqrt(0.5)  # |u_ex|_L2 = sqrt(1/2) e^-t: the error per unit of u is below tol
    newton_steps = _heat("bdf2", 1e-3, adaptive=True)[1]  # iteration control, residual to 1e-12
    assert fine.newton_iterations / fine.step < newton_steps.newton_iterations / newton_steps.step


def test_dt_grows_when_newton_is_easy_and_cut_on_failure():
    err, stepper = _heat("bdf2", 0.01, adaptive=True)
    assert stepper.step < 100 and err < 1e-3
    # snes_max_it = 2 makes a large first step fail: it is cut back, then accepted
    err, stepper = _heat("backward_euler", 0.5, adaptive=True, max_it=2)
    assert stepper.rejected >= 1 and stepper.t == pytest.approx(1.0)


def test_pseudo_transient_reaches_the_steady_bratu_solution():
    msh = mesh.create_interval(MPI.COMM_WORLD, 32, [0.0, 1.0])
    V = fem.functionspace(msh, ("Lagrange", 2))
    u = fem.Function(V)
    history = TimeHistory(u)
    v = ufl.TestFunction(V)
    steady = (ufl.inner(ufl.grad(u), ufl.grad(v)) - 3.0 * ufl.exp(u) * v) * ufl.dx
    facets = mesh.locate_entities_boundary(msh, 0, lambda X: np.isclose(X[0], 0) | np.isclose(X[0], 1))
    bc = fem.dirichletbc(0.0, fem.locate_dofs_topological(V, 0, facets), V)
    solver = NonlinearSolver(history.ddt() * v * ufl.dx + steady, u, [bc], name="ptc_")
    steps, r, iterations = pseudo_transient(solver, history, dt0=0.05, tol=1e-10)
    assert r < 1e-10 and steps < 40
    umax = MPI.COMM_WORLD.allreduce(u.x.array.max(), op=MPI.MAX)
    assert umax == pytest.approx(bratu_lower_branch_max(3.0), abs=1e-5)


def bratu_lower_branch_max(lam):
    """u(1/2) = 2 ln cosh(theta/4) with theta = sqrt(2 lam) cosh(theta/4), the smaller root."""
    from scipy.optimize import brentq

    theta = brentq(lambda th: th - np.sqrt(2 * lam) * np.cosh(th / 4), 0.0, 4.7)
    return 2 * np.log(np.cosh(theta / 4))


class _StuckSolver:
    """A stand-in for NonlinearSolver whose solves succeed or fail by a pattern, with a fixed residual."""

    def __init__(self, history, fail_every=0):
        from mpi4py import MPI

        self.comm = MPI.COMM_WORLD
        self.history = history
        self.calls = 0
        self.fail_every = fail_every
        self.rounding_level_ok = False
        self.b = history.u.x.petsc_vec.duplicate()
        self.b.set(1.0)
        self.snes = type("S", (), {"getTolerances": lambda s: (1e-8, 1e-10, 1e-12, 50),
                                   "setTolerances": lambda s, *a, **k: None})()

    def solve(self, context=None):
        from fem_granular.solve.snes import SolveError

        self.calls += 1  # (the first 60 solves succeed: dt grows to its peak first)
        if self.fail_every and self.calls > 60 and self.calls % self.fail_every:
            raise SolveError("stuck_", -3, [1.0], context)
        return 1


@pytest.mark.parametrize("fail_every, why", [(0, "no new best residual in 300 steps"),
                                              (4, "dt fell .* times below its peak")])
def test_pseudo_time_that_makes_no_progress_stops_with_a_diagnosis(fail_every, why):
    """A residual stuck at a plateau (or a dt that collapses while it stays there) ends the loop with
    the stagnation diagnosis long before max_steps, naming the field that holds the residual."""
    from mpi4py import MPI

    from fem_granular.solve.stepping import STALL_STEPS, SteppingError, TimeHistory, pseudo_transient

    msh = mesh.create_unit_interval(MPI.COMM_WORLD, 4)
    u = fem.Function(fem.functionspace(msh, ("Lagrange", 1)), name="u")
    history = TimeHistory(u)
    solver = _StuckSolver(history, fail_every)
    with pytest.raises(SteppingError, match=why) as error:
        pseudo_transient(solver, history, dt0=1.0, tol=1e-12, max_steps=10 ** 6, residual_norm=lambda: 1.96e-6,
                         field_names=("phi",))
    assert "stagnated" in str(error.value) and "phi" in str(error.value)
    assert solver.calls <= STALL_STEPS + 1


def test_the_stability_maps_name_the_stagnation_class():
    """The maps read the error's kind, not its words."""
    from fem_granular.solve.stepping import SteppingError
    from fem_granular.stability import reason_class

    stalled = SteppingError("any words", kind="stagnated", pseudo_time=True)
    assert reason_class(stalled) == "pseudo-time: stagnated"
    assert reason_class(SteppingError("any words", kind="stagnated")) == "time stepping: stagnated"
    assert reason_class(SteppingError("pseudo-time: dt fell below 5e-08 after 3 steps")) == "dt below dt_min"
    with pytest.raises(ValueError, match="unknown SteppingError kind"):
        SteppingError("x", kind="tired")


def _blow_up_stepper(t_end, dt_min=1e-300):
    """u' = u^2, u(0) = 1 on the adaptive BDF2 stepper: u = 1/(1 - t) blows up at t = 1."""
    from mpi4py import MPI

    from fem_granular.solve import NonlinearSolver
    from fem_granular.solve.stepping import StepControl, TimeHistory, TimeStepper

    msh = mesh.create_unit_interval(MPI.COMM_WORLD, 2)
    u = fem.Function(fem.functionspace(msh, ("Lagrange", 1)), name="u")
    u.x.array[:] = 1.0
    history = TimeHistory(u)
    v = ufl.TestFunction(u.function_space)
    solver = NonlinearSolver((history.ddt() - u * u) * v * ufl.dx, u, name="blowup_")
    return TimeStepper(solver, history, StepControl(dt=0.01, dt_min=dt_min, dt_max=0.01), "bdf2", t_end=t_end,
                       field_names=("u",))


def test_a_march_into_a_singularity_stops_as_stagnated_not_at_dt_min():
    """A solution that blows up in finite time (as a granular gas packing at one point does) makes the
    stepper take ever smaller steps that still converge; the stall guard ends it with the diagnosis."""
    from fem_granular.solve.stepping import TRANSIENT_STALL_ATTEMPTS, SteppingError
    from fem_granular.stability import reason_class

    stepper = _blow_up_stepper(t_end=2.0)
    with pytest.raises(SteppingError, match="time stepping: stagnated at t = 0.99") as error:
        stepper.run()
    assert error.value.kind == "stagnated" and "u " in str(error.value).split("residual by field:")[1]
    assert reason_class(error.value) == "time stepping: stagnated"
    assert stepper.t < 1.0 and stepper.step + stepper.rejected < 10 * TRANSIENT_STALL_ATTEMPTS


def test_the_stall_guard_leaves_a_healthy_march_alone():
    """The same blow-up marched to t = 0.9 (u = 10): no stall, u within the time error of 1/(1 - t)."""
    stepper = _blow_up_stepper(t_end=0.9)
    stepper.run()
    assert stepper.t == pytest.approx(0.9) and stepper.finished_by == "t_end"
    assert stepper.history.u.x.array.max() == pytest.approx(10.0, rel=2e-2)
