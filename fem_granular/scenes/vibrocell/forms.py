"""Weak form of the granular-gas hydrodynamics (docs/vibrocell.md §3.1 and §4), dimension-generic.

Unknowns: l = ln(phi) (packing fraction, positive by construction; the dilute top becomes
linear and the mu grad(phi) flux regular: mu_phi grad(phi) = mu_l grad(l)), the velocity u and
th = ln(Theta). ``numerics.density_unknown`` / ``temperature_unknown: linear`` make l = phi and
th = Theta instead: the same equations, only ``State`` maps the unknowns differently. With u = 0 on every side and the conservative mass term, d/dt int(phi) = 0
exactly, so pseudo-time keeps the grain count and no global multiplier is needed.

    mass:     int ddt(phi) psi - phi u . grad(psi)                                     = 0
    momentum: int phi (ddt(u) + grad(u) u) . v - P : grad(v) + g phi e_y . v             = 0
    energy:   int 3/2 phi (ddt(Theta) + u . grad(Theta)) w - q . grad(w) + (P : grad u) w + Gamma w
              + int_base (-J_in) w + int_walls D_w w                                    = 0
    P = p I - eta (grad u + grad u^T - 2/3 div(u) I) - lambda_b div(u) I,
    q = -kappa grad(Theta) - mu_l grad(l)
"""

from dataclasses import dataclass
from typing import Any

import ufl

from fem_granular.scenes.vibrocell import boundary

BASE, TOP, LEFT, RIGHT = 1, 2, 3, 4
BOUNDARIES = {"base": BASE, "left": LEFT, "right": RIGHT, "top": TOP}
"""The 2D cell's physical groups (a mesh.file's and the written grid's names) and facet tags."""


def physical(unknown, log):
    """The field an unknown stands for: exp(unknown) for a logarithmic unknown, else itself."""
    return ufl.exp(unknown) if log else unknown


@dataclass
class State:
    """The hydrodynamic fields as UFL expressions: the unknowns l, u, th, and whether l and th are
    logarithms (ln phi, ln Theta) or the fields themselves."""

    l: Any
    u: Any
    th: Any
    log_density: bool = True
    log_temperature: bool = True

    @property
    def phi(self):
        return physical(self.l, self.log_density)

    @property
    def Theta(self):
        return physical(self.th, self.log_temperature)

    @property
    def grad_ln_phi(self):
        return ufl.grad(self.l) if self.log_density else ufl.grad(self.l) / self.l


def vertical(gdim):
    """The unit vector against gravity: the last coordinate (y in 2D, the interval's x in 1D)."""
    return ufl.as_vector([0.0] * (gdim - 1) + [1.0])


def stress(closure, s, e, gdim):
    p = closure.pressure(s.phi, s.Theta, e)
    eta = closure.shear_viscosity(s.phi, s.Theta, e)
    lam = closure.bulk_viscosity(s.phi, s.Theta, e)
    I = ufl.Identity(gdim)
    div_u = ufl.div(s.u)
    return p * I - eta * (ufl.grad(s.u) + ufl.grad(s.u).T - (2.0 / 3.0) * div_u * I) - lam * div_u * I


def heat_flux(closure, s, e):
    kappa = closure.conductivity(s.phi, s.Theta, e)
    mu_l = closure.mu_coefficient(s.phi, s.Theta, e)
    return -kappa * ufl.grad(s.Theta) - mu_l * s.grad_ln_phi


def viscous_heating(closure, s, e, gdim):
    """tau : grad(u) >= 0, the viscous part of -P : grad(u)."""
    P = stress(closure, s, e, gdim)
    p = closure.pressure(s.phi, s.Theta, e)
    return p * ufl.div(s.u) - ufl.inner(P, ufl.grad(s.u))


def base_flux(closure, s, e, base):
    """J_in, the energy entering through the base (vibrating, seed-literal or adiabatic)."""
    p = closure.pressure(s.phi, s.Theta, e)
    if base.type == "vibrating":
        return boundary.vibrating_base_input(p, s.phi, s.Theta, base.V, base.e_b, base.contact_density, base.factor)
    if base.type == "seed_literal":
        return boundary.seed_literal_base_input(p, s.Theta, base.e_b)
    return 0.0 * s.phi  # adiabatic; a thermal base is a Dirichlet condition on th


def wall_fluxes(closure, s, e, walls):
    """(D_left, D_right), the energy lost into the side walls."""
    p = closure.pressure(s.phi, s.Theta, e)
    return (boundary.wall_loss(p, s.Theta, walls.e_left, walls.loss),
            boundary.wall_loss(p, s.Theta, walls.e_right, walls.loss))


def residual(closure, s, tests, ddt, params, dx, ds, gdim, sources=None):
    """F(w; tests). ``ddt(name)`` gives the discrete time derivative of "phi", "u" or "Theta";
    ``params`` holds restitution e, gravity g, and the base/walls settings (Constants).

    ``sources`` (manufactured solutions) may add volume forcings "mass", "momentum", "energy" to the
    right-hand sides and "energy_flux", an extra inward energy flux on the whole boundary."""
    f = sources or {}
    psi, v, w = tests
    e = params.e
    phi, Theta = s.phi, s.Theta
    P = stress(closure, s, e, gdim)
    F = (ddt("phi") * psi - phi * ufl.dot(s.u, ufl.grad(psi)) - f.get("mass", 0.0) * psi) * dx
    F += (phi * ufl.dot(ddt("u") + ufl.grad(s.u) * s.u, v) - ufl.inner(P, ufl.grad(v))
          + params.g * phi * ufl.dot(vertical(gdim), v)) * dx
    if "momentum" in f:
        F -= ufl.dot(f["momentum"], v) * dx
    q = heat_flux(closure, s, e)
    F += (1.5 * phi * (ddt("Theta") + ufl.dot(s.u, ufl.grad(Theta))) * w - ufl.dot(q, ufl.grad(w))
          + ufl.inner(P, ufl.grad(s.u)) * w + closure.dissipation(phi, Theta, e) * w - f.get("energy", 0.0) * w) * dx
    if "energy_flux" in f:
        F -= f["energy_flux"] * w * ds
    F -= base_flux(closure, s, e, params.base) * w * ds(BASE)
    if gdim == 2:
        D_left, D_right = wall_fluxes(closure, s, e, params.walls)
        F += D_left * w * ds(LEFT) + D_right * w * ds(RIGHT)
    return F
