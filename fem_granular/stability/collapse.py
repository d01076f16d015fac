"""Collapse stability maps on a short, coarse a = 1 collapse (the first 0.5-1 sqrt(r0/g) of the slump).

1. ``delta_dt``: the shear-rate regularisation delta against a fixed time step (adaptivity and the
   CFL cap off; a failed step may be cut once, to dt/2, before the run gives up), with the
   viscosity cap eta_max effectively off (1e12) and at its default (100). Small delta without the
   cap makes the yield term's Jacobian near singular in the static zone, so Newton stalls; a large
   step moves the grains more cells than the staggered interface update allows.
2. ``mesh_grain``: the fine cell size h/r0 against the grain size d/r0, for the Jop law and the
   Barker-Gray law. The case refuses h < d/4 under the Jop law (ill posed at low I) and meshes
   coarser than min(r0/10, max(2 d, r0/20)); those refusals are failed points. Time stepping here
   is the scene's own (adaptive from Newton counts, CFL cap 0.5, dt <= 0.05).

Converged points ran to the end time (or to arrest) with every per-step admissibility check of the
scene (volume, marker clustering, interface CFL, front inside the box); a run that stops short
(``time.max_steps`` hit after step cuts) is a failed point, never a converged one. The front
position r_f/r0 at the end time shows where the answer stops depending on the parameter.
"""

import math

from mpi4py import MPI

from fem_granular.case import CaseError, validate_case
from fem_granular.scenes.collapse.scene import CollapseRun
from fem_granular.stability import (
    Axis,
    CheckError,
    StabilityMap,
    compute_map,
    root_solve_error,
    write_outputs,
)

NO_CAP = "no viscosity cap (η_max = 1e12)"
DEFAULT_CAP = "default cap (η_max = 100)"
JOP = "Jop μ(I)"
BARKER_GRAY = "Barker-Gray μ(I)"
SEED_D_STAR = 0.002 / 0.035  # the seed's d/r0
MAX_CUTS = 1  # a fixed-step run may halve its step this many times before it gives up
ADAPTIVE = {"dt": 0.01, "dt_max": 0.05, "adaptive": True, "cfl": 0.5, "dt_min": 1e-4}  # the scene's own control


def _fixed_step(t_end, dt):
    return {"dt": dt, "dt_max": dt, "adaptive": False, "cfl": 0, "dt_min": dt / 2 ** MAX_CUTS * (1 - 1e-9),
            # a run whose step was cut stays cut: bound its cost, and it then stops short (checked)
            "max_steps": 3 * math.ceil(t_end / dt)}


def _raw_case(t_end, time, delta=1e-3, eta_max=100.0, h_over_d=1.75, d_star=SEED_D_STAR, law="jop"):
    r0 = 0.035
    return {"scene": "collapse", "title": "stability map point",
            "physics": {"aspect_ratio": 1.0, "r0": r0, "d": d_star * r0, "law": law},
            "regularisation": {"delta": delta, "eta_max": eta_max},
            "mesh": {"h_over_d": h_over_d},
            "time": {"t_end": t_end, "max_steps": 400, **time},
            "diagnostics": {"fields_every": 0}}


def solve_point(raw, comm=MPI.COMM_WORLD):
    """Run one collapse; its front, height and step count at the end, or the failure it stopped with."""
    case = validate_case(raw)
    run = CollapseRun(case, comm).run()
    last = run.rows[-1]
    t_end = case.end_time()
    if run.t_stop is None and last["t"] < t_end * (1 - 1e-9):
        raise CheckError("stopped short", f"the run stopped at t = {last['t']:.4g} of t_end = {t_end:g} after "
                                          f"{run.stepper.step} steps (time.max_steps; {run.stepper.rejected} "
                                          "steps were cut and a fixed-step run does not grow back)")
    metrics = {"front": last["front"], "height": last["height"], "t": last["t"], "steps": run.stepper.step,
               "rejected_steps": run.stepper.rejected, "mass_drift": last["mass_drift"],
               "h_over_r0": case.mesh.h_over_d * case.physics.d_star,
               "newton_iterations": run.stepper.newton_iterations}
    if not all(math.isfinite(v) for v in metrics.values()):
        raise CheckError("non-finite", f"non-finite end state: {metrics}")
    return metrics


_SCENE_REASONS = (("time.cfl_limit", "interface CFL limit exceeded"), ("markers clustered", "markers clustered"),
                  ("drifted", "volume drift"), ("far wall", "front reached the wall"),
                  ("markers left the mesh", "markers lost"), ("coarser than allowed", "refused: mesh too coarse"),
                  ("finer than d/4", "refused: h < d/4 (Jop ill posed)"))


def reason_of(error):
    """The collapse's own failure classes (its AdmissibilityError and CaseError carry them in words)."""
    text = str(error)
    if "time step collapsed" in text:
        root = root_solve_error(error)
        return "dt below dt_min" + (f" (SNES {root.short})" if root else "")
    for phrase, reason in _SCENE_REASONS:
        if phrase in text:
            return reason
    return "refused by the case schema" if isinstance(error, CaseError) else None


def delta_dt_map(quick=False):
    t_end = 0.5 if quick else 1.0
    deltas = [1e-1, 1e-3, 1e-9] if quick else [1e-1, 1e-2, 1e-3, 1e-5, 1e-7, 1e-9, 1e-12]
    steps = [0.05, 0.1, 0.5] if quick else [0.05, 0.1, 0.2, 0.3, 0.5]

    def point(delta, dt, variant, comm=MPI.COMM_WORLD):
        eta_max = 1e12 if variant == NO_CAP else 100.0
        return solve_point(_raw_case(t_end, _fixed_step(t_end, dt), delta=delta, eta_max=eta_max), comm)

    return StabilityMap(
        name="delta_dt", title=f"collapse a = 1 to t = {t_end:g}: regularisation δ × fixed time step Δt "
                               f"(h = r0/10, adaptivity and CFL cap off)",
        x=Axis("delta", "δ (shear-rate regularisation) [√(g/r0)]", deltas, log=True),
        y=Axis("dt", "Δt (fixed) [√(r0/g)]", steps, log=True),
        variants=[NO_CAP, DEFAULT_CAP], point=point, metric="front",
        notes=f"Fixed step: a failed step is cut at most {MAX_CUTS} times (dt_min = dt/{2 ** MAX_CUTS}). "
              "Labels: front position r_f/r0 at the end time.")


def mesh_grain_map(quick=False):
    t_end = 0.5 if quick else 1.0
    sizes = [0.1, 0.07] if quick else [0.1, 0.07, 0.05]
    grains = [0.04, 0.2, 0.4] if quick else [0.02, SEED_D_STAR, 0.1, 0.2, 0.4]

    def point(h, d_star, variant, comm=MPI.COMM_WORLD):
        law = "jop" if variant == JOP else "barker_gray"
        return solve_point(_raw_case(t_end, ADAPTIVE, h_over_d=h / d_star, d_star=d_star, law=law), comm)

    return StabilityMap(
        name="mesh_grain", title=f"collapse a = 1 to t = {t_end:g}: fine cell size h × grain size d "
                                 f"(adaptive Δt <= {ADAPTIVE['dt_max']:g}, δ = 1e-3, η_max = 100)",
        x=Axis("h_over_r0", "h/r0 (fine cell size; the case key is mesh.h_over_d = h/d)", sizes),
        y=Axis("d_over_r0", "d/r0 (grain diameter)", [round(g, 4) for g in grains]),
        variants=[JOP, BARKER_GRAY], point=point, metric="front",
        notes="The case refuses h < d/4 under the Jop law and h > min(r0/10, max(2d, r0/20)) for both laws. "
              "Labels: front position r_f/r0 at the end time.")


def run(out_dir, quick=False, log=print, groups=None):
    maps = [delta_dt_map(quick), mesh_grain_map(quick)]
    for stability_map in maps:
        compute_map(stability_map, log=log, reason_of=reason_of, groups=groups)
    write_outputs(out_dir, "collapse", maps, quick=quick,
                  intro="Where the axisymmetric mu(I) collapse solve runs through, over its regularisation and "
                        "time step, and over its mesh and grain sizes.")
    return maps
