"""The minimal scene's run: a P1 Poisson solve through the shared SNES wrapper; the error at x = 1/2."""

import math

import numpy as np
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI

from fem_granular.solve import NonlinearSolver


def run(case, run_dir):
    msh = mesh.create_unit_interval(run_dir.comm, case.mesh.cells)
    V = fem.functionspace(msh, ("Lagrange", 1))
    u, v = fem.Function(V, name="u"), ufl.TestFunction(V)
    x = ufl.SpatialCoordinate(msh)
    F = (ufl.inner(ufl.grad(u), ufl.grad(v)) - math.pi ** 2 * ufl.sin(math.pi * x[0]) * v) * ufl.dx
    dofs = fem.locate_dofs_geometrical(V, lambda y: np.isclose(y[0], 0.0) | np.isclose(y[0], 1.0))
    iterations = NonlinearSolver(F, u, [fem.dirichletbc(0.0, dofs, V)], name="minimal_").solve()
    middle = np.isclose(V.tabulate_dof_coordinates()[:, 0], 0.5)
    local = u.x.array[: V.dofmap.index_map.size_local][middle[: V.dofmap.index_map.size_local]]
    u_half = run_dir.comm.allreduce(float(local[0]) if local.size else -np.inf, op=MPI.MAX)
    return {"u_half": u_half, "error_half": abs(u_half - 1.0), "newton_iterations": iterations}
