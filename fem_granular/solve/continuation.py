"""Parameter continuation: march a parameter from an easy value to its target, halving on failure."""

import logging
import math

from fem_granular.errors import FemGranularError
from fem_granular.solve.snes import SolveError

log = logging.getLogger(__name__)


class ContinuationError(FemGranularError):
    """Continuation could not reach its target: the step fell below the smallest allowed."""


def march(solve, set_value, start, target, steps=1, min_fraction=1e-3, save=None, restore=None, name="parameter"):
    """Solve at values from ``start`` to ``target``; returns [(value, newton_iterations), ...].

    ``solve(context)`` raises :class:`SolveError` on failure; ``set_value(v)`` sets the parameter;
    ``save()``/``restore(state)`` keep the last converged state (the solver already restores its
    unknowns on failure; these cover anything else a scene carries). The first step is
    (target - start) / steps; a failed step is halved, a good one doubles back up to the first
    step; below ``min_fraction`` of the whole range it raises :class:`ContinuationError`.
    """
    if not (math.isfinite(start) and math.isfinite(target)):
        raise ValueError(f"continuation in {name}: from {start} to {target}: both ends must be finite")
    span = target - start
    full_step = span / max(steps, 1)
    step = full_step
    value = start
    history = []
    last_error = None
    if span == 0:
        set_value(target)
        return [(target, solve({name: target}))]
    while True:
        trial = target if abs(target - value) <= abs(step) * (1 + 1e-12) else value + step
        set_value(trial)
        state = save() if save else None
        try:
            iterations = solve({name: trial, "last converged": value if history else None})
        except SolveError as error:
            last_error = error
            if restore:
                restore(state)
            step *= 0.5
            log.info("continuation in %s: step to %.6g failed (%s), halving to %.3g", name, trial, error.short, step)
            if abs(step) < min_fraction * abs(span):
                set_value(value)
                raise ContinuationError(
                    f"continuation in {name} from {start} to {target} stalled at {name}={value} "
                    f"(step {abs(step):.3g} below {min_fraction:g} of the range); last failure: {last_error}"
                ) from last_error
            continue
        history.append((trial, iterations))
        value = trial
        if value == target:
            return history
        if abs(2 * step) <= abs(full_step) * (1 + 1e-12):
            step *= 2
