"""Time stepping shared by the scenes: backward Euler / variable-step BDF2, dt adapted from Newton
iterations (or from BDF2's local error, :class:`LocalErrorControl`) and cut back on failure;
pseudo-transient continuation to a steady state.

A scene writes its time derivative once as ``history.ddt(u)`` (= a0 u + a1 u_n + a2 u_{n-1},
with the coefficients in ``fem.Constant``), so one compiled form serves both schemes and every dt.
"""

import logging
import math
import time
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from fem_granular.errors import FemGranularError
from fem_granular.scalars import owned_of
from fem_granular.solve import stop
from fem_granular.solve.snes import SolveError

log = logging.getLogger(__name__)

SCHEMES = ("backward_euler", "bdf2")


class SteppingError(FemGranularError):
    """A time or pseudo-time march that cannot go on. ``kind`` says why, for tables and maps:
    ``dt_min`` (dt cut below its minimum by failed steps), ``stagnated`` (the stall guards below),
    ``not_steady`` (pseudo-time out of steps), ``not_finite``."""

    KINDS = ("dt_min", "stagnated", "not_steady", "not_finite")

    def __init__(self, message, kind="dt_min", pseudo_time=False):
        super().__init__(message)
        if kind not in self.KINDS:
            raise ValueError(f"unknown SteppingError kind {kind!r}; allowed: {', '.join(self.KINDS)}")
        self.kind, self.pseudo_time = kind, pseudo_time


def bdf_coefficients(scheme, dt, dt_previous=None):
    """(a0, a1, a2) with du/dt ~ a0 u^{n+1} + a1 u^n + a2 u^{n-1}; BDF2 with variable steps.

    BDF2 needs a previous step: without one (the first step) it is backward Euler.
    """
    if scheme == "backward_euler" or dt_previous is None:
        return 1.0 / dt, -1.0 / dt, 0.0
    if scheme != "bdf2":
        raise ValueError(f"unknown time scheme {scheme!r}; allowed: {', '.join(SCHEMES)}")
    w = dt / dt_previous
    return (1 + 2 * w) / ((1 + w) * dt), -(1 + w) / dt, w * w / ((1 + w) * dt)


class TimeHistory:
    """The previous states u^n, u^{n-1} of an unknown and the BDF coefficients as Constants."""

    def __init__(self, u):
        self.u = u
        V = u.function_space
        self.u_n = fem.Function(V, name=f"{u.name}_n")
        self.u_nm1 = fem.Function(V, name=f"{u.name}_nm1")
        msh = V.mesh
        self.a = [fem.Constant(msh, 0.0) for _ in range(3)]
        self.steps_kept = 0
        self._extrapolated = None
        self.u_nm2 = None  # u^{n-2}, kept only for a local error estimate (keep_third_level)
        self.store()

    def keep_third_level(self):
        """Keep u^{n-2} too: BDF2's local error estimate predicts through three levels."""
        if self.u_nm2 is None:
            self.u_nm2 = fem.Function(self.u.function_space, name=f"{self.u.name}_nm2")
            self.u_nm2.x.array[:] = self.u_nm1.x.array
        return self.u_nm2

    def extrapolated(self):
        """u* = u^n + (dt/dt_prev)(u^n - u^{n-1}), linear extrapolation to the new time level (u^n when
        there is no previous step), refreshed by :meth:`set_coefficients`: the state at which a
        linearly implicit (lagged) scheme evaluates its coefficients, second-order accurate like BDF2."""
        if self._extrapolated is None:
            self._extrapolated = fem.Function(self.u.function_space, name=f"{self.u.name}_star")
        return self._extrapolated

    def ddt(self, current=None, previous=None, before=None):
        """The discrete time derivative (of sub-expressions when given, e.g. from ufl.split)."""
        current = self.u if current is None else current
        previous = self.u_n if previous is None else previous
        before = self.u_nm1 if before is None else before
        return self.a[0] * current + self.a[1] * previous + self.a[2] * before

    def split(self):
        """ufl.split of (u, u_n, u_{n-1}) for mixed spaces."""
        return ufl.split(self.u), ufl.split(self.u_n), ufl.split(self.u_nm1)

    def set_coefficients(self, scheme, dt, dt_previous):
        use_previous = dt_previous if self.steps_kept >= 2 else None
        for const, value in zip(self.a, bdf_coefficients(scheme, dt, use_previous)):
            const.value = value
        if self._extrapolated is not None:
            self._extrapolated.x.array[:] = self.extrapolate(dt, (use_previous,) if use_previous else ())

    def extrapolate(self, dt, steps):
        """The polynomial in time through u^n and one earlier level per entry of ``steps`` (the steps back:
        (dt_prev,) linear, (dt_prev, dt_before) quadratic, () u^n itself), at t + dt: an array of w's values."""
        nodes = np.concatenate([[0.0], -np.cumsum(steps)])
        levels = (self.u_n, self.u_nm1, self.u_nm2)[:nodes.size]
        return sum(w * f.x.array for w, f in zip(lagrange_weights(nodes, dt), levels))

    def store(self):
        """After an accepted step: u^{n-2} <- u^{n-1} <- u^n <- u."""
        if self.u_nm2 is not None:
            self.u_nm2.x.array[:] = self.u_nm1.x.array
        self.u_nm1.x.array[:] = self.u_n.x.array
        self.u_n.x.array[:] = self.u.x.array
        self.steps_kept += 1

    def rewind(self):
        """After a failed step: u <- u^n."""
        self.u.x.array[:] = self.u_n.x.array
        self.u.x.scatter_forward()


@dataclass
class StepControl:
    """dt from the Newton iteration count: grow when easy, shrink when hard, cut on failure."""

    dt: float
    dt_min: float = 1e-12
    dt_max: float = math.inf
    target_iterations: int = 4
    grow: float = 1.25
    shrink: float = 0.7
    cut: float = 0.5
    adaptive: bool = True
    error: Optional["LocalErrorControl"] = None
    """With a :class:`LocalErrorControl`, dt follows BDF2's local error instead of the iteration count."""

    def next(self, dt, iterations, cap=None):
        if self.adaptive:
            if iterations < self.target_iterations:
                dt *= self.grow
            elif iterations > self.target_iterations:
                dt *= self.shrink
        dt = min(dt, self.dt_max)
        return min(dt, cap) if cap else dt


def lagrange_weights(nodes, x):
    """Weights w_i with p(x) = sum w_i y_i for the polynomial through (nodes_i, y_i)."""
    weights = []
    for i, xi in enumerate(nodes):
        w = 1.0
        for j, xj in enumerate(nodes):
            if j != i:
                w *= (x - xj) / (xi - xj)
        weights.append(w)
    return weights


def bdf2_error_factor(dt, dt_previous, dt_before):
    """C with BDF2's local error u(t + dt) - u ~ -C (u - u_pred), u_pred the quadratic through the last three levels
    (Milne's device, variable steps h1 = dt_previous, h2 = dt_before). With y''' the third derivative,
    the predictor misses by P y''' = dt (dt + h1)(dt + h1 + h2)/6 y''' and BDF2 by C_c y''' =
    dt (dt + h1)/(6 a0) y''' (a0 its leading coefficient), so the error is C_c/(P + C_c) of their
    difference: 2/11 at constant steps."""
    h1, h2 = dt_previous, dt_before
    a0 = bdf_coefficients("bdf2", dt, h1)[0]
    corrector = dt * (dt + h1) / (6.0 * a0)
    predictor = dt * (dt + h1) * (dt + h1 + h2) / 6.0
    return corrector / (predictor + corrector)


@dataclass
class LocalErrorControl:
    """dt from BDF2's local error estimate, as stiff integrators choose it (Hairer & Wanner II, §IV.8).

    A step's error is :func:`bdf2_error_factor` (u - u_pred) over ``dofs`` (owned dofs of the unknown:
    the collapse's velocity) in the max norm, over the scale ``floor`` + ``tolerance`` max|u^n|; a step
    whose scaled error exceeds 1 is redone. The next dt is dt min(grow, max(shrink, safety err^(-1/3))).
    Each step's Newton solve ends once its update is ``newton_fraction`` of that scale (or at the
    solver's residual tolerance if sooner): what the step needs is its error, not five orders of
    residual reduction. ``comm``: the norms' communicator.
    """

    dofs: np.ndarray
    tolerance: float
    floor: float
    comm: object
    newton_fraction: float = 0.2
    safety: float = 0.9
    grow: float = 2.0
    shrink: float = 0.2

    def scale(self, u):
        """floor + tolerance max|u| over the dofs (collective)."""
        return self.floor + self.tolerance * self._max(u)

    def norm(self, e, scale):
        """max|e| over the dofs / scale (collective)."""
        return self._max(e) / scale

    def _max(self, values):
        local = float(np.abs(values[self.dofs]).max()) if self.dofs.size else 0.0
        return self.comm.allreduce(local, op=MPI.MAX)

    def factor(self, err, rejected=False):
        """dt_new / dt after a step of scaled error ``err`` (at most 0.9 after a rejected one)."""
        proposed = self.safety * err ** (-1.0 / 3.0) if err > 0 else self.grow
        return min(0.9 if rejected else self.grow, max(self.shrink, proposed))


class TimeStepper:
    """March ``solver`` (whose form uses ``history.ddt``) from t0 to t_end.

    ``on_step(step, t, dt, iterations)`` runs after every accepted step (returning True ends the run
    there, e.g. once a flow has arrested); ``cfl_cap()`` (optional) returns the largest dt the
    explicit parts allow. ``checkpoint`` (a ``solve.checkpoint.Checkpointer``, optional) is told of
    every accepted step, may write a checkpoint or stop the run there, and gets a last checkpoint
    when the loop ends; :meth:`state` and :meth:`restore` are what it saves of the stepper.
    """

    def __init__(self, solver, history, control, scheme="bdf2", t0=0.0, t_end=1.0,
                 on_step: Optional[Callable] = None, cfl_cap: Optional[Callable] = None,
                 time_constant: Optional[fem.Constant] = None, progress=None, max_steps=10**7, checkpoint=None,
                 field_names=None):
        if scheme not in SCHEMES:
            raise ValueError(f"unknown time scheme {scheme!r}; allowed: {', '.join(SCHEMES)}")
        self.solver, self.history, self.control, self.scheme = solver, history, control, scheme
        self.t, self.t_end = t0, t_end
        self.on_step, self.cfl_cap, self.time_constant = on_step, cfl_cap, time_constant
        self.progress, self.max_steps = progress, max_steps
        self.step = 0
        self.dt_next = control.dt
        self.dt_previous = None
        self.dt_before = None  # the step before dt_previous (the local error estimate's third level)
        if control.error is not None:
            if scheme != "bdf2":
                raise ValueError(f"local error control is BDF2's; scheme {scheme!r} has none (allowed: bdf2)")
            history.keep_third_level()
        self.newton_iterations = 0
        self.rejected = 0
        self.finished_by = None  # "t_end", "max_steps" or "on_step" once the loop has ended
        self.checkpoint = checkpoint
        self.field_names = field_names
        self.dt_peak = 0.0  # the largest accepted dt, for the stall guard (a restarted run starts it afresh)
        self._low = None  # [attempts, wall time, t, rejected] since dt fell below TRANSIENT_COLLAPSE of dt_peak
        self._last_failure = None
        if checkpoint is not None:
            checkpoint.attach(self)

    def state(self):
        """Everything the next step depends on besides the Functions (JSON-safe)."""
        return {"t": self.t, "step": self.step, "dt_next": self.dt_next, "dt_previous": self.dt_previous,
                "dt_before": self.dt_before,
                "newton_iterations": self.newton_iterations, "rejected": self.rejected,
                "steps_kept": self.history.steps_kept, "finished_by": self.finished_by}

    def restore(self, state):
        self.t, self.step = state["t"], state["step"]
        self.dt_next, self.dt_previous = min(state["dt_next"], self.control.dt_max), state["dt_previous"]
        self.dt_before = state.get("dt_before")
        self.newton_iterations, self.rejected = state["newton_iterations"], state["rejected"]
        self.history.steps_kept = state["steps_kept"]
        self.finished_by = state["finished_by"]

    def rebind(self, solver, history, error_dofs=None):
        """Go on with ``solver`` and ``history``: the same unknowns on a new mesh, their levels already
        carried over (called from ``on_step``; the next step is solved there). The new solver takes over
        the old one's flags and adds its timings to its own; ``error_dofs``: the local error control's
        dofs on the new mesh (needed with one)."""
        for flag in ("interruptible", "rounding_level_ok", "update_test"):
            setattr(solver, flag, getattr(self.solver, flag))
        for key, value in self.solver.timings.items():
            solver.timings[key] += value
        if self.control.error is not None:
            if error_dofs is None:
                raise ValueError("rebind: the local error control needs the new mesh's error_dofs")
            self.control.error.dofs = error_dofs
            history.keep_third_level()
        self.solver, self.history = solver, history
        if self.checkpoint is not None:
            self.checkpoint.attach(self)

    def run(self):
        if self.finished_by == "on_step":
            return self.t  # restored from a run that its own stop condition ended
        interruptible, self.solver.interruptible = self.solver.interruptible, False  # a step is finished first
        rounding, self.solver.rounding_level_ok = self.solver.rounding_level_ok, True
        update_test = self.solver.update_test
        try:
            with stop.SIGNALS:
                if self.checkpoint is not None:
                    self.checkpoint.begin_segment()
                self._march()
                if self.checkpoint is not None:
                    self.checkpoint.save("end")
            return self.t
        finally:
            self.solver.interruptible = interruptible
            self.solver.rounding_level_ok = rounding
            self.solver.update_test = update_test

    def _check_progress(self, dt):
        """Stop a march whose dt has collapsed (:data:`TRANSIENT_COLLAPSE`) and stays there."""
        if not dt < TRANSIENT_COLLAPSE * self.dt_peak:
            self._low = None
            return
        now = time.perf_counter()
        if self._low is None:
            self._low = [0, now, self.t, self.rejected]
        self._low[0] += 1
        attempts, since, t_since, rejected_since = self._low
        if attempts < TRANSIENT_STALL_ATTEMPTS and not (attempts >= 20 and now - since >= TRANSIENT_STALL_SECONDS):
            return
        shares = residual_by_field(self.solver, self.history, self.field_names)
        raise SteppingError(
            f"time stepping: stagnated at t = {self.t:.6g} (step {self.step}): dt stayed below "
            f"{TRANSIENT_COLLAPSE:g} of its peak {self.dt_peak:.3g} for {attempts} attempts "
            f"({self.rejected - rejected_since} rejected, {now - since:.0f} s), t advanced {self.t - t_since:.3g} in "
            f"them; dt = {dt:.3g}; last failure: {self._last_failure or 'none'}; steady residual by field: {shares}",
            kind="stagnated")

    def _predict(self, dt):
        """The quadratic through u^{n-2}, u^{n-1}, u^n at t + dt (None before BDF2 has three levels)."""
        if self.dt_before is None or self.history.steps_kept < 2:
            return None
        return self.history.extrapolate(dt, (self.dt_previous, self.dt_before))

    def _step_error(self, dt, predicted, scale):
        """BDF2's scaled local error of the step just solved (collective)."""
        factor = bdf2_error_factor(dt, self.dt_previous, self.dt_before)
        return self.control.error.norm(factor * (self.history.u.x.array - predicted), scale)

    def _march(self):
        dt = self.dt_next
        self.finished_by = None
        error_control = self.control.error
        while self.t < self.t_end * (1 - 1e-14) and self.step < self.max_steps:
            dt = min(dt, self.t_end - self.t)
            if self.cfl_cap is not None:
                dt = min(dt, self.cfl_cap())
            if dt < self.t_end - self.t:  # (the last step, shortened to land on t_end, is no collapse)
                self._check_progress(dt)
            self.history.set_coefficients(self.scheme, dt, self.dt_previous)
            if self.time_constant is not None:
                self.time_constant.value = self.t + dt
            predicted = None
            if error_control is not None:
                scale = error_control.scale(self.history.u_n.x.array)
                self.solver.update_test = lambda dx, limit=error_control.newton_fraction * scale: \
                    error_control.norm(dx, limit)
                predicted = self._predict(dt)
                if predicted is not None:  # Newton starts from the predictor
                    self.history.u.x.array[:] = predicted
                    self.history.u.x.scatter_forward()
            try:
                iterations = self.solver.solve({"step": self.step + 1, "t": f"{self.t + dt:.6g}", "dt": f"{dt:.3g}"})
            except SolveError as error:
                self.rejected += 1
                self._last_failure = str(error)
                self.history.rewind()
                dt *= self.control.cut
                log.info("step %d at t=%.6g failed (%s): dt cut to %.3g", self.step + 1, self.t, error.short, dt)
                if dt < self.control.dt_min:
                    raise SteppingError(f"time step fell below dt_min = {self.control.dt_min:g} at t = {self.t:.6g} "
                                        f"(step {self.step + 1}); last failure: {error}") from error
                continue
            err = None
            if predicted is not None:
                err = self._step_error(dt, predicted, scale)
                if err > 1.0:
                    self.rejected += 1
                    self.history.rewind()
                    self._last_failure = f"local error {err:.3g} times its tolerance"
                    dt *= error_control.factor(err, rejected=True)
                    log.info("step %d at t=%.6g rejected: local error %.3g x tolerance; dt cut to %.3g",
                             self.step + 1, self.t, err, dt)
                    if dt < self.control.dt_min:
                        raise SteppingError(f"time step fell below dt_min = {self.control.dt_min:g} at t = "
                                            f"{self.t:.6g} (step {self.step + 1}): local error {err:.3g} x tolerance")
                    continue
            self.t += dt
            self.step += 1
            self.newton_iterations += iterations
            self.history.store()
            self.dt_before, self.dt_previous = self.dt_previous, dt
            self.dt_peak = max(self.dt_peak, dt)
            if self.progress is not None:
                self.progress(self.step, iterations, t=self.t, dt=dt)
            if self.on_step is not None and self.on_step(self.step, self.t, dt, iterations) is True:
                self.finished_by = "on_step"
                break
            if error_control is None:
                dt = self.control.next(dt, iterations)
            elif err is not None:  # (the start-up steps, without an estimate, keep their dt)
                dt = min(dt * error_control.factor(err), self.control.dt_max)
            self.dt_next = dt
            if self.checkpoint is not None:
                self.checkpoint.after_step()
            else:
                stop.check(self.solver.comm, f"time step {self.step} (t = {self.t:.6g}; no checkpoint kept)")
        else:
            self.finished_by = "max_steps" if self.step >= self.max_steps else "t_end"
        return self.t


TRANSIENT_COLLAPSE = 1e-3
"""A time-dependent march is stuck when every attempted dt has stayed below this fraction of the largest
accepted dt for :data:`TRANSIENT_STALL_ATTEMPTS` attempts, or for :data:`TRANSIENT_STALL_SECONDS` of wall
time (and at least 20 attempts). Healthy runs of the project's scenes stay above 2.7e-2 of their peak
(the collapse's arrest, the vibrocell's transients); a state heading for a singularity (a gas packing at
one point) or a Newton iteration stuck at its round-off floor takes steps millions of times smaller."""
TRANSIENT_STALL_ATTEMPTS = 200
TRANSIENT_STALL_SECONDS = 60.0


def steady_residual_norm(solver, history):
    """|F| of the steady problem at the current state: the solver's own form with the time terms off."""
    saved = [float(c.value) for c in history.a]
    for c in history.a:
        c.value = 0.0
    norm = solver.residual_norm()
    for c, value in zip(history.a, saved):
        c.value = value
    return norm


STALL_STEPS = 300
"""Pseudo-time steps (accepted or not) without a new best steady residual after which a run is stuck."""
STALL_GAIN = 0.01
"""A new best residual must be this fraction below the previous best."""
DT_COLLAPSE = 1e-6
"""A run is stuck once its pseudo-time step has fallen this far below the largest it reached (and
20 steps brought no new best): a healthy SER iteration only grows dt, except after a rejected step."""


def residual_shares(solver, history, names=None):
    """The steady residual's norm per sub-space of the unknown (after ``steady_residual_norm``, which
    leaves it in ``solver.b``), largest first: [(name, norm)]. Collective."""
    V = history.u.function_space
    values = solver.b.array_r
    parts = []
    for i in range(V.num_sub_spaces or 1):
        dofs = np.arange(values.size) if not V.num_sub_spaces else owned_of(V, V.sub(i).collapse()[1])
        local = float(np.sum(values[dofs] ** 2))
        name = names[i] if names and i < len(names) else f"sub-space {i}"
        parts.append((name, math.sqrt(solver.comm.allreduce(local))))
    return sorted(parts, key=lambda part: -part[1])


def residual_by_field(solver, history, names=None, residual_norm=None):
    """"density 1.2e-06, velocity ..." of the steady residual at the current state (``residual_norm``,
    default :func:`steady_residual_norm`, leaves it in ``solver.b``): which equation is out of balance,
    for a stall's diagnosis. Collective."""
    (residual_norm or (lambda: steady_residual_norm(solver, history)))()
    return ", ".join(f"{name} {norm:.2e}" for name, norm in residual_shares(solver, history, names))


def pseudo_transient(solver, history, dt0, tol, dt_max=1e12, max_steps=500, growth=(1.2, 4.0),
                     residual_norm=None, on_step=None, context_name="pseudo-time", inner_rtol=1e-6,
                     field_names=None):
    """Pseudo-transient continuation to a steady state (backward Euler, switched evolution relaxation).

    dt follows dt_k |R_{k-1}| / |R_k| of the steady residual, its growth per step clipped to
    ``growth``, so the iteration turns into Newton's method near the solution; a failed step
    quarters dt. Stops when the steady residual is below the absolute ``tol``. Returns
    (steps, final residual, Newton iterations).

    Each pseudo-time step needs only ``inner_rtol`` relative accuracy, or 0.1 ``tol`` absolute:
    near the steady state a tighter inner tolerance only chases round-off.

    A stuck iteration stops with :class:`SteppingError` naming where it stalled and which field
    (``field_names``, one per sub-space) holds most of the residual: no new best residual
    (:data:`STALL_GAIN`) in :data:`STALL_STEPS` steps, or dt collapsed by :data:`DT_COLLAPSE` from
    its peak with no new best in 20 steps.
    """
    residual_norm = residual_norm or (lambda: steady_residual_norm(solver, history))
    saved = solver.snes.getTolerances()
    solver.snes.setTolerances(rtol=inner_rtol, atol=0.1 * tol)
    rounding, solver.rounding_level_ok = solver.rounding_level_ok, True
    try:
        with stop.SIGNALS:
            return _pseudo_transient(solver, history, dt0, tol, dt_max, max_steps, growth, residual_norm, on_step,
                                     context_name, field_names)
    finally:
        solver.snes.setTolerances(*saved)
        solver.rounding_level_ok = rounding


def _pseudo_transient(solver, history, dt0, tol, dt_max, max_steps, growth, residual_norm, on_step, context_name,
                      field_names=None):
    r = residual_norm()
    dt, steps, iterations, rejected = dt0, 0, 0, 0
    best, best_at, dt_peak = r, 0, dt

    def stuck(why):
        shares = residual_by_field(solver, history, field_names, residual_norm)
        return SteppingError(f"{context_name}: stagnated after {steps} steps ({rejected} rejected): {why}; steady "
                             f"residual {r:.3e} (best {best:.3e} at attempt {best_at}, tolerance {tol:.1e}), dt = "
                             f"{dt:.3g} (peak {dt_peak:.3g}); residual by field: {shares}", kind="stagnated",
                             pseudo_time=True)

    def check_progress():
        attempts = steps + rejected
        if attempts - best_at >= STALL_STEPS:
            raise stuck(f"no new best residual in {STALL_STEPS} steps")
        if dt < DT_COLLAPSE * dt_peak and attempts - best_at >= 20:
            raise stuck(f"dt fell {dt_peak / dt:.1e} times below its peak")

    while not r <= tol:  # (a NaN residual is not below the tolerance either)
        if not math.isfinite(r):
            raise SteppingError(f"{context_name}: the steady residual is {r} after {steps} steps (dt = {dt:.3g}): "
                                "the state is not finite", kind="not_finite",
                                pseudo_time=True)
        if steps >= max_steps:
            raise SteppingError(f"{context_name}: steady residual {r:.3e} still above {tol:.1e} after {steps} steps "
                                f"(dt = {dt:.3g}, {iterations} Newton iterations)", kind="not_steady",
                                pseudo_time=True)
        history.set_coefficients("backward_euler", dt, None)
        try:
            iterations += solver.solve({f"{context_name} step": steps + 1, "dt": f"{dt:.3g}",
                                        "steady residual": f"{r:.3e}"})
        except SolveError as error:
            history.rewind()
            rejected += 1
            dt *= 0.25
            if dt < dt0 * 1e-6:
                raise SteppingError(f"{context_name}: dt fell below {dt0 * 1e-6:.3g} after {steps} steps; "
                                    f"last failure: {error}", pseudo_time=True) from error
            check_progress()
            continue
        history.store()
        steps += 1
        stop.check(solver.comm, f"{context_name} step {steps} (steady residual {r:.3e}; no state is kept)")
        r_new = residual_norm()
        factor = min(max(r / max(r_new, 1e-300), growth[0]), growth[1])
        dt = min(dt * factor, dt_max)
        dt_peak = max(dt_peak, dt)
        r = r_new
        if r < best * (1 - STALL_GAIN):
            best, best_at = r, steps + rejected
        if on_step is not None:
            on_step(steps, dt, r)
        if not r <= tol:
            check_progress()
    return steps, r, iterations
