"""The incline case schema: every key with its meaning, unit and the paper's symbol."""

import math
import typing
from types import SimpleNamespace
from typing import Literal, Optional

from pydantic import ValidationError, model_validator

from fem_granular.case.blocks import OutputBlock, SolverBlock, Strict, key

ModelName = Literal["laminar", "zero_order", "first_order"]
MODELS = typing.get_args(ModelName)


def plane_components(theta_deg):
    """{'sin_theta', 'cos_theta'} of the plane's inclination theta (degrees): gravity along and across it."""
    theta = math.radians(float(theta_deg))
    return {"sin_theta": math.sin(theta), "cos_theta": math.cos(theta)}


class Physics(Strict):
    """Model choice and the dimensionless groups of (46)-(50); defaults are docs/incline.md §2.2 (Table 1)."""

    model: ModelName = key(
        "first_order", "turbulence closure: laminar (T = 0), zero_order (T only), first_order (T and e, k-epsilon)")
    sigma: float = key(0.9, "slip ratio at the plane, u(0) = sigma", "1", "σ = V_s/V0", gt=0, le=2)
    varsigma: float = key(0.5, "plane energy-source factor, T(0) = T_b + varsigma (1 - sigma)^2", "1", "ς", ge=0, le=10)
    varsigma_prime: float = key(0.5, "plane dissipation-source factor, e(0) = eps_b + varsigma' (1 - sigma)^2",
                                "1", "ς'", ge=0, le=10)
    theta_deg: float = key(15.6, "inclination of the plane", "degree", "θ", gt=0, lt=90)
    nu_b: float = key(0.51, "solid volume fraction at the plane", "1", "ν_b", gt=0, lt=1)
    nu_m: float = key(0.555, "reference volume fraction (the scale of n = nu/nu_m)", "1", "ν_m", gt=0, lt=1)
    nu_inf: float = key(0.644, "maximum volume fraction, where the viscosity diverges", "1", "ν_∞", gt=0, lt=1)
    nu_s: float = key(0.25, "minimum mean volume fraction of the stiffness factor", "1", "ν_s", gt=0, lt=1)
    Xi_1: float = key(0.001, "viscous stress group of (46)", "1", "Ξ₁", gt=0)
    Xi_2: float = key(0.001, "turbulent production group of (48)/(49)", "1", "Ξ₂", ge=0)
    xi: float = key(0.5, "zero-order dissipation coefficient, dissipation = xi T'^2", "1", "ξ", ge=0)
    T_b: float = key(0.1, "base turbulent coldness at the plane", "1", "T_b", gt=0)
    eps_b: float = key(0.15, "base turbulent dissipation at the plane", "1", "ε_b", ge=0)
    chi: float = key(0.01, "configurational-pressure group of (47)", "1", "χ", gt=0)
    S_1: float = key(0.0, "internal-friction group of (46) (0: off)", "1", "S₁", ge=0)
    S_2: float = key(0.01, "internal-friction group of (47); must be >= 0 for (47) to stay well posed", "1", "S₂", ge=0)
    kappa: float = key(1.0, "first-order branch constant, e' = kappa T' (project choice)", "1", "κ", gt=0)
    G_x: float = key(200.0, "gravity number along the plane (project choice, docs/incline.md §3.5)", "1", "G_x", ge=0)
    G_y: float = key(0.004, "gravity number across the plane (project choice, G_y = 0.4 chi)", "1", "G_y", ge=0)
    delta: float = key(1e-4, "regularisation of sgn(u') in the S_1 friction term", "1", "δ", gt=0)

    def parameters(self, **overrides):
        """Plain floats of every parameter the closures use (with sin/cos of theta), as ``p``."""
        values = self.model_dump(exclude={"model"})
        values.update(overrides)
        return SimpleNamespace(**values, **plane_components(values["theta_deg"]))

    @model_validator(mode="after")
    def _packing_order(self):
        if not self.nu_s < self.nu_m < self.nu_inf:
            raise ValueError(f"need nu_s < nu_m < nu_inf, got {self.nu_s}, {self.nu_m}, {self.nu_inf}")
        if not self.nu_b < self.nu_inf:
            raise ValueError(f"nu_b = {self.nu_b} must be below nu_inf = {self.nu_inf} (the viscosity diverges there)")
        if self.nu_b <= 0.5 * self.nu_m:
            raise ValueError(f"nu_b = {self.nu_b} must exceed nu_m/2 = {0.5 * self.nu_m}: (47) loses well-posedness "
                             "(G_n >= 0) below it")
        return self


class Mesh(Strict):
    """The interval 0 <= y <= 1 across the layer."""

    cells: int = key(200, "number of cells across the layer", "1", ge=4, le=200000)
    degree: int = key(2, "Lagrange degree of every field", "1", ge=1, le=4)


class Continuation(Strict):
    """Newton starts from the laminar solution with Xi_2 = 0 and marches Xi_2 to its target."""

    steps: int = key(1, "initial number of steps from Xi_2 = 0 to the target (failed steps are halved)", "1",
                     ge=1, le=1000)
    min_fraction: float = key(1e-3, "give up when a step falls below this fraction of the range", "1", gt=0, lt=1)


class Figure(Strict):
    """Solve a family of cases for one figure of the paper: one curve per value, laminar dashed."""

    vary: Literal["sigma", "varsigma", "varsigma_prime"] = key("sigma", "the parameter varied across the curves")
    values: list[float] = key([1.0, 0.9, 0.8], "its values, one curve each; must include physics.<vary>",
                              min_length=1, max_length=20)
    laminar: bool = key(True, "also draw the laminar solution for each value (dashed)")


class Case(Strict):
    """An incline case: Fang's dense flow on an inclined moving plane, 1D across the layer."""

    scene: Literal["incline"] = key("incline", "the scene")
    title: str = key("", "free text shown in plots and summary")
    physics: Physics = Physics()
    mesh: Mesh = Mesh()
    continuation: Continuation = Continuation()
    figure: Optional[Figure] = key(None, "optional: a family of solves drawn like the paper's Figures 2-4")
    solver: SolverBlock = SolverBlock()
    output: OutputBlock = OutputBlock()

    @model_validator(mode="after")
    def _figure_consistent(self):
        if self.figure is not None:
            vary = self.figure.vary
            base = getattr(self.physics, vary)
            for i, value in enumerate(self.figure.values):  # each value is a physics.<vary> of its own solve
                try:
                    setattr(self.physics.model_copy(), vary, value)
                except ValidationError as error:
                    reason = error.errors()[0]["msg"].removeprefix("Value error, ")
                    raise ValueError(f"figure.values item {i} = {value}: {reason} (the bounds of physics.{vary})") \
                        from None
            if not any(abs(v - base) < 1e-12 for v in self.figure.values):
                raise ValueError(f"figure.values {self.figure.values} must contain physics.{vary} = {base} (its solve "
                                 f"is the summary's headline point): to change physics.{vary}, set figure.values "
                                 f"with it, e.g. --set 'figure.values=[{base}]'")
            if self.figure.vary == "varsigma_prime" and self.physics.model != "first_order":
                raise ValueError("figure.vary = varsigma_prime needs physics.model = first_order "
                                 "(varsigma' enters only the e equation)")
        return self
