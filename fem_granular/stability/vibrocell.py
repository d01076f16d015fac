"""Vibrocell stability map: base velocity V* against restitution e, 1D column, with the density
unknown ln(phi) (the scene's default) or phi itself.

The calibrated column of cases/vibrocell/column_V3_gd.yaml (Garzo-Dufty, 40 grains in a cell
6.6 wide, J_in x 0.15, lid at H = 40) is solved to its steady state by the scene's own path
(``solve_steady``: isothermal atmosphere, pseudo-time) at every (V*, e). The map runs toward the
two extremes where the method breaks:

* dense (low e, low V*): the bed packs; the pseudo-time stalls with phi past the rdf cap 0.635 and
  the scene raises AdmissibilityError (``steady_state`` checks the state it stopped at);
* dilute (e -> 1, high V*): hot and tall, the gas reaches the lid, the steady residual meets the
  round-off floor of a column with Theta ~ 1e3-1e4 (stalled at dt_max); at e = e_b = 1 nothing
  dissipates the base input and no steady state exists.

A linear density unknown undershoots below zero in the thin top on the way; ``steady_state``
stops at the first pseudo-time step with phi <= 0 (AdmissibilityError), so such a point is a
failure with its reason, never a result. A converged point has passed ``check_admissible`` and
is re-checked here: the grain count and the energy balance of the steady column.
"""

import re
from pathlib import Path

from mpi4py import MPI

from fem_granular.case import load_case
from fem_granular.scenes.vibrocell.scene import check_admissible, diagnostics, solve_steady
from fem_granular.solve.stepping import SteppingError
from fem_granular.stability import Axis, CheckError, StabilityMap, compute_map, root_solve_error, write_outputs

CALIBRATION = Path(__file__).resolve().parents[2] / "cases" / "vibrocell" / "column_V3_gd.yaml"
LOG_DENSITY = "log density (unknown ln phi)"
LINEAR_DENSITY = "linear density (unknown phi)"
DENSITY_UNKNOWN = {LOG_DENSITY: "log", LINEAR_DENSITY: "linear"}

MAX_STEPS = 400  # pseudo-time steps per point: converging points need 15-50, stalls are cut off here
QUICK_MAX_STEPS = 200
MASS_BOUND = 1e-6  # relative grain-count error (the pseudo-time conserves it to ~1e-9)
ENERGY_BOUND = 1e-5  # (J_in - Gamma - P:grad u) / J_in of the steady column

V_STAR = (0.5, 1.0, 2.0, 3.0, 6.0, 10.0, 30.0, 100.0)
RESTITUTION = (0.5, 0.7, 0.8, 0.9, 0.95, 0.98, 0.99, 0.999, 0.9999, 1.0)
QUICK_V_STAR = (0.5, 3.0, 30.0)
QUICK_RESTITUTION = (0.5, 0.98, 0.9999)


class NoSteadyStateError(SteppingError):
    """Pseudo-time did not settle where the physics has no steady state to settle to."""


class ResidualFloorError(SteppingError):
    """Pseudo-time reached its largest step (plain Newton) and the residual stays above the tolerance."""


def _classified(error, case):
    """The scene's SteppingError with the diagnosis this map can add, or None."""
    if case.physics.restitution == 1 and case.base.e_base == 1:
        return NoSteadyStateError(f"{error}; with e = e_b = 1 and no side walls nothing dissipates the base input, "
                                  f"so the column heats without bound and has no steady state")
    dt = re.search(r"\(dt = ([0-9.e+-]+),", str(error))
    if "still above" in str(error) and dt and float(dt.group(1)) >= 0.999 * case.steady.dt_max:
        return ResidualFloorError(f"{error}; the step had reached dt_max (plain Newton), so the residual is at its "
                                  f"round-off floor, above steady.tol = {case.steady.tol:g} times the grain mass")
    return None


def column_case(V_star, restitution, density_unknown, cells, max_steps=MAX_STEPS):
    """The calibrated 1D column at (V*, e) with the given density unknown."""
    overrides = [f"base.V_star={V_star!r}", f"physics.restitution={restitution!r}",
                 f"numerics.density_unknown={density_unknown}", f"mesh.cells_y={cells}",
                 f"steady.max_steps={max_steps}", "cell.dimension=1", "output.xdmf=false", "output.plots=false"]
    return load_case(CALIBRATION, overrides)[0]


def solve_point(V_star, restitution, density_unknown, cells, max_steps=MAX_STEPS, comm=MPI.COMM_WORLD):
    """Headline scalars of one converged, checked steady column; raises the scene's failure otherwise."""
    case = column_case(V_star, restitution, density_unknown, cells, max_steps)
    try:
        problem, stats = solve_steady(case, comm)
    except SteppingError as error:
        diagnosed = _classified(error, case)
        if diagnosed is None:
            raise
        raise diagnosed from error
    check_admissible(problem, f"V* = {V_star:g}, e = {restitution:g}")
    d = diagnostics(problem)
    if not d["mass_error"] < MASS_BOUND:
        raise CheckError("grain count", f"int phi is off the grain count by {d['mass_error']:.3e} relative "
                                        f"(bound {MASS_BOUND:g})")
    if d["energy_balance_residual"] is not None and not abs(d["energy_balance_residual"]) < ENERGY_BOUND:
        raise CheckError("energy balance", f"(J_in - Gamma - P:grad u)/J_in = {d['energy_balance_residual']:.3e} "
                                           f"(bound {ENERGY_BOUND:g})")
    phi = d["profiles"]["centre"][1]
    return {"phi_peak": d["phi_peak"], "Theta_base": d["Theta_base"], "phi_top": float(phi[-1]),
            "bed_height": d["bed_height"], "mass_error": d["mass_error"],
            "energy_balance_residual": d["energy_balance_residual"], "pseudo_steps": stats["pseudo_steps"],
            "newton_iterations": stats["newton_iterations"]}


def reason_of(error):
    """The map's legend for the vibrocell failures (None: the framework's generic class)."""
    text = str(error)
    if isinstance(error, NoSteadyStateError):
        return "no steady state (nothing dissipates)"
    if type(error).__name__ == "AdmissibilityError":
        if "is not positive" in text:
            return "inadmissible: phi <= 0 (linear unknown)" if "phi = " in text.split("is not positive")[0] \
                else "inadmissible: Theta <= 0 (linear unknown)"
        if "no volume fraction" in text:
            return "inadmissible: phi > 1 (diverged past packing)"
        if "packing limit" in text:
            return "inadmissible: phi >= 0.635 (packed bed)"
    if isinstance(error, ResidualFloorError):
        return "pseudo-time: residual floor at dt_max"
    if isinstance(error, SteppingError) and "dt fell below" in text:
        root = root_solve_error(error)
        return "pseudo-time: dt collapsed" + (f" (SNES {root.short})" if root else "")
    return None


def build_map(quick=False):
    cells, max_steps = (80, QUICK_MAX_STEPS) if quick else (160, MAX_STEPS)

    def point(V_star, restitution, variant, comm=MPI.COMM_WORLD):
        return solve_point(V_star, restitution, DENSITY_UNKNOWN[variant], cells, max_steps, comm)

    return StabilityMap(
        name="vstar_restitution",
        title=f"vibrocell 1D column (GD, 40 grains, J_in x 0.15, H = 40, {cells} cells): V* x e, ln phi or phi",
        x=Axis("V_star", "V* (rms base velocity)", list(QUICK_V_STAR if quick else V_STAR), log=True),
        y=Axis("restitution", "e (grain-grain restitution)", list(QUICK_RESTITUTION if quick else RESTITUTION)),
        variants=[LOG_DENSITY, LINEAR_DENSITY], point=point, metric="phi_top",
        notes=f"Steady states by the scene's pseudo-time from the isothermal atmosphere, at most {max_steps} steps. "
              "Converged points passed check_admissible (phi below the rdf cap 0.635, a linear phi positive), "
              f"the grain count to {MASS_BOUND:g} and the energy balance to {ENERGY_BOUND:g}. Labels: phi at "
              "the lid. 1e-4 or less: the truncation at H = 40 is dilute; about phi_peak: the gas fills the cell "
              "and rests on the lid (at low e and V* >= 30 a dense layer pressed against it): a steady state of "
              "the closed cell, not of the open column.")


def run(out_dir, quick=False, log=print, groups=None):
    stability_map = build_map(quick)
    compute_map(stability_map, log=log, reason_of=reason_of, groups=groups)
    write_outputs(out_dir, "vibrocell", [stability_map], quick=quick,
                  intro="Where the vibrocell steady solve converges, over the base velocity and the restitution, "
                        "with the density unknown ln phi (the default) and phi itself.")
    return [stability_map]
