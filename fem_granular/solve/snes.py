"""The one PETSc SNES wrapper every scene solves through.

Written on the assembly functions that dolfinx 0.9 and 0.11 share (``assemble_vector``,
``assemble_matrix``, ``apply_lifting``, ``set_bc``), so it needs no version switch.
"""

import itertools
import logging
import time
import weakref

import dolfinx.fem.petsc
import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from fem_granular.case import CaseError
from fem_granular.compat import petsc_option_used
from fem_granular.errors import FemGranularError
from fem_granular.solve import stop

log = logging.getLogger(__name__)

_REASONS = {
    getattr(PETSc.SNES.ConvergedReason, name): name
    for name in dir(PETSc.SNES.ConvergedReason)
    if name.isupper() or name.startswith(("CONVERGED", "DIVERGED"))
}
_prefix_counter = itertools.count()
_published = {}  # prefix -> option names in PETSc's database: a failed run takes them all out, even those of a
#                  solver already collected (its options outlive it there)
# PETSc events that split the linear solve, read as differences around each SNES solve (PETSc's
# default log is switched on): PCSetUp (the LU analysis and factorisation; SNES calls it outside
# KSPSolve) and KSPSolve (the triangular solves, or the Krylov iterations).
_LINEAR_EVENTS = {"factor_s": "PCSetUp", "triangular_s": "KSPSolve"}


def forget_all_options():
    """Take every solver's options out of PETSc's database. A solver built but never solved (a run that
    failed before reaching it) would otherwise leave them there, and PETSc lists them at exit as
    'options left'."""
    db = PETSc.Options()
    for prefix, keys in list(_published.items()):
        for key in keys:
            db.delValue(prefix + key)
        del _published[prefix]


def _event_times():
    return {key: PETSc.Log.Event(name).getPerfInfo()["time"] for key, name in _LINEAR_EVENTS.items()}


def default_petsc_options():
    """Newton with backtracking line search and a direct LU (MUMPS) solve per step."""
    return {
        "snes_type": "newtonls",
        "snes_linesearch_type": "bt",
        "snes_rtol": 1e-12,
        "snes_atol": 1e-12,
        "snes_stol": 1e-12,
        "snes_max_it": 50,
        "ksp_type": "preonly",
        "pc_type": "lu",
        "pc_factor_mat_solver_type": "mumps",
    }


def _petsc_message(error):
    """The last line of a PETSc error (what it could not do), or its code."""
    lines = [line.split("] ", 1)[-1].strip() for line in str(error).splitlines() if line.strip()]
    return lines[-1] if len(lines) > 1 else f"PETSc error code {getattr(error, 'ierr', '?')}"


def reason_name(reason):
    return _REASONS.get(reason, str(reason))


def check_petsc_options(petsc_options):
    """Refuse (CaseError) options that PETSc cannot take, before any run: an unknown type name, a value
    it cannot parse. They are set on a throwaway SNES (this rank only) and read as a solver would.
    Options read only later (MUMPS's, a sub-solver's) are checked at the first solve."""
    if not petsc_options:
        return
    prefix = f"fg_check{next(_prefix_counter)}_"
    db = PETSc.Options()
    merged = {**default_petsc_options(), **petsc_options}
    for key, value in merged.items():
        db[prefix + key] = value
    snes = PETSc.SNES().create(MPI.COMM_SELF)
    try:
        snes.setOptionsPrefix(prefix)
        snes.setFromOptions()
        snes.getKSP().setFromOptions()
    except PETSc.Error as error:
        raise CaseError(f"solver.petsc_options: PETSc refused them ({_petsc_message(error)}); given: "
                        + ", ".join(f"{k}={v!r}" for k, v in petsc_options.items())) from None
    finally:
        for key in merged:
            db.delValue(prefix + key)
        snes.destroy()


ROUNDING_LEVEL = 10.0
"""A residual within this factor of eps |J|_inf |x|_inf (the last Jacobian) is at its rounding level: no
iteration in floating point goes below it. Converged solves of the three scenes end at 0.02-1.2 times it;
a stalled line search leaves the residual orders of magnitude above (docs/user_guide.md §5)."""


class SolveError(FemGranularError):
    """A nonlinear solve that did not converge: the SNES reason, residual history and where it stopped."""

    def __init__(self, prefix, reason, residuals, context=None, detail="", stalled=False):
        self.prefix = prefix
        self.reason = reason
        self.stalled = stalled  # PETSc's reason was positive but the residual missed the tolerance
        self.residuals = list(residuals)
        self.context = dict(context or {})
        history = ", ".join(f"{r:.3e}" for r in self.residuals[-12:]) or "none"
        where = ", ".join(f"{k}={v}" for k, v in self.context.items()) or "first solve"
        verdict = "did not converge" if stalled else f"failed: SNES reason {reason_name(reason)} ({reason})"
        message = (
            f"nonlinear solve '{prefix}' {verdict} "
            f"after {max(len(self.residuals) - 1, 0)} Newton iterations; residual norms [{history}]; at {where}"
        )
        if detail:
            message += f"; {detail}"
        super().__init__(message)

    @property
    def short(self):
        """A few words for a log line or a map's legend: the SNES reason's name, or that it stalled."""
        return "stalled, |F| above its tolerance" if self.stalled else reason_name(self.reason)


class NonlinearSolver:
    """Newton (PETSc SNES) for F(w; v) = 0 with Dirichlet conditions ``bcs``; updates ``w`` in place.

    ``petsc_options`` are merged over :func:`default_petsc_options` and set under a prefix unique to
    this instance (``name`` plus a counter), then removed from PETSc's global options database.

    ``timings`` accumulates this rank's wall time over all solves: ``compile_s`` (form compilation
    or JIT cache load, at construction), ``residual_s`` and ``jacobian_s`` (assembly), ``ksp_s``
    (the linear solves: ``factor_s``, the LU factorisation, plus ``triangular_s``, the solves),
    ``snes_s`` (whole SNES solves), ``residual_check_s`` (:meth:`residual_norm`, outside SNES),
    and the counts ``residuals``, ``jacobians``, ``newton_iterations``, ``ksp_iterations`` and
    ``solves``.
    """

    def __init__(self, F, w, bcs=(), name="fg", petsc_options=None, J=None, jit_options=None):
        self.w = w
        self.bcs = list(bcs)
        self.comm = w.function_space.mesh.comm
        if J is None:
            J = ufl.derivative(F, w, ufl.TrialFunction(w.function_space))
        if not PETSc.Log.isActive():
            PETSc.Log.begin()
        t0 = time.perf_counter()
        self.residual_form = fem.form(F, jit_options=jit_options)
        self.jacobian_form = fem.form(J, jit_options=jit_options)
        self.timings = dict.fromkeys(("residual_s", "jacobian_s", "ksp_s", "factor_s", "triangular_s", "snes_s",
                                      "residual_check_s"), 0.0)
        counts = ("residuals", "jacobians", "newton_iterations", "ksp_iterations", "solves")
        self.timings.update(dict.fromkeys(counts, 0))
        self.timings["compile_s"] = time.perf_counter() - t0
        self.A = dolfinx.fem.petsc.create_matrix(self.jacobian_form)
        self.b = w.x.petsc_vec.duplicate()
        self.x = w.x.petsc_vec.duplicate()
        self.x_start = w.x.petsc_vec.duplicate()
        self.residuals = []
        self.iterations_total = 0
        self.interruptible = True  # a stop signal ends the solve at its next iteration (off inside time steps)
        # a step of a time or pseudo-time march also succeeds at the residual's rounding level: dt moves that
        # level by orders of magnitude (the mass term M/dt), and the march's own checks judge the result
        self.rounding_level_ok = False
        # a time step's Newton may also end on its update: update_test(dx) -> |dx| over its limit (1 or less
        # converges); set by a stepper with local error control, None: the residual test alone
        self.update_test = None
        self._update_ratio = None  # the last update over its limit, and |F_0|, of the update test's solve
        self._f0 = None
        self._testing_update = False
        self.x_previous = w.x.petsc_vec.duplicate()
        self._interrupted = None
        self.prefix = f"{name}{next(_prefix_counter)}_"
        self.options = default_petsc_options()
        self.options.update(petsc_options or {})
        self._user_options = list(petsc_options or {})  # checked once, after the first solve has read them

        snes = PETSc.SNES().create(self.comm)
        snes.setOptionsPrefix(self.prefix)
        self._publish_options()
        try:
            snes.setFromOptions()
            snes.getKSP().setFromOptions()
        except PETSc.Error as error:  # an unknown type name, a value PETSc cannot parse: a bad case value
            forget_all_options()
            raise CaseError(f"solver.petsc_options: PETSc refused them ({_petsc_message(error)}); given: "
                            + ", ".join(f"{k}={v!r}" for k, v in (petsc_options or {}).items())) from None
        # the SNES keeps its callbacks where Python's gc cannot see them: bound methods would make
        # solver -> SNES -> callback -> solver a cycle that is never freed (nor its MUMPS instance,
        # matrix and mesh communicators: a map of ~150 solves ran out of them), so call through a weakref
        this = weakref.ref(self)
        snes.setFunction(lambda snes_, x, b: this()._assemble_residual(snes_, x, b), self.b)
        snes.setJacobian(lambda snes_, x, A, P: this()._assemble_jacobian(snes_, x, A, P), self.A)
        snes.setMonitor(lambda snes_, iteration, fnorm: this()._monitor(snes_, iteration, fnorm))
        self.snes = snes

    def _publish_options(self):
        """Put this solver's options in PETSc's database. The LU factor (MUMPS) reads its own
        (mat_mumps_*) only when it is created, at the first factorisation after set-up or after a
        KSP reset, so they stay there until the next solve has run (_forget_options)."""
        db = PETSc.Options()
        for key, value in self.options.items():
            db[self.prefix + key] = value
        _published[self.prefix] = list(self.options)

    def _check_user_options(self):
        """A case's PETSc option that PETSc never read (misspelt, or for another solver type) is an error."""
        unused = [key for key in self._user_options if petsc_option_used(self.prefix + key) is False]
        self._user_options = []
        if unused:
            forget_all_options()  # the run ends: no solver's options may stay behind ("options left")
            raise CaseError(f"solver.petsc_options: PETSc never read {', '.join(unused)} (misspelt, or not an "
                            f"option of this solver: {self.options.get('snes_type')}, {self.options.get('ksp_type')}"
                            f", {self.options.get('pc_type')})")

    def _forget_options(self):
        keys = _published.pop(self.prefix, ())
        db = PETSc.Options()
        for key in keys:
            db.delValue(self.prefix + key)

    def _monitor(self, snes, iteration, fnorm):
        self.residuals.append(fnorm)
        log.debug("%s Newton %d: |F| = %.3e", self.prefix, iteration, fnorm)
        if self.interruptible and self._interrupted is None:
            self._interrupted = stop.pending(self.comm)  # collective, as the monitor is
            if self._interrupted is not None:
                snes.setTolerances(max_it=iteration)  # the convergence test then ends this solve

    def _assemble_residual(self, snes, x, b):
        t0 = time.perf_counter()
        self._residual(x, b)
        self.timings["residual_s"] += time.perf_counter() - t0
        self.timings["residuals"] += 1

    def _residual(self, x, b):
        x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        x.copy(self.w.x.petsc_vec)
        self.w.x.scatter_forward()
        with b.localForm() as b_local:
            b_local.set(0.0)
        dolfinx.fem.petsc.assemble_vector(b, self.residual_form)
        dolfinx.fem.petsc.apply_lifting(b, [self.jacobian_form], bcs=[self.bcs], x0=[x], alpha=-1.0)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        dolfinx.fem.petsc.set_bc(b, self.bcs, x, -1.0)

    def _assemble_jacobian(self, snes, x, A, P):
        t0 = time.perf_counter()
        A.zeroEntries()
        dolfinx.fem.petsc.assemble_matrix(A, self.jacobian_form, bcs=self.bcs)
        A.assemble()
        self.timings["jacobian_s"] += time.perf_counter() - t0
        self.timings["jacobians"] += 1

    def _account(self, t0, events0):
        """Add one SNES solve (converged or not) to ``timings``."""
        tm = self.timings
        tm["snes_s"] += time.perf_counter() - t0
        for key, value in _event_times().items():
            tm[key] += value - events0[key]
            tm["ksp_s"] += value - events0[key]
        tm["solves"] += 1
        tm["newton_iterations"] += self.snes.getIterationNumber()
        tm["ksp_iterations"] += self.snes.getLinearSolveIterations()

    def _drop_factorisation(self):
        """Reset the KSP after a failed linear solve. MUMPS may refuse even to free an instance whose
        factorisation failed (INFOG(1) = -3): that must not replace the SolveError, so it is only noted."""
        try:
            self.snes.getKSP().reset()
        except PETSc.Error as error:
            log.debug("%s: KSP reset failed (PETSc error %s)", self.prefix, error.ierr)
            return f"; resetting the linear solver failed too (PETSc error {error.ierr})"
        self._publish_options()  # the next factor is a new one: it must find its options again
        return ""

    def solve(self, context=None):
        """Solve from the current ``w``; returns the Newton iteration count or raises :class:`SolveError`.

        ``w`` is left unchanged when the solve fails, so a caller can retry from the last good state.
        """
        self.residuals = []
        self.w.x.petsc_vec.copy(self.x)
        self.w.x.petsc_vec.copy(self.x_start)
        t0, events0 = time.perf_counter(), _event_times()
        max_it = self.snes.getTolerances()[3]
        self._interrupted = None
        self._update_ratio = None
        by_update = self.update_test is not None and self.options.get("snes_type") != "ksponly"  # (one linear solve)
        if by_update != self._testing_update:  # PETSc's own test stays untouched unless a stepper asks for this one
            self.snes.setConvergenceTest(self._converged_by_update if by_update else "default")
            self._testing_update = by_update
        try:
            self.snes.solve(None, self.x)
        except PETSc.Error as error:
            self._forget_options()
            self._account(t0, events0)
            # e.g. MUMPS refusing a factorisation of a matrix with NaN: report it like a divergence,
            # and drop the broken factorisation, or every later solve fails at its first iteration
            reset = self._drop_factorisation()
            self.x_start.copy(self.w.x.petsc_vec)
            self.w.x.scatter_forward()
            raise SolveError(self.prefix, self.snes.getConvergedReason(), self.residuals, context,
                             detail=f"PETSc error {error.ierr} in the linear solve{reset}") from None
        if self._user_options:
            self._check_user_options()
        self._forget_options()
        self._account(t0, events0)
        if self._interrupted is not None:
            self.snes.setTolerances(max_it=max_it)
            self.x_start.copy(self.w.x.petsc_vec)
            self.w.x.scatter_forward()
            where = ", ".join(f"{k}={v}" for k, v in (context or {}).items())
            raise stop.SolveInterrupted(self._interrupted, f"nonlinear solve '{self.prefix}'"
                                        + (f" at {where}" if where else ""))
        reason = self.snes.getConvergedReason()
        iterations = self.snes.getIterationNumber()
        finite = bool(np.isfinite(self.x.norm()))
        if reason <= 0 or not finite:
            reset = self._drop_factorisation() if reason == PETSc.SNES.ConvergedReason.DIVERGED_LINEAR_SOLVE else ""
            self.x_start.copy(self.w.x.petsc_vec)
            self.w.x.scatter_forward()
            raise SolveError(self.prefix, reason, self.residuals, context,
                             detail=("" if finite else "the iterate is not finite") + reset)
        short = self._residual_short()
        if short:  # PETSc's reason is positive (a small step, a trust region, max_it), the residual is not small
            self.x_start.copy(self.w.x.petsc_vec)
            self.w.x.scatter_forward()
            raise SolveError(self.prefix, reason, self.residuals, context, detail=short, stalled=True)
        self.x.copy(self.w.x.petsc_vec)
        self.w.x.scatter_forward()
        self.iterations_total += iterations
        log.debug("%s converged (%s) in %d iterations", self.prefix, reason_name(reason), iterations)
        return iterations

    def _converged_by_update(self, snes, iteration, norms):
        """PETSc's convergence test with :attr:`update_test`: the residual's (atol, rtol |F_0|), or the last
        Newton update within its limit (CONVERGED_SNORM_RELATIVE: the step is small)."""
        fnorm = norms[2]
        rtol, atol = snes.getTolerances()[:2]
        x = snes.getSolution()
        reasons = PETSc.SNES.ConvergedReason
        if iteration == 0:
            x.copy(self.x_previous)
            self._f0 = fnorm
            return reasons.CONVERGED_FNORM_ABS if fnorm <= atol else reasons.ITERATING
        if fnorm <= max(atol, rtol * self._f0):
            return reasons.CONVERGED_FNORM_RELATIVE
        self.x_previous.aypx(-1.0, x)  # the update x_k - x_{k-1}
        self._update_ratio = self.update_test(self.x_previous.array_r)
        x.copy(self.x_previous)
        return reasons.CONVERGED_SNORM_RELATIVE if self._update_ratio <= 1.0 else reasons.ITERATING

    def _residual_short(self):
        """After a solve PETSc called converged: why its final residual misses the stated tolerance
        max(snes_atol, snes_rtol |F_0|) (in a march's step, or its rounding level, :data:`ROUNDING_LEVEL`;
        with an :attr:`update_test`, or a last update within its limit and |F| below |F_0|), or "" when it
        meets it. The one test of success, whatever the reason: a stalled line search ends as
        CONVERGED_SNORM_RELATIVE with |F| where it started."""
        rtol, atol = self.snes.getTolerances()[:2]
        if not self.residuals:  # (a norm schedule that computed none: compute it)
            self.residuals = [self._norm_at(self.x_start)]
        final = self.residuals[-1]
        if self.snes.getIterationNumber() > 0 and len(self.residuals) < 2:
            final = self._norm_at(self.x)
            self.residuals.append(final)
        tolerance = max(atol, rtol * self.residuals[0])
        if final <= tolerance:
            return ""
        if self._update_ratio is not None and self._update_ratio <= 1.0 and final <= self.residuals[0]:
            return ""  # the update test: its last update within its limit, with the residual reduced
        floor = np.finfo(float).eps * self.A.norm(PETSc.NormType.NORM_INFINITY) * \
            self.x.norm(PETSc.NormType.NORM_INFINITY)
        if self.rounding_level_ok and final <= ROUNDING_LEVEL * floor:
            return ""
        text = (f"PETSc reported {reason_name(self.snes.getConvergedReason())}, but the residual {final:.3e} is above "
                f"the tolerance {tolerance:.3e} = max(snes_atol {atol:.1e}, snes_rtol {rtol:.1e} x |F_0| "
                f"{self.residuals[0]:.3e})")
        if self.options.get("snes_type") == "ksponly":
            return text + "; with snes_type ksponly the equations are not linear in the unknowns: use newtonls"
        if final <= ROUNDING_LEVEL * floor:  # the tolerance is below what this problem's scaling allows
            return text + (f"; the residual is at its rounding level here (eps |J| |x| = {floor:.1e}): the problem's "
                           "scaling does not allow this tolerance (a parameter far out of its usual range?); if "
                           "the state is right, raise solver.petsc_options.snes_atol above it")
        return text + "; Newton stalled (a line search that cannot descend, or a near-singular Jacobian)"

    def _norm_at(self, x):
        """|F(x)| with Dirichlet rows as in the solve (leaves ``w`` at x; the caller sets it after)."""
        self._residual(x, self.b)
        return self.b.norm()

    def linearise(self):
        """Assemble F and its Jacobian at the current ``w`` into ``self.b`` and ``self.A`` (Dirichlet rows
        as in a Newton step) and return (A, b), for studies of the linear solve outside SNES."""
        x = self.w.x.petsc_vec.copy()
        try:
            self._residual(x, self.b)
            self._assemble_jacobian(None, x, self.A, self.A)
        finally:
            x.destroy()
        return self.A, self.b

    def residual_norm(self):
        """|F(w)| at the current ``w`` (Dirichlet rows as in the solve), without solving."""
        t0 = time.perf_counter()
        self.w.x.petsc_vec.copy(self.x)
        self._residual(self.x, self.b)
        self.timings["residual_check_s"] += time.perf_counter() - t0
        return self.b.norm()

    def destroy(self):
        self._forget_options()
        for obj in (self.snes, self.A, self.b, self.x, self.x_start, self.x_previous):
            obj.destroy()
