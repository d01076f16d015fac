"""Residuals of the incline system (docs/incline.md §3.2) and its weak form (§4), assembled from the closures.

Strong form, zero at the exact solution, on 0 <= y <= 1:

    R_u = [shear_stress]' - gravity_x                      (46), second order in u
    R_n = [normal_stress]' - gravity_y                     (47), first order in n
    R_T = T'' - (production - dissipation)                 (48)/(49)
    R_e = e' - kappa T'                                    (44'), first order in e

Weak form: Galerkin for the second-order equations (46) and (48)/(49), whose natural boundary
terms give u'(1) = 0 and T'(1) = 0; least squares for the first-order equations (47) and (44'),
which need only their plane condition and converge two orders faster than Galerkin here
(docs/incline.md §4.3). ``sources`` adds manufactured right-hand sides (the strong residuals of an exact
solution), so the same code is what the MMS tests measure.
"""

from dataclasses import dataclass
from typing import Any

from fem_granular.scenes.incline import closures as c

FIELDS = {"laminar": ("u", "n"), "zero_order": ("u", "n", "T"), "first_order": ("u", "n", "T", "e")}


@dataclass
class Fields:
    """The unknowns as UFL expressions (T = 0 in the laminar model; e only in first_order)."""

    u: Any
    n: Any
    T: Any = 0.0
    e: Any = None


def source_T(model, f, p):
    """Right-hand side of T'' = production - dissipation."""
    return c.production(f.n, f.T, f.u.dx(0), p) - c.dissipation(model, f.n, f.T.dx(0), f.e, p)


def strong_residuals(model, f, p):
    """R_u, R_n, R_T, R_e of the module docstring, for the fields the model has."""
    R = {
        "u": c.shear_stress(f.n, f.T, f.u.dx(0), p).dx(0) - c.gravity_x(f.n, p),
        "n": c.normal_stress(f.n, f.T, p).dx(0) - c.gravity_y(f.n, p),
    }
    if model != "laminar":
        R["T"] = f.T.dx(0).dx(0) - source_T(model, f, p)
    if model == "first_order":
        R["e"] = f.e.dx(0) - p.kappa * f.T.dx(0)
    return R


def weak_form(model, f, v, p, n_scale, dx, sources=None):
    """F(w; v) = 0. ``v`` holds the test functions per field; ``n_scale`` ~ |G_n| at the plane
    makes the least-squares block O(1); ``sources`` (name -> UFL) are manufactured forcings."""
    s = sources or {}
    du = f.u.dx(0)
    F = (c.shear_stress(f.n, f.T, du, p) * v.u.dx(0) + (c.gravity_x(f.n, p) + s.get("u", 0.0)) * v.u) * dx

    # (47) by least squares: the test function is the residual's derivative in the direction v.n.
    R_n = (c.normal_stress(f.n, f.T, p).dx(0) - c.gravity_y(f.n, p) - s.get("n", 0.0)) / n_scale
    dR_n = ((c.normal_stress_slope(f.n, f.T, p) * v.n).dx(0) - c.gravity_y(v.n, p)) / n_scale
    F += R_n * dR_n * dx

    if model != "laminar":
        F += (f.T.dx(0) * v.T.dx(0) + (source_T(model, f, p) + s.get("T", 0.0)) * v.T) * dx
    if model == "first_order":
        R_e = f.e.dx(0) - p.kappa * f.T.dx(0) - s.get("e", 0.0)
        F += R_e * v.e.dx(0) * dx
    return F


def plane_slope_T(model, f, p, y, dx):
    """T'(0) from the T equation's boundary flux (order 2p, docs/incline.md §4.5), not the pointwise derivative:
    with v = 1 - y, the weak T equation gives T'(0) = int T' - int (P - D)(1 - y)."""
    return (f.T.dx(0) - source_T(model, f, p) * (1 - y)) * dx


def surface_slope_T(model, f, p, y, dx):
    """T'(1) the same way with v = y; zero up to solver tolerance when (48)/(49) hold."""
    return (f.T.dx(0) + source_T(model, f, p) * y) * dx
