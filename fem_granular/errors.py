"""The project's errors, in one hierarchy, and what each means to a caller.

    CaseError (fem_granular.case)   a bad case file or override: nothing was run or written (exit 2)
    FemGranularError                a run that cannot give a valid result (exit 3); subclasses:
        SolveError (solve.snes)           a nonlinear solve that did not converge (SNES reason, residuals)
        SteppingError (solve.stepping)    a time or pseudo-time march that cannot go on (``kind``)
        ContinuationError (solve.continuation)  a parameter continuation that stalled
        AdmissibilityError                a state outside the model's admissible set
        ConservationError                 a result that fails the run's own conservation checks
        NonFiniteResult (output.run_dir)  a result with a NaN or an infinity in it

Stop signals and checkpoint limits (exit 4) are not errors of the run and live in ``solve.stop`` and
``solve.checkpoint``.
"""


class FemGranularError(RuntimeError):
    """A run that cannot give a valid result: the command line exits 3 and keeps the folder .partial."""


class AdmissibilityError(FemGranularError):
    """A computed state outside the model's admissible set (nothing is clipped).

    When the raiser knows them: ``quantity`` (the field's name, e.g. "T"), its ``value``, ``where``
    it was found (e.g. "y = 0.3") and the ``bound`` it violates as the admissible side (e.g. "> 0")."""

    def __init__(self, message, quantity=None, value=None, where=None, bound=None):
        super().__init__(message)
        self.quantity, self.value, self.where, self.bound = quantity, value, where, bound


class ConservationError(FemGranularError):
    """A result whose own balance checks fail (mass, energy): not a converged solution, whatever the
    solver reported. ``check`` names the balance, ``value`` and ``limit`` its measure and bound."""

    def __init__(self, message, check=None, value=None, limit=None):
        super().__init__(message)
        self.check, self.value, self.limit = check, value, limit
