"""Convergence rates of the 2D steady vibrocell system against a manufactured solution.

Smooth exact fields on the cell [0, W] x [0, H] (u = 0 on every side, so the no-slip conditions
hold exactly); the forcings are the strong steady residuals of these fields, written with the
problem's own closure and the forms' building blocks (stress, heat_flux, base_flux, wall_fluxes):

    mass        div(phi u)
    momentum    phi grad(u) u + div(P) + g phi e_y
    energy      3/2 phi u . grad(Theta) + div(q) + P : grad(u) + Gamma
    energy_flux -q . n - J_in [base] + D_left [left] + D_right [right]    (extra inward flux on ds)

The steady system fixes the grain count only through pseudo-time (int phi is conserved exactly
by the mass equation), so the run starts from perturbed fields rescaled to int phi_exact and goes
to the steady state by pseudo-transient continuation, as the scene does.

Rates (Q2 velocity, Q1 ln phi and ln Theta): phi and Theta converge at 2 in L2. So does the
velocity, not at 3: Theta enters the momentum equation through p(phi, Theta) and eta(Theta), and a
Q1 Galerkin error gains nothing in negative norms (||e||_{H^-1} ~ h^2, like ||e||_{L^2}), so it
pollutes u at O(h^2). The measured u rate falls towards 2 (2.6, 2.3, 2.1 here), more slowly when
the Theta error is smaller (V* = 1: 2.9, 2.9, 2.6) and at once at V* = 3 (2.2, 2.0, 2.0, even
with a 10 times weaker flow). The Theta error is about the interpolation error at V* = 1, 3 times
it at V* = 2 and 9 times at V* = 3: J_in grows with Theta and phi (an anti-dissipative Robin law).
With velocity_degree 3 (Q3/Q2/Q2; not tested here, slower) u converges at 4 and Theta at 3 on
the graded mesh, but phi only at 2 on every mesh: the continuity equation has no stabilisation of
u . grad(phi), and Galerkin for transport loses an order at even degree (with a 10 times weaker
flow phi gives 2.9); on the uniform mesh that O(h^2) phi error also pulls u down (4.2, 3.6, 2.6).
"""

import math

import numpy as np
import pytest
import ufl
from dolfinx import fem

from fem_granular.case import validate_case
from fem_granular.scalars import global_scalar
from fem_granular.scenes.vibrocell import forms
from fem_granular.scenes.vibrocell.problem import VibrocellProblem
from fem_granular.scenes.vibrocell.scene import steady_state

WIDTH, HEIGHT = 2.0, 2.0
V_STAR = 2.0


def exact_l(x, y, lib):
    """ln phi: phi in [0.08, 0.26], falling with height, asymmetric in x (``lib``: ufl or numpy)."""
    return (math.log(0.2) + 0.25 * lib.cos(lib.pi * x / WIDTH) - 0.3 * y
            + 0.1 * lib.sin(lib.pi * x * y / (WIDTH * HEIGHT)))


def exact_th(x, y, lib):
    """ln Theta: Theta in [2.0, 3.9]."""
    return math.log(2.5) + 0.25 * lib.sin(lib.pi * x / (1.5 * WIDTH)) + 0.2 * lib.cos(lib.pi * y / HEIGHT)


def exact_state(msh):
    """State(l, u, th) of the exact fields; u = curl + grad of bubbles whose gradients vanish on the sides."""
    x = ufl.SpatialCoordinate(msh)
    bubble = ufl.sin(ufl.pi * x[0] / WIDTH) ** 2 * ufl.sin(ufl.pi * x[1] / HEIGHT) ** 2
    rotation = ufl.as_vector([bubble.dx(1), -bubble.dx(0)])
    expansion = ufl.grad(bubble * (1 + 0.25 * x[0]))  # div u != 0: the bulk viscosity works too
    return forms.State(exact_l(x[0], x[1], ufl), 0.2 * rotation + 0.1 * expansion, exact_th(x[0], x[1], ufl))


class Manufactured:
    """``sources`` for VibrocellProblem: the forcings that make the exact fields a steady solution
    of ``forms.residual``, built with the problem's closure, parameters and mesh."""

    def __call__(self, problem):
        closure, params, gdim = problem.closure, problem.params, problem.gdim
        e = params.e
        s = exact_state(problem.mesh)
        phi, Theta = s.phi, s.Theta
        P = forms.stress(closure, s, e, gdim)
        q = forms.heat_flux(closure, s, e)
        # int f_mass = 0 analytically (u = 0 on the sides), but the discrete mass equation with
        # psi = 1 needs it of the quadrature, else int phi drifts by dt int_h f_mass per pseudo-time
        # step and no steady state exists: the quadrature mean is removed (set_mean, ~1e-9 at 4x4)
        self.mass = ufl.div(phi * s.u)
        self.mass_mean = fem.Constant(problem.mesh, 0.0)
        momentum = phi * ufl.grad(s.u) * s.u + ufl.div(P) + params.g * phi * forms.vertical(gdim)
        energy = (1.5 * phi * ufl.dot(s.u, ufl.grad(Theta)) + ufl.div(q) + ufl.inner(P, ufl.grad(s.u))
                  + closure.dissipation(phi, Theta, e))
        # boundary: -int q.n w (from -int q.grad w) - int_base J_in w + int_walls D w - int g w = 0
        n = ufl.FacetNormal(problem.mesh)
        J_in = forms.base_flux(closure, s, e, params.base)
        D_left, D_right = forms.wall_fluxes(closure, s, e, params.walls)
        flux = (-ufl.dot(q, n) - on(ufl.lt(n[1], -0.5)) * J_in  # base: n = -e_y
                + on(ufl.lt(n[0], -0.5)) * D_left + on(ufl.gt(n[0], 0.5)) * D_right)  # top: q.n only
        return {"mass": self.mass - self.mass_mean, "momentum": momentum, "energy": energy, "energy_flux": flux}

    def set_mean(self, problem):
        total = assemble(self.mass * problem.dx, problem)
        self.mass_mean.value = total / assemble(fem.Constant(problem.mesh, 1.0) * problem.dx, problem)


def on(condition):
    """1 on the facets where ``condition`` (of the facet normal) holds, else 0."""
    return ufl.conditional(condition, 1.0, 0.0)


def assemble(form, problem):
    return global_scalar(fem.form(form))


def cell_case(closure, cells):
    return validate_case({
        "scene": "vibrocell",
        "physics": {"closure": closure, "restitution": 0.9, "gravity": 1.0},
        "cell": {"dimension": 2, "width": WIDTH, "height": HEIGHT, "n_grains": 1.0},  # mass: int phi_exact
        "base": {"type": "vibrating", "V_star": V_STAR, "e_base": 0.9},  # both terms of J_in
        "walls": {"e_wall_left": 0.8, "e_wall_right": 0.9},
        "mesh": {"cells_x": cells, "cells_y": cells, "grading": 1.0, "velocity_degree": 2},
        "steady": {"tol": 1e-11, "dt0": 0.1},
    })


def l2_errors(closure, cells):
    """L2 errors of phi, u and Theta at the steady state on a cells x cells mesh."""
    sources = Manufactured()
    problem = VibrocellProblem(cell_case(closure, cells), sources=sources)
    sources.set_mean(problem)
    ex = exact_state(problem.mesh)
    # start near (not at) the solution: perturbed ln phi shifted to the exact grain count (which
    # pseudo-time then keeps), exact Theta, the gas at rest
    (V_l, dofs_l), (V_th, dofs_th) = problem.subspaces[0], problem.subspaces[2]
    xl, xt = V_l.tabulate_dof_coordinates(), V_th.tabulate_dof_coordinates()
    problem.w.x.array[:] = 0.0
    problem.w.x.array[dofs_l] = (exact_l(xl[:, 0], xl[:, 1], np)
                                 + 0.1 * np.cos(np.pi * xl[:, 0] / WIDTH) * np.cos(np.pi * xl[:, 1] / HEIGHT))
    problem.w.x.array[dofs_th] = exact_th(xt[:, 0], xt[:, 1], np)
    problem.w.x.scatter_forward()
    problem.w.x.array[dofs_l] += math.log(assemble(ex.phi * problem.dx, problem) / problem.mass())
    problem.w.x.scatter_forward()
    problem.history.store()
    problem.history.store()
    steady_state(problem, f"MMS {closure} {cells}x{cells}")

    s = problem.state
    dx = ufl.Measure("dx", domain=problem.mesh, metadata={"quadrature_degree": 10})
    return {"phi": math.sqrt(assemble((s.phi - ex.phi) ** 2 * dx, problem)),
            "u": math.sqrt(assemble(ufl.dot(s.u - ex.u, s.u - ex.u) * dx, problem)),
            "Theta": math.sqrt(assemble((s.Theta - ex.Theta) ** 2 * dx, problem))}


# rates (last refinement) and finest errors; measured GD / JR_mu: rates 16 -> 32 phi 2.00 / 2.00,
# u 2.12 / 2.11, Theta 2.00 / 2.00 (all rates >= 1.82); at 32 x 32 phi 3.5e-5 / 3.6e-5,
# u 1.04e-4 / 1.05e-4, Theta 2.86e-3 / 2.88e-3
RATE = {"phi": 1.85, "u": 1.85, "Theta": 1.85}
FINEST = {"phi": 5e-5, "u": 1.5e-4, "Theta": 4e-3}


@pytest.mark.parametrize("closure", ["garzo_dufty", "jenkins_richman_mu"])
def test_manufactured_solution_rates(closure):
    cells = (4, 8, 16, 32)
    errors = [l2_errors(closure, N) for N in cells]
    for name in ("phi", "u", "Theta"):
        e = np.array([err[name] for err in errors])
        rates = np.log2(e[:-1] / e[1:])
        assert rates[-1] > RATE[name], (name, e, rates)
        assert rates.min() > 1.7, (name, e, rates)
        assert e[-1] < FINEST[name], (name, e)
