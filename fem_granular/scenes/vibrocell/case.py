"""The vibrocell case schema: a granular gas in a vibrated cell, in the seed's units.

Units: length d (grain diameter), velocity sqrt(g d), time sqrt(d/g), granular temperature
Theta / (g d) (per unit mass), solid density rho_p = 1 (so the bulk density is phi).
"""

import math
from typing import Annotated, ClassVar, Literal, Union

from pydantic import Field, model_validator

from fem_granular.case.blocks import RESULT_NEUTRAL, CheckpointBlock, OutputBlock, SolverBlock, Strict, key
from fem_granular.scenes.vibrocell.closures import CLOSURES

ClosureName = Literal[tuple(CLOSURES)]
"""The closures of the ``closures.CLOSURES`` registry, by name."""


class Physics(Strict):
    """Grain-grain collisions and gravity."""

    closure: ClosureName = key(
        "garzo_dufty", "constitutive closure: " + "; ".join(f"{name}, {c.summary}" for name, c in CLOSURES.items()))
    restitution: float = key(0.98, "grain-grain coefficient of restitution", "1", "e", gt=0, le=1)
    gravity: float = key(1.0, "gravity in units of g (0 for the homogeneous cooling test)", "g", ge=0)


class Cell(Strict):
    """The cell: width x height, one grain thick; or the 1D column."""

    dimension: Literal["auto", 1, 2] = key(
        "auto", "1: a 1D column (the exact solution when both side walls are elastic); 2: the 2D cell; "
        "auto: 1 when e_wall_left = e_wall_right = 1, else 2")
    width: float = key(6.6, "cell width (seed Figure 1)", "d", "W", gt=0)
    height: float = key(40.0, "truncated height; the top is a zero-flux lid (choose it where phi ~ 1e-4)", "d",
                        "H", gt=0)
    n_grains: float = key(256.0, "grains in the cell (sets the mass: integral of phi = N pi/6 per unit depth)", "1",
                          "N", gt=0)


class Base(Strict):
    """The vibrating base, y = 0."""

    type: Literal["vibrating", "seed_literal", "thermal", "adiabatic"] = key(
        "vibrating", "vibrating: kinetic-theory flux J_in of a base with rms velocity V* (docs/vibrocell.md §3.7); "
        "seed_literal: the seed's Eq. 11 (no V*, zero input at e_base = 1); thermal: Theta(0) = Theta_base; "
        "adiabatic: no flux")
    V_star: float = key(3.0, "rms base velocity", "sqrt(g d)", "V*", ge=0)
    e_base: float = key(1.0, "grain-base coefficient of restitution", "1", "e_b", gt=0, le=1)
    input_factor: float = key(
        1.0, "calibration prefactor on J_in (the seed's energy input is unknown; docs/vibrocell.md §6.7)", "1", gt=0)
    contact_density: Literal["pressure", "dilute"] = key(
        "pressure", "density of grains hitting the base: pressure = p/Theta (dense), dilute = phi")
    Theta_base: float = key(10.0, "base temperature for type thermal", "g d", "Θ_b", gt=0)


class Walls(Strict):
    """Side walls x = 0 (left) and x = W (right): no slip, dissipative."""

    e_wall_left: float = key(1.0, "grain-wall restitution, left wall", "1", "e_wL", gt=0, le=1)
    e_wall_right: float = key(1.0, "grain-wall restitution, right wall", "1", "e_wR", gt=0, le=1)
    loss: Literal["seed", "maxwellian"] = key(
        "seed", "wall loss: seed Eqs. 12-13 p sqrt(2 Theta/pi)(1 - e_w), or the dilute Maxwellian "
        "p sqrt(Theta/(2 pi))(1 - e_w^2)")


class Mesh(Strict):
    """Structured mesh: quadrilaterals, graded toward the base."""

    file: str = key("", "a gmsh .msh of the 2D cell [0, W] x [0, H] with the 1D physical groups base, left, right "
                    "and top, instead of the built-in grid (empty; 2D cells only: the 1D column a cell starts "
                    "from keeps cells_y and grading); `python meshes/vibrocell_domain.py CASE` writes the "
                    "built-in one to start from")

    cells_y: int = key(160, "cells over the height", "1", ge=4, le=100000)
    cells_x: int = key(16, "cells over the width (2D)", "1", ge=2, le=2000)
    grading: float = key(2.0, "vertical grading exponent: y = H s^grading (1 = uniform)", "1", ge=1, le=4)
    velocity_degree: int = key(2, "Lagrange degree of the velocity (packing and temperature are one lower)", "1",
                               ge=2, le=3)


class Steady(Strict):
    """Steady state by pseudo-transient continuation (backward Euler, SER dt growth)."""

    dt0: float = key(0.05, "first pseudo-time step", "sqrt(d/g)", gt=0)
    dt_max: float = key(1e8, "largest pseudo-time step", "sqrt(d/g)", gt=0)
    tol: float = key(1e-8, "stop when the steady residual norm falls below tol times the grain mass (about 1e-8 "
                     "of the base input, docs/vibrocell.md §4.5; tighter tolerances reach the round-off floor of 2D "
                     "cells; at the largest allowed, 1e-5, the column's phi peak moves 5e-5)", "1", gt=0, le=1e-5)
    max_steps: int = key(2000, "give up after this many pseudo-time steps", "1", ge=1)
    inner_rtol: float = key(1e-9, "relative Newton tolerance of each pseudo-time step (the grain count is "
                            "conserved to about this; at the largest allowed, 1e-4, to 5e-6)", "1", gt=0, le=1e-4)


class Numerics(Strict):
    """Which variables the solver iterates on (the equations are the same)."""

    density_unknown: Literal["log", "linear"] = key(
        "log", "log: solve for ln(phi): positive, and linear in the dilute top (docs/vibrocell.md §3.8); "
        "linear: solve for phi itself (can go negative: that run then fails with an admissibility error)")
    temperature_unknown: Literal["log", "linear"] = key(
        "log", "log: solve for ln(Theta) (about 30x fewer Newton iterations than Theta, docs/vibrocell.md §3.8); "
        "linear: Theta itself")


class Transient(Strict):
    """Time-dependent mode on the shared stepper."""

    t_end: float = key(10.0, "end time", "sqrt(d/g)", gt=0)
    dt: float = key(0.01, "first time step", "sqrt(d/g)", gt=0)
    dt_max: float = key(1.0, "largest time step", "sqrt(d/g)", gt=0)
    scheme: Literal["backward_euler", "bdf2"] = key("bdf2", "time scheme")
    adaptive: bool = key(True, "adapt dt from the Newton iteration count")
    output_every: int = key(10, "log a progress line every N steps (the fields are written at the end)", "1",
                            ge=1)


class Initial(Strict):
    """Initial state: an isothermal atmosphere of the right mass at rest."""

    Theta: Union[Annotated[float, Field(gt=0)], Literal["auto"]] = key(
        "auto", "initial temperature; auto: the near-elastic estimate (sqrt 2/3) V*^2 / ((1 - e^2) Phi), "
        "kept in [1, 1000]", "g d")
    profile: Literal["atmosphere", "uniform", "column"] = key(
        "atmosphere", "transient runs: atmosphere (isothermal at Theta, at rest), uniform (uniform density at "
        "Theta, at rest: the seed's initial state, not in balance with gravity) or column (the steady 1D column "
        "with elastic walls extruded across the cell, where the steady solver starts its wall continuation; "
        "2D cells only)")


class Figure(Strict):
    """A family of steady solves drawn together, like the seed's figures."""

    closures: list[ClosureName] = key(
        [], "closures to solve and plot together (must include physics.closure); empty: physics.closure only",
        max_length=5)
    delta_e: list[float] = key(
        [], "wall asymmetries delta_e = e_wL - e_wR (one wall elastic, the other 1 - |delta_e|), solved in "
        "this order by continuation; omega* is plotted against it (seed Figure 8); empty: the case's walls",
        max_length=41)


def walls_of(delta_e):
    """(e_wL, e_wR) for a wall asymmetry delta_e = e_wL - e_wR with one elastic wall."""
    return (1.0 + delta_e, 1.0) if delta_e < 0 else (1.0, 1.0 - delta_e)


class Case(Strict):
    """A vibrocell case: granular gas in a vibrated cell (or its 1D column)."""

    scene: Literal["vibrocell"] = key("vibrocell", "the scene")
    title: str = key("", "free text shown in plots and summary")
    mode: Literal["steady", "transient"] = key("steady", "steady state by pseudo-time, or a transient run")
    physics: Physics = Physics()
    cell: Cell = Cell()
    base: Base = Base()
    walls: Walls = Walls()
    initial: Initial = Initial()
    mesh: Mesh = Mesh()
    steady: Steady = Steady()
    numerics: Numerics = Numerics()
    transient: Transient = Transient()
    figure: Figure = Figure()
    solver: SolverBlock = SolverBlock()
    output: OutputBlock = OutputBlock()
    checkpoint: CheckpointBlock = CheckpointBlock()

    # what a restart of a transient run may change; any other difference from the checkpoint's case is refused
    restart_may_change: ClassVar[tuple] = (*RESULT_NEUTRAL, "transient.t_end",
                                           "transient.output_every")

    @model_validator(mode="after")
    def _consistent(self):
        if self.transient.dt > self.transient.dt_max:
            raise ValueError(f"transient.dt = {self.transient.dt:g} must be <= transient.dt_max = "
                             f"{self.transient.dt_max:g}")
        if self.steady.dt0 > self.steady.dt_max:
            raise ValueError(f"steady.dt0 = {self.steady.dt0:g} must be <= steady.dt_max = {self.steady.dt_max:g}")
        f = self.figure
        if f.closures and self.physics.closure not in f.closures:
            raise ValueError(f"figure.closures {f.closures} must include physics.closure = {self.physics.closure!r}")
        if f.delta_e:
            if any(abs(d) >= 1 for d in f.delta_e):
                raise ValueError(f"figure.delta_e {f.delta_e}: every |delta_e| must be below 1")
            own = (self.walls.e_wall_left, self.walls.e_wall_right)
            if not any(max(abs(a - b) for a, b in zip(walls_of(d), own)) < 1e-12 for d in f.delta_e):
                raise ValueError(f"figure.delta_e {f.delta_e} must contain the case's own walls (e_wall_left = "
                                 f"{own[0]}, e_wall_right = {own[1]}): that solve is the summary's headline")
            if self.cell.dimension == 1:
                raise ValueError("figure.delta_e needs cell.dimension 2 (or auto): dissipative walls make rolls")
            if self.mode != "steady":
                raise ValueError("figure families are steady solves: set mode: steady")
        if f.closures and self.mode != "steady":
            raise ValueError("figure families are steady solves: set mode: steady")
        if self.initial.profile != "atmosphere" and self.mode != "transient":
            raise ValueError(f"initial.profile = {self.initial.profile} is the start of a transient run (mode = "
                             f"{self.mode}); steady runs start from the atmosphere, 2D cells from their column")
        if self.initial.profile == "column" and self.dimension != 2:
            raise ValueError("initial.profile = column extrudes the 1D column across a 2D cell: this case is the "
                             "1D column itself (elastic walls)")
        elastic = self.walls.e_wall_left == 1 and self.walls.e_wall_right == 1
        if self.mesh.file and self.dimension != 2:
            raise ValueError(f"mesh.file = {self.mesh.file!r} is a 2D cell's mesh; this case is the 1D column "
                             "(cells_y and grading set it)")
        if self.cell.dimension == 1 and not elastic:
            raise ValueError(f"cell.dimension = 1 needs elastic side walls (e_wall_left = e_wall_right = 1, got "
                             f"{self.walls.e_wall_left}, {self.walls.e_wall_right}): the 1D column has no walls")
        column = self.column_load
        if column >= 0.6 * self.cell.height:
            raise ValueError(f"cell.n_grains = {self.cell.n_grains} fills {column / self.cell.height:.0%} of the "
                             f"cell at random close packing: more than the cell of height {self.cell.height} holds")
        return self

    @property
    def dimension(self):
        if self.cell.dimension != "auto":
            return self.cell.dimension
        elastic = self.walls.e_wall_left == 1 and self.walls.e_wall_right == 1
        return 1 if elastic and not self.figure.delta_e else 2

    def mesh_file(self):
        """(path, boundaries, box, scene) of ``mesh.file`` for mesh_files.check_file, or None (built-in grid)."""
        from fem_granular.scenes.vibrocell.forms import BOUNDARIES

        if not self.mesh.file or self.dimension != 2:
            return None
        return self.mesh.file, BOUNDARIES, (self.cell.width, self.cell.height), "vibrocell"

    def end_time(self):
        """Where a transient run's time loop ends (a restart may not start after it); None when steady."""
        return self.transient.t_end if self.mode == "transient" else None

    @property
    def column_load(self):
        """Phi = integral of phi over the height, averaged over the width."""
        return self.cell.n_grains * math.pi / (6 * self.cell.width)

    @property
    def target_mass(self):
        """int phi of the solved domain: N pi/6 per unit depth in the 2D cell, the column load Phi in the
        1D column."""
        return self.cell.n_grains * math.pi / 6 if self.dimension == 2 else self.column_load
