"""Weak forms of the collapse (docs/collapse.md §3.5, §4.1): one code path for axisymmetric (r,z) and planar (x,z) flow.

The geometry enters only through :class:`Geometry`: a weight (r or 1) on every integral and the
hoop strain u_r/r (or 0). Unknowns: velocity u = (u_r, u_z) and pressure p, x[0] = r, x[1] = z.

    F = int rho [ddt(u) + (grad u) u] . v w dx + int 2 eta D(u):D(v) w dx
        - int p div(v) w dx - int q div(u) w dx - int rho f . v w dx  (+ Coulomb bed friction)

with D(u):D(v) = D2(u):D2(v) + (u_r/r)(v_r/r) and div u = div2 u + u_r/r in the axisymmetric case.
Quadrature points are interior, so 1/r is never evaluated on the axis, where u_r = 0 is imposed.
"""

import ufl

from fem_granular.scenes.collapse.rheology import pressure_floor, viscosity
from fem_granular.ufl_ops import maximum, minimum


class Geometry:
    """The weight and hoop factor of an (r,z) or (x,z) problem on ``msh``."""

    def __init__(self, msh, kind):
        if kind not in ("axisymmetric", "planar"):
            raise ValueError(f"geometry {kind!r}: allowed axisymmetric, planar")
        self.kind = kind
        x = ufl.SpatialCoordinate(msh)
        self.r = x[0]
        self.z = x[1]
        axisymmetric = kind == "axisymmetric"
        self.weight = x[0] if axisymmetric else ufl.as_ufl(1.0)
        self.hoop = 1.0 / x[0] if axisymmetric else 0.0

    def hoop_strain(self, u):
        """D_theta_theta = u_r/r (0 in planar flow)."""
        return u[0] * self.hoop

    def div(self, u):
        return ufl.div(u) + self.hoop_strain(u)

    def strain_product(self, u, v):
        """D(u):D(v) including the hoop component."""
        return ufl.inner(ufl.sym(ufl.grad(u)), ufl.sym(ufl.grad(v))) + self.hoop_strain(u) * self.hoop_strain(v)

    def gamma_dot_sq(self, u):
        """|gamma_dot|^2 = 2 D:D."""
        return 2.0 * self.strain_product(u, u)


def clamp01(psi):
    return minimum(maximum(psi, 0.0), 1.0)


def mixture(psi, granular, light):
    """Arithmetic blend across the diffuse interface (as Basilisk does), with psi clamped to [0, 1]."""
    s = clamp01(psi)
    return s * granular + (1.0 - s) * light


def momentum_residual(u, p, v, q, geom, dx, rho, eta, ddt_u=None, body_force=None, convection=True, advecting=None):
    """The (u, p) residual; ``ddt_u`` None means steady, ``body_force`` f is per unit mass; the convection
    is (grad u) a with the advecting velocity a = ``advecting`` (a lagged scheme's u*) or u itself."""
    w = geom.weight
    inertia = 0
    if ddt_u is not None:
        inertia = ddt_u
    if convection:
        inertia = inertia + ufl.grad(u) * (u if advecting is None else advecting)
    F = 2.0 * eta * geom.strain_product(u, v) * w * dx - p * geom.div(v) * w * dx - q * geom.div(u) * w * dx
    if ddt_u is not None or convection:
        F += rho * ufl.inner(inertia, v) * w * dx
    if body_force is not None:
        F -= rho * ufl.inner(body_force, v) * w * dx
    return F


def granular_viscosity(u, p, geom, rheo):
    """eta of the grains at (u, p) (rheology.viscosity with the geometry's |gamma_dot|^2)."""
    return viscosity(geom.gamma_dot_sq(u), p, rheo)


def coulomb_bed(u, p, v, psi, geom, ds_base, mu_w, epsilon, p_min, lagged=None):
    """Bed friction tau_t = -mu_w p_+ u_r / sqrt(u_r^2 + eps^2), acting on the grains only (u_z = 0 imposed);
    with ``lagged`` = (u*, p*) the pressure and the regularised |u_r| are taken there (linear in u)."""
    u_coef, p_coef = (u, p) if lagged is None else lagged
    p_plus = pressure_floor(p_coef, p_min)
    return (clamp01(psi) * mu_w * p_plus * u[0] / ufl.sqrt(u_coef[0] * u_coef[0] + epsilon * epsilon) * v[0]
            * geom.weight * ds_base)
