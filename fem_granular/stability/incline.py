"""Incline stability map: slip ratio sigma against the plane energy source varsigma, first-order model.

Variant "continuation" is the scene's own path (laminar solve from a constant guess, then Xi_2
marched from 0 with step halving); variant "no continuation" starts Newton from the same laminar
solution at the full Xi_2 and stops at the first failure. The energy source at the plane is
varsigma (1 - sigma)^2, so sigma = 1 is the trivial column and the map breaks away from it.

A converged point has passed the scene's admissibility checks (T > 0, e >= 0, G_n < 0,
n < n_inf, raised inside ``solve_family``) and is re-checked here: the residual at the answer and
the first integral e - kappa T of the first-order model (constant when the solve is right).
"""

from mpi4py import MPI

from fem_granular.case import validate_case
from fem_granular.scenes.incline.scene import build_problems, solve_family
from fem_granular.solve.continuation import ContinuationError
from fem_granular.stability import (
    Axis,
    CheckError,
    StabilityMap,
    compute_map,
    write_outputs,
)

WITH_CONTINUATION = "continuation (laminar start, Xi_2 marched in)"
WITHOUT_CONTINUATION = "no continuation (Newton at full Xi_2 from the laminar)"
RESIDUAL_BOUND = 1e-8  # SNES stops at |F| ~ 1e-12; a converged answer far above this is not one
FIRST_INTEGRAL_BOUND = 1e-6

SIGMA = (0.05, 0.2, 0.4, 0.6, 0.8, 0.9, 1.0, 1.1, 1.3, 1.5, 1.7, 2.0)
VARSIGMA = (0.0, 0.25, 0.5, 1.0, 2.0, 5.0, 10.0)
QUICK_SIGMA = (0.05, 0.6, 0.9, 1.0, 1.3, 2.0)
QUICK_VARSIGMA = (0.0, 0.5, 2.0, 10.0)


def _raw_case(sigma, varsigma, cells, continued):
    return {"scene": "incline", "physics": {"model": "first_order", "sigma": sigma, "varsigma": varsigma},
            "mesh": {"cells": cells, "degree": 2},
            # without continuation: one step to the full Xi_2, and the first failure ends the march
            "continuation": {"steps": 1, "min_fraction": 1e-3 if continued else 0.99}}


def solve_point(sigma, varsigma, continued, problems, cells):
    """Headline scalars of one converged, checked point; raises the scene's failure otherwise."""
    case = validate_case(_raw_case(sigma, varsigma, cells, continued))
    try:
        family = solve_family(case, problems, comm=problems["mesh"].comm)
    except ContinuationError as error:
        if continued or error.__cause__ is None:
            raise
        raise error.__cause__ from None  # no march was attempted: the straight Newton's own failure
    result = family["results"][0]
    s = result["solution"].scalars
    residual = family["model"].solver.residual_norm()
    if not residual < RESIDUAL_BOUND:
        raise CheckError("residual", f"|F| = {residual:.3e} at the reported solution (bound {RESIDUAL_BOUND:g})")
    if not s["first_integral_error"] < FIRST_INTEGRAL_BOUND:
        raise CheckError("first integral", f"e - kappa T varies by {s['first_integral_error']:.3e} across the layer "
                                           f"(bound {FIRST_INTEGRAL_BOUND:g})")
    return {"u_surface": s["u_surface"], "T_min": s["T_min"], "e_min": s["e_min"], "G_n_max": s["G_n_max"],
            "porosity_surface": s["porosity_surface"], "residual": residual,
            "newton_iterations": result["newton_iterations"]}


def build_map(quick=False):
    cells = 50 if quick else 200
    problems = {}  # per communicator (a group's: MPI handles hash by neither value nor identity): the forms once

    def point(sigma, varsigma, variant, comm=MPI.COMM_WORLD):
        key = MPI.Comm.py2f(comm)
        if key not in problems:
            problems[key] = build_problems(validate_case(_raw_case(0.9, 0.5, cells, True)), comm)
        return solve_point(sigma, varsigma, variant == WITH_CONTINUATION, problems[key], cells)

    return StabilityMap(
        name="sigma_varsigma", title=f"incline, first-order (k-epsilon) model: σ × ς ({cells} P2 cells)",
        x=Axis("sigma", "σ (slip ratio at the plane)", list(QUICK_SIGMA if quick else SIGMA)),
        y=Axis("varsigma", "ς (plane energy-source factor)", list(QUICK_VARSIGMA if quick else VARSIGMA)),
        variants=[WITH_CONTINUATION, WITHOUT_CONTINUATION], point=point, metric="u_surface",
        notes="Converged points passed the admissibility checks (T > 0, e >= 0, G_n < 0, n < n_inf), "
              f"|F| < {RESIDUAL_BOUND:g} at the answer and e - kappa T constant to {FIRST_INTEGRAL_BOUND:g}. "
              "Labels: u at the surface.")


def run(out_dir, quick=False, log=print, groups=None):
    stability_map = build_map(quick)
    compute_map(stability_map, log=log, groups=groups)
    write_outputs(out_dir, "incline", [stability_map], quick=quick,
                  intro="Where the first-order incline solve converges, over the plane slip ratio and the "
                        "plane energy source, with and without the Xi_2 continuation.")
    return [stability_map]
