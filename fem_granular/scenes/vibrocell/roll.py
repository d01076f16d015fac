"""The convection roll (docs/vibrocell.md §3.10): mass streamfunction, roll centre, angular velocity.

phi u = (d_y Psi, -d_x Psi), Psi = 0 on the boundary, so -div(phi^-1 grad Psi) = curl u. The roll
centre is the extremum of Psi; omega is the mass-weighted rigid-rotation fit over the roll,
R = {|Psi| >= 0.1 |Psi|_max, phi > 1e-3} (never the whole-cell mean vorticity, which no-slip makes
zero). Positive omega is anticlockwise (x to the right, y up).
"""

import numpy as np
import ufl
from dolfinx import fem
from dolfinx.fem.petsc import LinearProblem
from mpi4py import MPI

from fem_granular.compat import DOLFINX_VERSION
from fem_granular.output.sampling import sample
from fem_granular.scalars import global_scalar


def streamfunction(problem):
    msh = problem.mesh
    V = fem.functionspace(msh, ("Lagrange", problem.case.mesh.velocity_degree))
    s = problem.state
    Psi, t = ufl.TrialFunction(V), ufl.TestFunction(V)
    curl = s.u[1].dx(0) - s.u[0].dx(1)
    a = ufl.inner(ufl.grad(Psi), ufl.grad(t)) / s.phi * problem.dx
    L = curl * t * problem.dx
    msh.topology.create_connectivity(msh.topology.dim - 1, msh.topology.dim)
    from dolfinx import mesh as dmesh

    facets = dmesh.exterior_facet_indices(msh.topology)
    bc = fem.dirichletbc(0.0, fem.locate_dofs_topological(V, msh.topology.dim - 1, facets), V)
    options = {"ksp_type": "preonly", "pc_type": "lu", "pc_factor_mat_solver_type": "mumps"}
    prefix = {"petsc_options_prefix": "vibrocell_psi_"} if DOLFINX_VERSION >= (0, 10) else {}
    psi = LinearProblem(a, L, bcs=[bc], petsc_options=options, **prefix).solve()
    psi.name = "Psi"
    return psi


def _refine_extremum(psi, node, case):
    """The extremum of the Psi polynomial near the extremal node: sampled on a fine local grid
    spanning the neighbouring cells (the node alone resolves the centre only to a cell)."""
    W, H, m = case.cell.width, case.cell.height, case.mesh
    hx = W / m.cells_x
    hy = 3 * m.grading * H / m.cells_y
    xs = np.clip(node[0] + np.linspace(-hx, hx, 41), 0, W)
    ys = np.clip(node[1] + np.linspace(-hy, hy, 41), 0, H)
    X, Y = np.meshgrid(xs, ys)
    values = sample(psi, np.column_stack([X.ravel(), Y.ravel()]))
    i = int(np.nanargmax(np.abs(values)))
    return (float(X.ravel()[i]), float(Y.ravel()[i])), float(values[i])


def roll_diagnostics(problem, psi):
    """Roll centre, angular velocity omega and the streamfunction extremum (collective)."""
    comm = problem.mesh.comm
    V = psi.function_space
    owned = V.dofmap.index_map.size_local
    values = psi.x.array[:owned]
    coords = V.tabulate_dof_coordinates()[:owned, :2]
    local = (np.abs(values).max(), comm.rank) if owned else (-1.0, comm.rank)
    best, where = comm.allreduce(local, op=MPI.MAXLOC)
    node = comm.bcast(coords[np.argmax(np.abs(values))] if comm.rank == where and owned else None, root=where)
    centre, psi_extremum = _refine_extremum(psi, node, problem.case)
    s = problem.state
    x = ufl.SpatialCoordinate(problem.mesh)
    xc = fem.Constant(problem.mesh, float(centre[0]))
    yc = fem.Constant(problem.mesh, float(centre[1]))
    threshold = fem.Constant(problem.mesh, 0.1 * abs(psi_extremum))
    region = ufl.conditional(ufl.And(ufl.ge(abs(psi), threshold), ufl.gt(s.phi, 1e-3)), 1.0, 0.0)
    rx, ry = x[0] - xc, x[1] - yc
    num = fem.form(region * s.phi * (rx * s.u[1] - ry * s.u[0]) * problem.dx)
    den = fem.form(region * s.phi * (rx * rx + ry * ry) * problem.dx)
    area = fem.form(region * problem.dx)
    total = [global_scalar(f) for f in (num, den, area)]
    omega = total[0] / total[1] if total[1] > 0 else 0.0
    return {"omega_roll": float(omega), "roll_centre_x": float(centre[0]), "roll_centre_y": float(centre[1]),
            "psi_extremum": float(psi_extremum), "roll_area": float(total[2])}
