"""The collapse case schema: every key with its meaning, unit and symbol (docs/collapse.md §2, §5).

Dimensionless units (docs/collapse.md §1.2): length r0, velocity sqrt(g r0), time sqrt(r0/g), pressure
rho_b g r0 (rho_b = phi rho_s), viscosity rho_b sqrt(g r0^3).
"""

import math
from typing import ClassVar, Literal

from pydantic import model_validator

from fem_granular.case.blocks import RESULT_NEUTRAL, CheckpointBlock, OutputBlock, SolverBlock, Strict, key
from fem_granular.scenes.collapse.rheology import LAWS


def lube_runout(a, geometry="axisymmetric"):
    """(r_inf - r0)/r0 of Lube et al. 2004 (axisymmetric: 1.24 a, a <= 1.66; 1.6 a^1/2) or 2005 (planar)."""
    if geometry == "planar":
        return 1.2 * a if a <= 2.3 else 1.9 * a ** (2.0 / 3.0)
    return 1.24 * a if a <= 1.6 ** 2 / 1.24 ** 2 else 1.6 * math.sqrt(a)


def lube_stop_time(a):
    """t_inf / sqrt(r0/g) = 3 sqrt(h0/g), the time the front stops (Lube et al. 2004, as remembered [M])."""
    return 3.0 * math.sqrt(a)


def default_t_end(a):
    """The end time when the case gives none: twice (t_inf + 1), so the run arrests well before it."""
    return 2.0 * (lube_stop_time(a) + 1.0)


class Physics(Strict):
    """The column and the grains (defaults: the seed's DEM, Lacaze & Kerswell 2009)."""

    geometry: Literal["axisymmetric", "planar"] = key(
        "axisymmetric", "axisymmetric (r,z) cylinder, or planar (x,z) half-column of a 2D collapse (Lagree 2011)")
    aspect_ratio: float = key(1.0, "initial aspect ratio of the column, h0/r0", "1", "a", gt=0, le=30)
    r0: float = key(0.035, "initial column radius (half-width in planar mode)", "m", "r_0", gt=0)
    d: float = key(0.002, "grain diameter", "m", "d", gt=0)
    rho_s: float = key(2500.0, "grain (solid) density, recorded with the case: no result depends on it "
                         "(in r0, sqrt(g r0) and rho_b g r0, I = |gamma_dot| d* / sqrt(phi p))", "kg m^-3", "ρ_s", gt=0)
    phi: float = key(0.6, "solid volume fraction, rho_b = phi rho_s", "1", "φ", gt=0, lt=1)
    g: float = key(9.81, "gravitational acceleration, recorded with the case: the results are in units of r0 and "
                   "sqrt(r0/g)", "m s^-2", "g", gt=0)
    mu_s: float = key(0.4, "static friction coefficient mu(I = 0)", "1", "μ_s", gt=0)
    mu_2: float = key(0.7, "limiting friction coefficient mu(I -> inf) (mu_a in the seed)", "1", "μ_2", gt=0)
    I_0: float = key(0.3, "inertial number at which mu = (mu_s + mu_2)/2", "1", "I_0", gt=0)
    law: Literal[tuple(LAWS)] = key("jop", "friction law: " + ", or ".join(law.SUMMARY for law in LAWS.values()))
    alpha: float = key(1.9, "Barker-Gray low-I exponent constant", "1", "α", gt=0)
    mu_inf: float = key(0.0, "Barker-Gray high-I slope (0 = Jop's law above I_1N)", "1", "μ_∞", ge=0)
    stop_length: float = key(0.0, "Pouliquen's h_stop length L: a layer H thick holds the static friction "
                             "mu_s + (mu_2 - mu_s)/(1 + H/L), H the local grain thickness (0: off, the local law)",
                             "d", "L/d", ge=0, le=20)

    @model_validator(mode="after")
    def _ordering(self):
        if self.mu_2 <= self.mu_s:
            raise ValueError(f"mu_2 = {self.mu_2} must exceed mu_s = {self.mu_s} (mu(I) must increase with I)")
        if self.d >= self.r0:
            raise ValueError(f"d = {self.d} m must be smaller than r0 = {self.r0} m")
        if self.stop_length > 0 and not LAWS[self.law].HOLDS_STOP_LENGTH:
            holding = " or ".join(name for name, law in LAWS.items() if law.HOLDS_STOP_LENGTH)
            raise ValueError(f"stop_length = {self.stop_length} needs law: {holding} (the {self.law} low-I branch is "
                             f"built on a constant mu_s); allowed: stop_length = 0 with {self.law}")
        return self

    @property
    def d_star(self):
        return self.d / self.r0


class Regularisation(Strict):
    """docs/collapse.md §3.4: R1 shear-rate regularisation, pressure floor, smooth cap and floor of the viscosity."""

    delta: float = key(1e-3, "shear-rate regularisation, |gamma_dot| -> sqrt(|gamma_dot|^2 + delta^2)",
                       "sqrt(g/r0)", "δ", gt=0, le=1)
    p_min: float = key(1e-3, "pressure floor scale, p_+ = (p + sqrt(p^2 + p_min^2))/2", "rho_b g r0", "p_min",
                       gt=0, le=0.1)
    eta_max: float = key(100.0, "viscosity cap (Lagree 2011's code value), smooth harmonic", "rho_b sqrt(g r0^3)",
                         "η_max", gt=0)
    cap_exponent: float = key(1.0, "exponent n of the smooth cap (eta^-n + eta_max^-n)^(-1/n)", "1", "n", ge=1, le=8)
    floor_exponent: float = key(1.0, "exponent m of the floor (eta^m + eta_min^m)^(1/m): 1 adds eta_min to mu(I) "
                                "(default: it keeps films thinner than a grain from spreading); 16 is Lagree's "
                                "max(eta, eta_min) to 4 % (docs/collapse_study.md, study 21)", "1", "m",
                                ge=1, le=32)
    floor: Literal["lagree", "bagnold"] = key(
        "lagree", "form of the viscosity floor: lagree, the constant eta_min (Lagree 2011); bagnold, the collisional "
        "eta_min |gamma_dot| sqrt(d/g) = rho d^2 |gamma_dot| (equal at the grain rate sqrt(g/d), zero at rest)")
    eta_min_scale: float = key(1.0, "viscosity floor in units of Lagree's rho d sqrt(g d) = d*^1.5 (0: none)",
                               "1", "η_min/(ρ d √(g d))", ge=0, le=10)

    @model_validator(mode="after")
    def _floor_in_range(self):
        if self.floor_exponent * math.log10(self.eta_max) > 300:
            raise ValueError(f"eta_max = {self.eta_max:g} with floor_exponent = {self.floor_exponent:g}: eta_max^m "
                             f"overflows; allowed eta_max <= 10^(300/m) = {10 ** (300 / self.floor_exponent):.3g}")
        return self


class TwoPhase(Strict):
    """The light phase filling the box around the grains (Lagree 2011's VOF values)."""

    rho_air: float = key(1e-3, "density of the light phase over rho_b", "1", "ρ_a", gt=0, lt=0.1)
    eta_air: float = key(1e-4, "viscosity of the light phase", "rho_b sqrt(g r0^3)", "η_a", gt=0, lt=1)


class Base(Strict):
    """The bed z = 0."""

    condition: Literal["no_slip", "coulomb"] = key(
        "no_slip", "no_slip (a rough glued monolayer, as in the DEM) or coulomb wall friction")
    mu_w: float = key(0.4, "Coulomb wall friction coefficient, tau_t = -mu_w p_+ u_t/sqrt(u_t^2 + eps^2)", "1",
                      "μ_w", ge=0)
    epsilon: float = key(3e-3, "Coulomb regularisation speed", "sqrt(g r0)", "ε", gt=0)


class Interface(Strict):
    """How the grains are told from the light phase: psi = 1 in the grains, 0 outside.

    ``markers``: Lagrangian material markers mapped to psi (sharp to a cell, volume exact);
    ``levelset``: a conservative level set (Olsson & Kreiss 2005), re-sharpened as it moves.
    """

    method: Literal["markers", "levelset"] = key("markers", "interface method (docs/collapse_study.md)")
    markers_per_cell: int = key(3, "markers per fine cell size in each direction at seeding", "1", ge=1, le=8)
    overfill_sweeps: int = key(4, "markers: relaxation sweeps per step that move markers of overfull cells "
                               "(psi > 1) down the excess gradient; 0 turns it off", "1", ge=0, le=50)
    overfill_tolerance: float = key(0.2, "markers: psi - 1 allowed before relaxing (above the seeding's "
                                    "nodal noise of about 0.13)", "1", ge=0, le=1)

    width: float = key(0.75, "interface width parameter over the local cell size, eps = width h", "1", "ε/h",
                       gt=0.1, le=4)
    reinit_distance: float = key(0.5, "re-sharpen after the interface has moved this many cells (sum max|u| dt/h)",
                                 "1", gt=0, le=10)
    reinit_dtau: float = key(0.25, "pseudo-time step of one re-sharpening step over the cell size", "1", "Δτ/h",
                             gt=0, le=2)
    supg: bool = key(True, "SUPG stabilisation of the advection step")


class Mesh(Strict):
    """gmsh triangles: fine (h) around the column and along the bed, coarser in the light phase."""

    file: str = key("", "a gmsh .msh of the box [0, W] x [0, Z] (W, Z: mesh.width, mesh.height or their defaults) "
                    "with the 1D physical groups axis, bed, wall and top, instead of the built-in mesh (empty); "
                    "`python meshes/collapse_domain.py CASE` writes the built-in one to start from. h_over_d "
                    "and the factors below still set the sizes the interface and diagnostics assume")
    h_over_d: float = key(1.0, "fine cell size over the grain diameter", "1", "h/d", gt=0)
    coarse_factor: float = key(3.0, "cell size in the light phase over the fine size", "1", ge=1, le=8)
    column_factor: float = key(1.0, "cell size in the column above the bed band over the fine size (a tall "
                               "column falls nearly as a block there; 1: fine everywhere in it)", "1", ge=1, le=8)
    far_factor: float = key(0.0, "cell size in the light phase far from the grains' reach (the column and the band), "
                            "over the fine size; it grows to it from the coarse size over far_distance "
                            "(0: the coarse size everywhere)", "1", ge=0, le=32)
    far_distance: float = key(1.0, "distance from the grains' reach over which the light phase coarsens to "
                              "far_factor", "r0", gt=0)
    width: float = key(0.0, "box width; 0 = 1 + width_factor x (Lube's runout) + 0.3", "r0", "R", ge=0)
    width_factor: float = key(1.6, "box width over Lube's runout when width is 0 (1.6: the gate's upper bound)",
                              "1", gt=0, le=4)
    height: float = key(0.0, "box height; 0 = 1.1 a + 0.3", "r0", "Z", ge=0)
    band: float = key(0.0, "height of the fine band along the bed; 0 = min(a, 1) + 0.1", "r0", ge=0)
    follow_grains: bool = key(False, "re-make the mesh around the grains as they move: fine only where they are and "
                              "where they are going, (u, p) interpolated onto each new mesh (docs/collapse.md §4.4); "
                              "false: the built-in mesh for the whole run")
    follow_margin: float = key(4.0, "follow_grains: fine cells between the grains and the edge of the fine zone",
                               "1", ge=2, le=40)
    follow_every: int = key(40, "follow_grains: steps between checks whether the grains have left enough fine cells "
                            "for a coarser mesh; also the look-ahead ahead of the front", "1", ge=1, le=10000)
    degree: Literal[2] = key(2, "velocity degree (Taylor-Hood P2/P1)")
    quadrature_degree: int = key(6, "quadrature degree of the (u, p) forms and diagnostics", "1", ge=2, le=10)


class Time(Strict):
    """BDF2 on the shared stepper: dt from the Newton iteration count or the local error, capped by the advective
    CFL number."""

    scheme: Literal["backward_euler", "bdf2"] = key("bdf2", "time scheme of the momentum equation")
    t_end: float = key(0.0, "final time; 0 = 2 x (3 sqrt(a) + 1) (twice Lube's t_inf), the run stops earlier "
                       "at arrest", "sqrt(r0/g)", "t_end", ge=0)
    dt: float = key(1e-3, "first time step", "sqrt(r0/g)", "Δt_0", gt=0)
    dt_max: float = key(2e-2, "largest time step; 2e-2 is within 0.4 % on the runout of 1e-2 (Lagree's explicit "
                        "Basilisk cap), docs/collapse_study.md", "sqrt(r0/g)", "Δt_max", gt=0)
    dt_min: float = key(1e-6, "the run fails when a cut step falls below this", "sqrt(r0/g)", gt=0)
    cfl: float = key(0.5, "advective CFL number, dt <= cfl h_min/max|u| (0: no cap)", "1", "C", ge=0)
    cfl_limit: float = key(2.0, "the run fails when a step moves the grains more than this many cells "
                           "(max|u| dt/h_min): the staggered interface update is then unresolved", "1", gt=0)
    linearisation: Literal["newton", "lagged"] = key(
        "newton", "newton: each step's nonlinear equations solved by Newton; lagged: the viscosity, convecting "
        "velocity and bed friction taken at the extrapolated state u* = u^n + (dt/dt_prev)(u^n - u^(n-1)), so "
        "each step is one linear solve (Basilisk's approach; dt then grows to dt_max or the CFL cap)")
    control: Literal["iterations", "error"] = key(
        "iterations", "how dt adapts: iterations, from the Newton iteration count (time.target_iterations), each "
        "step solved to solver.petsc_options' residual tolerance; error, from BDF2's local error estimate "
        "(time.error_tolerance), each step's Newton ending once its update is time.newton_fraction of it")
    adaptive: bool = key(True, "adapt dt (off: dt stays time.dt, the CFL cap aside)")
    target_iterations: int = key(5, "control iterations: Newton iterations per step at which dt neither grows "
                                 "nor shrinks", "1", ge=2, le=20)
    error_tolerance: float = key(1e-2, "control error: the local error allowed per step, relative to the largest "
                                 "speed max|u|", "1", gt=0, le=0.5)
    error_floor: float = key(1e-3, "control error: the local error allowed per step however slow the flow "
                             "(an absolute speed)", "sqrt(g r0)", gt=0, le=0.1)
    newton_fraction: float = key(0.2, "control error: a step's Newton ends when its update is this fraction of "
                                 "the allowed error (or at the residual tolerance)", "1", gt=0, le=1)
    arrest_energy: float = key(1e-4, "arrest when the granular kinetic energy falls below this fraction of E_p(0)",
                               "1", "E_k/E_p(0)", gt=0)
    arrest_after: float = key(0.5, "do not test for arrest before this time", "sqrt(r0/g)", ge=0)
    max_steps: int = key(100000, "hard limit on the number of time steps", "1", ge=1)

    @model_validator(mode="after")
    def _error_control_is_bdf2s(self):
        if self.control == "error" and self.scheme != "bdf2":
            raise ValueError(f"control = error estimates BDF2's local error; scheme = {self.scheme} has none "
                             "(allowed: scheme bdf2, or control iterations)")
        return self


class Diagnostics(Strict):
    """How the front, the height and the static zone are read from psi and u."""

    front_thickness: float = key(1.0, "the front is where the grain thickness int H(psi - 1/2) dz falls below "
                                 "this many grain diameters", "d", gt=0, le=10)
    mass_bound: float = key(0.005, "the run fails when |M_g(t)/M_g(0) - 1| exceeds this", "1", gt=0, le=0.5)
    far_bound: float = key(0.01, "mesh.far_factor: the run fails when this fraction of the granular volume is in "
                           "cells coarser than the light phase's coarse size (grains beyond the reach the mesh "
                           "assumed)", "1", gt=0, le=0.5)
    clamp_bound: float = key(0.02, "markers: the run fails when this fraction of the granular volume sits above "
                             "psi = 1 (clustered markers, clamped out of the momentum equation)", "1", gt=0, le=0.5)
    fields_every: float = key(0.25, "time between XDMF frames (0: first and last only)", "sqrt(r0/g)", ge=0)


class Case(Strict):
    """A collapse case: a granular column released on a rough horizontal bed (Lacaze & Kerswell 2009)."""

    scene: Literal["collapse"] = key("collapse", "the scene")
    title: str = key("", "free text shown in plots and summary")
    model: Literal["navier_stokes", "depth_averaged"] = key(
        "navier_stokes", "navier_stokes: the 2D (r,z) two-phase mu(I) flow; depth_averaged: the 1D radial "
        "Savage-Hutter model with the same mu(I) (seconds; known to hold for a <= 1)")
    depth_averaged_cells: int = key(200, "cells per r0 of the depth-averaged model (also the 2D run's "
                                    "cross-check)", "1/r0", ge=10, le=5000)
    physics: Physics = Physics()
    regularisation: Regularisation = Regularisation()
    two_phase: TwoPhase = TwoPhase()
    base: Base = Base()
    interface: Interface = Interface()
    mesh: Mesh = Mesh()
    time: Time = Time()
    diagnostics: Diagnostics = Diagnostics()
    solver: SolverBlock = SolverBlock()
    output: OutputBlock = OutputBlock()
    checkpoint: CheckpointBlock = CheckpointBlock()

    # what a restart (run --restart) may change; any other difference from the checkpoint's case is refused
    restart_may_change: ClassVar[tuple] = (*RESULT_NEUTRAL, "time.t_end", "time.max_steps")

    @model_validator(mode="after")
    def _resolution(self):
        ph, m = self.physics, self.mesh
        h = m.h_over_d * ph.d_star  # fine cell size in r0
        coarsest = min(0.1, max(2.0 * ph.d_star, 0.05))
        if h > coarsest + 1e-12:
            raise ValueError(
                f"mesh.h_over_d = {m.h_over_d} gives h = {h:.4g} r0: coarser than allowed, h <= min(r0/10, "
                f"max(2 d, r0/20)) = {coarsest:.4g} r0 (a front a few grains thick needs cells of about d; "
                "small grains need 20 cells per radius)")
        if not LAWS[ph.law].WELL_POSED_AT_LOW_I and m.h_over_d < 0.25:
            posed = " or ".join(name for name, law in LAWS.items() if law.WELL_POSED_AT_LOW_I)
            raise ValueError(
                f"mesh.h_over_d = {m.h_over_d}: finer than d/4 under the {ph.law} law, which is ill posed at low I "
                f"(Barker et al. 2015): results would depend on the grid without converging; use law: {posed}")
        if m.follow_grains and (m.file or self.interface.method != "markers"):
            what = f"mesh.file = {m.file}" if m.file else f"interface.method = {self.interface.method}"
            raise ValueError(f"mesh.follow_grains needs the built-in mesh and interface.method: markers (the markers "
                             f"carry the grains to each new mesh), not {what}")
        if self.time.dt_max < self.time.dt:
            raise ValueError(f"time.dt_max = {self.time.dt_max} must be >= time.dt = {self.time.dt}")
        if self.time.dt_min > self.time.dt:
            raise ValueError(f"time.dt_min = {self.time.dt_min} must be <= time.dt = {self.time.dt} (and so <= "
                             f"time.dt_max = {self.time.dt_max})")
        return self

    def depth_averaged_lacks(self):
        """What of this case the depth-averaged model does not hold ('' when it holds all of it): its basal
        friction is mu(I) (either law) of a Bagnold profile on a no-slip bed, with no h_stop."""
        lacks = []
        if self.physics.stop_length > 0:
            lacks.append(f"physics.stop_length = {self.physics.stop_length:g} (Pouliquen's h_stop; allowed: 0)")
        if self.base.condition != "no_slip":
            lacks.append(f"base.condition = {self.base.condition} (allowed: no_slip)")
        return "; ".join(lacks)

    @model_validator(mode="after")
    def _depth_averaged_physics(self):
        if self.model == "depth_averaged" and self.depth_averaged_lacks():
            raise ValueError(f"model = depth_averaged does not hold {self.depth_averaged_lacks()}: run it with "
                             "model: navier_stokes, or drop those keys")
        return self

    def box(self):
        """(width, height, band) of the domain in r0."""
        a = self.physics.aspect_ratio
        width = self.mesh.width or 1.0 + self.mesh.width_factor * lube_runout(a, self.physics.geometry) + 0.3
        height = self.mesh.height or 1.1 * a + 0.3
        band = self.mesh.band or min(a, 1.0) + 0.1
        return width, height, min(band, height)

    def mesh_file(self):
        """(path, boundaries, box, scene) of ``mesh.file`` for mesh_files.check_file, or None (built-in mesh)."""
        from fem_granular.scenes.collapse.mesh import BOUNDARIES

        if not self.mesh.file or self.model == "depth_averaged":
            return None
        width, height, _ = self.box()
        return self.mesh.file, BOUNDARIES, (width, height), "collapse"

    def end_time(self):
        """Where the time loop ends (a restart may not start after it)."""
        return self.time.t_end or default_t_end(self.physics.aspect_ratio)
