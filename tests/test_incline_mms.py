"""Convergence rates of each incline model's discrete operator against a manufactured solution.

The exact fields meet the plane conditions (50) and the natural ones u'(1) = T'(1) = 0; the
forcing is the strong residual of the exact fields (forms.strong_residuals), added through the
same weak form the scene solves.
"""

import numpy as np
import pytest
import ufl
from dolfinx import fem

from fem_granular.case import validate_case
from fem_granular.scalars import global_scalar
from fem_granular.scenes.incline import closures as c
from fem_granular.scenes.incline.forms import FIELDS, Fields, strong_residuals
from fem_granular.scenes.incline.problem import InclineProblem, interval_mesh


def exact(p, y):
    T = c.plane_coldness(p) - 0.05 * (1 - ufl.cos(ufl.pi * y))
    return Fields(u=p.sigma - (1 - ufl.cos(ufl.pi * y)),
                  n=c.n_b(p) - 0.15 * ufl.sin(ufl.pi * y / 2),
                  T=T,
                  e=c.plane_dissipation(p) + p.kappa * (T - c.plane_coldness(p)) + 0.02 * ufl.sin(ufl.pi * y))


def l2_errors(model, cells, degree):
    values = validate_case({"scene": "incline"}).physics.parameters()
    names = FIELDS[model]

    def source(name):
        def forcing(p, y):
            f = exact(p, y)
            if model == "laminar":
                f.T = 0.0
            return strong_residuals(model, f, p)[name]
        return forcing

    problem = InclineProblem(interval_mesh(cells), model, values, degree,
                             sources={name: source(name) for name in names})
    p, y = problem.p, problem.y
    ex = exact(p, y)
    # Start near (not at) the exact solution: Newton must still do the work.
    start = {"u": lambda s: values.sigma - 1.8 * s, "n": lambda s: values.nu_b / values.nu_m - 0.1 * s,
             "T": lambda s: 0.1 + 0 * s, "e": lambda s: 0.15 + 0 * s}
    problem.set_initial(**{k: start[k] for k in names})
    problem.solve()
    dx = ufl.Measure("dx", domain=problem.mesh, metadata={"quadrature_degree": 3 * degree + 6})
    return {name: np.sqrt(global_scalar(fem.form((getattr(problem.fields, name) - getattr(ex, name)) ** 2 * dx)))
            for name in names}


@pytest.mark.parametrize("degree", [1, 2, 3])
@pytest.mark.parametrize("model", ["laminar", "zero_order", "first_order"])
def test_manufactured_solution_rates(model, degree):
    cells = (8, 16, 32, 64)
    errors = [l2_errors(model, N, degree) for N in cells]
    for name in FIELDS[model]:
        e = np.array([err[name] for err in errors])
        rates = np.log2(e[:-1] / e[1:])
        # L2 rate degree + 1 for every field, Galerkin and least-squares blocks alike
        assert rates[-1] > degree + 1 - 0.15, (name, e, rates)
        assert e[-1] < {1: 1e-3, 2: 1e-6, 3: 5e-9}[degree], (name, e)  # measured max 6.8e-4, 4.8e-7, 1.4e-9
