"""Size of a vibrocell run from its case alone, before any mesh is built (no dolfinx).

problem.cell_mesh is a structured grid: the 1D column has ``mesh.cells_y`` intervals, the 2D cell
``mesh.cells_x x mesh.cells_y`` quadrilaterals. The unknowns (problem.VibrocellProblem) are the mixed
(l, u, th): l and th Lagrange of degree k - 1, u a gdim-vector of degree k = ``mesh.velocity_degree``.
On the grid a scalar Lagrange space of degree p has (p nx + 1)(p ny + 1) dofs (p ny + 1 in 1D), so
the count below is exact (it is what ``VibrocellProblem.dofs`` reports). A 2D cell also solves its
1D column first (a few hundred dofs, not counted).
"""

from fem_granular.case.size import lu_bytes


def grid_size(dimension, cells_x, cells_y, velocity_degree):
    """(cells, dofs) of the (l, u, th) system on a cells_x x cells_y grid (cells_x unused in 1D)."""
    k = velocity_degree
    if dimension == 1:
        return cells_y, 2 * ((k - 1) * cells_y + 1) + (k * cells_y + 1)
    scalar = lambda p: (p * cells_x + 1) * (p * cells_y + 1)  # noqa: E731
    return cells_x * cells_y, 2 * scalar(k - 1) + 2 * scalar(k)


def estimate_size(case):
    """{'cells', 'dofs', 'bytes', 'keys'} of a vibrocell case (exact cells and dofs; bytes: the MUMPS
    path's peak memory, fem_granular.case.size.lu_bytes). ``keys``: the case keys that set the size."""
    m = case.mesh
    if m.file and case.dimension == 2:  # a user's mesh: its own cells, counted; the dofs as on a grid of as many
        from fem_granular.mesh_files import read_file

        cells = read_file(m.file)[2]
        side = max(int(cells ** 0.5), 1)
        _, dofs = grid_size(2, side, max(cells // side, 1), m.velocity_degree)
        return {"cells": cells, "dofs": dofs, "bytes": lu_bytes(dofs, "vibrocell"), "keys": {"mesh.file": m.file}}
    cells, dofs = grid_size(case.dimension, m.cells_x, m.cells_y, m.velocity_degree)
    keys = {"mesh.cells_x": m.cells_x, "mesh.cells_y": m.cells_y} if case.dimension == 2 else {"mesh.cells_y": m.cells_y}
    keys["mesh.velocity_degree"] = m.velocity_degree
    return {"cells": cells, "dofs": dofs, "bytes": lu_bytes(dofs, "vibrocell"), "keys": keys}
