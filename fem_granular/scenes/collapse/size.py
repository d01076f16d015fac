"""Size of a collapse run from its case alone, before any mesh is built (no dolfinx, no gmsh).

The gmsh box of ``mesh.py`` is meshed to a size field h(r, z): the minimum of Box fields, each
``VIn`` inside [0, x_max] x [0, y_max] and growing linearly with the distance from the box to
``VOut`` over its ``Thickness`` (gmsh's BoxField). Frontal-Delaunay makes near-equilateral triangles
of edge h, of area sqrt(3)/4 h^2, so the triangle count is about

    cells ~ TRIANGLES_PER_AREA * integral of 1/h(r, z)^2 over the box,

integrated here on a tensor grid refined between the boxes' edges (a few thousand points, a few
milliseconds, whatever the width). TRIANGLES_PER_AREA was fitted to gmsh 4.15's meshes of the 9
bundled cases and 8 variants (mesh.width 3 to 200, h_over_d 0.5 and 1.5, coarse_factor 1, far_factor 8,
planar): 1 300 to 180 000 triangles, each estimated within 2 %. The size field alone is modelled (not
the boundary's own discretisation), so a box only a few cells across can be off by more; the tests
(tests/test_size_guard.py) hold the estimate to a factor 1.5 of the real mesh.

Unknowns: Taylor-Hood (u, p) on P2^2 x P1, the system the MUMPS LU factorises: 2 (V + E) + V with
V ~ cells/2 vertices and E ~ 3 cells/2 edges, so about 4.5 dofs per triangle. psi (P1) and the
DG0 cell fields add about cells/2 + 2 cells more values but no factorisation. Measured: 4.58 to 4.61
dofs per triangle (the boundary's vertices and edges), hence DOFS_PER_CELL = 4.6.

The depth-averaged model (``model: depth_averaged``) is a 1D finite-volume column of
``depth_averaged_cells`` per r0 over its own width (NumPy, no FEM system): its "dofs" are its 2 cells.
"""

import math

import numpy as np

from fem_granular.case.size import lu_bytes
from fem_granular.scenes.collapse.depth_averaged import default_width

# cells per unit of integral(1/h^2): 1/(sqrt(3)/4) = 2.31 for exact equilateral triangles of edge h;
# gmsh's Frontal-Delaunay edges come out slightly short of h (fit over the measured meshes).
TRIANGLES_PER_AREA = 2.39
DOFS_PER_CELL = 4.6  # P2^2 x P1 on triangles: 2 (V + E) + V with V ~ N/2, E ~ 3N/2, plus the boundary


def mesh_sizes(case):
    """Keyword arguments of mesh.build_gmsh_model / collapse_mesh for a case."""
    width, height, band = case.box()
    h = case.mesh.h_over_d * case.physics.d_star
    h_coarse = h * case.mesh.coarse_factor
    return {"width": width, "height": height, "h_fine": h, "h_coarse": h_coarse,
            "h_column": min(h * case.mesh.column_factor, h_coarse), "column_height": case.physics.aspect_ratio,
            "band": band, "h_far": h * case.mesh.far_factor, "far_distance": case.mesh.far_distance}


def size_boxes(width, height, h_fine, h_coarse, column_height, band, h_column=None, h_far=None, far_distance=1.0):
    """The Box fields of mesh.build_gmsh_model as (x_max, y_max, v_in, v_out, thickness) tuples: the column
    and the bed band, each sized to h_coarse over a transition layer and continued at that slope up to
    h_far, and with h_far > h_coarse a box at h_coarse over the grains' reach, then the slow growth."""
    h_far = max(h_far or h_coarse, h_coarse)
    transition = 3 * h_coarse
    boxes = []
    regions = ((min(1.0 + 0.15, width), min(column_height + 0.15, height), h_column or h_fine),
               (width, band, h_fine))
    for x_max, y_max, size in regions:
        grading = transition * (h_far - size) / (h_coarse - size) if size < h_coarse else transition
        boxes.append((x_max, y_max, size, h_far, grading))
        if h_far > h_coarse:
            boxes.append((x_max + transition, y_max + transition, h_coarse, h_far, far_distance))
    return boxes


def _axis(length, edges, per_segment=24):
    """Midpoints and widths of a grid on [0, length] refined between the given breakpoints."""
    points = sorted({0.0, length, *(e for e in edges if 0.0 < e < length)})
    mids, widths = [], []
    for a, b in zip(points[:-1], points[1:]):
        # geometric widths away from a: the size field varies fastest near the boxes
        n = per_segment
        s = np.linspace(0.0, 1.0, n + 1) ** 2 if b - a > 0 else np.zeros(1)
        x = a + (b - a) * s
        mids.append(0.5 * (x[1:] + x[:-1]))
        widths.append(np.diff(x))
    return np.concatenate(mids), np.concatenate(widths)


def estimate_cells(width, height, h_fine, h_coarse, column_height, band, h_column=None, h_far=None,
                   far_distance=1.0):
    """Approximate triangle count of collapse_mesh(**same arguments), without meshing (see the module)."""
    boxes = size_boxes(width, height, h_fine, h_coarse, column_height, band, h_column, h_far, far_distance)
    edges_x = [e for x_max, _, _, _, t in boxes for e in (x_max, x_max + t / 3, x_max + t)]
    edges_y = [e for _, y_max, _, _, t in boxes for e in (y_max, y_max + t / 3, y_max + t)]
    x, wx = _axis(width, edges_x)
    y, wy = _axis(height, edges_y)
    X, Y = np.meshgrid(x, y, indexing="ij")
    h = np.full(X.shape, np.inf)
    for x_max, y_max, v_in, v_out, thickness in boxes:
        dist = np.hypot(np.maximum(X - x_max, 0.0), np.maximum(Y - y_max, 0.0))
        h = np.minimum(h, np.where(dist >= thickness, v_out, v_in + dist / thickness * (v_out - v_in)))
    with np.errstate(over="ignore", invalid="ignore"):
        density = float(np.einsum("i,ij,j->", wx, 1.0 / h ** 2, wy))
    if not math.isfinite(density):  # a box of 1e300 r0: refused by the cell bound, not overflowed
        return 10 ** 30
    return max(int(math.ceil(TRIANGLES_PER_AREA * density)), 2)


def dofs_of_cells(cells):
    """Taylor-Hood (u, p) dofs of a triangle mesh with this many cells."""
    return int(round(DOFS_PER_CELL * cells)) + 3


def estimate_size(case):
    """{'cells', 'dofs', 'bytes', 'keys'} of a collapse case from the case alone (no mesh built).

    cells: gmsh triangles, within 2 % on the measured meshes (a factor 1.5 is the promise);
    dofs: the (u, p) system's; bytes: the peak resident memory of the run, from
    fem_granular.case.size.lu_bytes (the MUMPS path, measured). ``keys``: the case keys that set the size.
    """
    ph, m = case.physics, case.mesh
    if case.model == "depth_averaged":
        a = ph.aspect_ratio
        width = default_width(a, ph.geometry)  # the model's own box, not mesh.width
        cells = int(case.depth_averaged_cells * width)
        return {"cells": cells, "dofs": 2 * cells, "bytes": lu_bytes(0, "collapse"),
                "keys": {"depth_averaged_cells": case.depth_averaged_cells, "physics.aspect_ratio": a}}
    sizes = mesh_sizes(case)
    if m.file:  # a user's mesh: its own triangles, counted (the file is read, not meshed)
        from fem_granular.mesh_files import read_file

        cells = read_file(m.file)[2]
        dofs = dofs_of_cells(cells)
        return {"cells": cells, "dofs": dofs, "bytes": lu_bytes(dofs, "collapse"), "keys": {"mesh.file": m.file}}
    cells = estimate_cells(**sizes)
    dofs = dofs_of_cells(cells)
    keys = {"mesh.width": m.width or f"auto {sizes['width']:.3g}",
            "mesh.height": m.height or f"auto {sizes['height']:.3g}",
            "mesh.h_over_d": m.h_over_d, "mesh.coarse_factor": m.coarse_factor, "physics.d": ph.d,
            "physics.r0": ph.r0}
    return {"cells": cells, "dofs": dofs, "bytes": lu_bytes(dofs, "collapse"), "keys": keys}
