"""Functions carried between non-matching meshes (solve.transfer): exact for what the space holds."""

import basix.ufl
import numpy as np
from dolfinx import fem, mesh
from mpi4py import MPI

from fem_granular.solve.transfer import Transfer


def _taylor_hood(msh):
    cell = msh.basix_cell()
    return fem.functionspace(msh, basix.ufl.mixed_element([basix.ufl.element("Lagrange", cell, 2, shape=(2,)),
                                                           basix.ufl.element("Lagrange", cell, 1)]))


def _fill(W, velocity, pressure):
    w = fem.Function(W)
    w.sub(0).interpolate(velocity)
    w.sub(1).interpolate(pressure)
    w.x.scatter_forward()
    return w


def test_a_quadratic_velocity_and_linear_pressure_cross_meshes_exactly():
    """P2 x P1 (the collapse's (u, p)) from a coarse structured mesh to a finer, differently cut one:
    a field the spaces hold arrives to round-off, and a smooth one to the interpolation error."""
    comm = MPI.COMM_WORLD
    old = mesh.create_rectangle(comm, [[0.0, 0.0], [2.0, 1.0]], [7, 4], mesh.CellType.triangle,
                                diagonal=mesh.DiagonalType.left)
    new = mesh.create_rectangle(comm, [[0.0, 0.0], [2.0, 1.0]], [13, 9], mesh.CellType.triangle,
                                diagonal=mesh.DiagonalType.crossed)
    W_old, W_new = _taylor_hood(old), _taylor_hood(new)

    def velocity(x):
        return np.vstack([x[0] ** 2 - 2 * x[0] * x[1], 0.5 * x[1] ** 2 + x[0]])

    def pressure(x):
        return 3.0 - x[0] + 2 * x[1]

    carried = fem.Function(W_new)
    Transfer(W_new, W_old)(_fill(W_old, velocity, pressure), carried)
    expected = _fill(W_new, velocity, pressure)
    error = comm.allreduce(float(np.abs(carried.x.array - expected.x.array).max()), op=MPI.MAX)
    assert error < 1e-12

    def smooth(x):
        return np.vstack([np.sin(3 * x[0]) * np.cos(2 * x[1]), np.exp(x[0] * x[1])])

    # the interpolation error falls as h^3 for P2: halving the source mesh's h cuts it about 8 times
    errors = []
    for n in (8, 16):
        source = mesh.create_rectangle(comm, [[0.0, 0.0], [2.0, 1.0]], [2 * n, n], mesh.CellType.triangle)
        W = _taylor_hood(source)
        carried = fem.Function(W_new)
        Transfer(W_new, W)(_fill(W, smooth, pressure), carried)
        exact = _fill(W_new, smooth, pressure)
        errors.append(comm.allreduce(float(np.abs(carried.x.array - exact.x.array).max()), op=MPI.MAX))
    assert 5.0 < errors[0] / errors[1] < 12.0
