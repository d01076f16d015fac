"""The collapse domain: a gmsh box [0, W] x [0, Z] (r0 units), fine around the column and along the bed.

Facet tags: AXIS (r = 0), BASE (z = 0), WALL (r = W), TOP (z = Z). Built on rank 0, distributed
by dolfinx. ``meshes/collapse_domain.py`` writes the same mesh to a .msh file for inspection.
"""

import logging

from mpi4py import MPI

from fem_granular.compat import gmsh_model_to_mesh

log = logging.getLogger(__name__)

AXIS, BASE, WALL, TOP = 1, 2, 3, 4
BOUNDARIES = {"axis": AXIS, "bed": BASE, "wall": WALL, "top": TOP}
"""The physical groups' names (in the meshes this module builds and in a mesh.file) and facet tags."""


def build_gmsh_model(gmsh, width, height, h_fine, h_coarse, column_height, band, h_column=None, h_far=None,
                     far_distance=1.0, boxes=None):
    """Add the box and its size fields to the current gmsh model (no meshing): h_fine in the band
    z < band along the bed, h_column (default h_fine) in the column above it, h_coarse elsewhere.

    With h_far > h_coarse the light phase beyond the grains' reach (the column and the band, each
    with its transition layer) coarsens further, linearly to h_far over ``far_distance``.
    ``boxes`` replaces those size fields: (x_min, x_max, y_min, y_max, v_in, v_out, thickness) tuples
    (a mesh that follows the grains, follow.GrainZone.boxes).
    """
    occ = gmsh.model.occ
    occ.addRectangle(0.0, 0.0, 0.0, width, height)
    occ.synchronize()
    surface = gmsh.model.getEntities(2)[0][1]
    tags = {AXIS: [], BASE: [], WALL: [], TOP: []}
    for dim, curve in gmsh.model.getEntities(1):
        x, y, _ = occ.getCenterOfMass(dim, curve)
        if abs(x) < 1e-9:
            tags[AXIS].append(curve)
        elif abs(y) < 1e-9:
            tags[BASE].append(curve)
        elif abs(x - width) < 1e-9:
            tags[WALL].append(curve)
        else:
            tags[TOP].append(curve)
    names = {tag: name for name, tag in BOUNDARIES.items()}
    for tag, curves in tags.items():
        gmsh.model.addPhysicalGroup(1, curves, tag, name=names[tag])
    gmsh.model.addPhysicalGroup(2, [surface], 1, name="domain")

    from fem_granular.scenes.collapse.size import size_boxes

    fields = []

    def box(x_min, x_max, y_min, y_max, inside, outside, thickness):
        f = gmsh.model.mesh.field.add("Box")
        gmsh.model.mesh.field.setNumber(f, "VIn", inside)
        gmsh.model.mesh.field.setNumber(f, "VOut", outside)
        for name, value in (("XMin", x_min), ("XMax", x_max), ("YMin", y_min), ("YMax", y_max)):
            gmsh.model.mesh.field.setNumber(f, name, value)
        gmsh.model.mesh.field.setNumber(f, "Thickness", thickness)
        fields.append(f)

    if boxes is None:
        boxes = [(-1.0, x_max, -1.0, y_max, *rest) for x_max, y_max, *rest in
                 size_boxes(width, height, h_fine, h_coarse, column_height, band, h_column, h_far, far_distance)]
    for region in boxes:
        box(*region)
    smallest = gmsh.model.mesh.field.add("Min")
    gmsh.model.mesh.field.setNumbers(smallest, "FieldsList", fields)
    gmsh.model.mesh.field.setAsBackgroundMesh(smallest)
    for option in ("MeshSizeExtendFromBoundary", "MeshSizeFromPoints", "MeshSizeFromCurvature"):
        gmsh.option.setNumber(f"Mesh.{option}", 0)
    gmsh.option.setNumber("Mesh.Algorithm", 6)  # Frontal-Delaunay: near-equilateral triangles


def case_mesh(case, comm=MPI.COMM_WORLD):
    """(mesh, facet_tags) of a case: its mesh.file, else the built-in box."""
    from fem_granular.mesh_files import load
    from fem_granular.scenes.collapse.size import mesh_sizes

    if case.mesh.file:
        log.info("reading mesh %s", case.mesh.file)
        return load(case.mesh.file, BOUNDARIES, comm)
    return collapse_mesh(**mesh_sizes(case), comm=comm)


def collapse_mesh(width, height, h_fine, h_coarse, column_height, band, h_column=None, h_far=None, far_distance=1.0,
                  boxes=None, comm=MPI.COMM_WORLD):
    """(mesh, facet_tags) of the collapse box (``boxes``: see build_gmsh_model)."""
    import gmsh

    from fem_granular.case.size import describe_size, lu_bytes
    from fem_granular.scenes.collapse.size import dofs_of_cells, estimate_cells

    if boxes is None:  # (a re-made mesh is logged by its maker)
        cells = estimate_cells(width, height, h_fine, h_coarse, column_height, band, h_column, h_far, far_distance)
        dofs = dofs_of_cells(cells)
        log.info("building mesh: %s (gmsh, %.3g x %.3g r0, h = %.3g to %.3g)",
                 describe_size({"cells": cells, "dofs": dofs, "bytes": lu_bytes(dofs, "collapse", comm.size)}),
                 width, height, h_fine, max(h_far or h_coarse, h_coarse))

    initialised = gmsh.isInitialized()
    if not initialised:
        gmsh.initialize(interruptible=False)
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add("collapse")
    if comm.rank == 0:
        build_gmsh_model(gmsh, width, height, h_fine, h_coarse, column_height, band, h_column, h_far, far_distance,
                         boxes)
        gmsh.model.mesh.generate(2)
    msh, _, facets = gmsh_model_to_mesh(gmsh.model, comm, 0, gdim=2)
    gmsh.model.remove()
    if not initialised:
        gmsh.finalize()
    return msh, facets


def write_case_mesh(case, path, comm=MPI.COMM_WORLD):
    """Write the built-in mesh of a case to ``path`` (binary .msh 4.1, named groups): read back as
    ``mesh.file`` it is the very mesh :func:`case_mesh` builds. Returns its number of triangles."""
    from fem_granular.mesh_files import write
    from fem_granular.scenes.collapse.size import mesh_sizes

    def build(gmsh):
        build_gmsh_model(gmsh, **mesh_sizes(case))
        gmsh.model.mesh.generate(2)

    return write(path, build, comm)
