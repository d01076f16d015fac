"""Meshes a user brings: gmsh ``.msh`` files whose named physical groups mark the boundaries a scene needs.

A scene that takes ``mesh.file`` names its boundaries (the collapse: ``axis``, ``bed``, ``wall``,
``top``; the vibrocell cell: ``base``, ``left``, ``right``, ``top``). :func:`check_file` reads the
file's groups before anything is written and refuses (CaseError, exit 2) a file that lacks one, names
one the scene does not know, has no 2D cells or does not span the case's box; :func:`load` builds the
dolfinx mesh with the scene's own facet numbers. The scenes' generators write the same format
(:func:`write`, ``meshes/*.py``), binary, so a file written from a case and read back gives the very
mesh the scene builds in memory.
"""

from pathlib import Path

from mpi4py import MPI

from fem_granular.case import CaseError


def _gmsh():
    import gmsh

    started = not gmsh.isInitialized()
    if started:
        gmsh.initialize(interruptible=False)
    gmsh.option.setNumber("General.Terminal", 0)
    return gmsh, started


def _groups(gmsh):
    """{name: (dim, tag)} of the current model's physical groups (unnamed ones as '#dim:tag')."""
    out = {}
    for dim, tag in gmsh.model.getPhysicalGroups():
        name = gmsh.model.getPhysicalName(dim, tag) or f"#{dim}:{tag}"
        out[name] = (dim, tag)
    return out


def read_file(path):
    """(groups {name: (dim, tag)}, bounding box (x0, y0, x1, y1), number of 2D cells) of a .msh file; raises
    CaseError when gmsh cannot read it. Every rank reads it (a case's size is judged on every rank)."""
    try:
        found = Path(path).is_file()
    except (OSError, ValueError):  # (a NUL byte, a name too long)
        found = False
    if not found:
        raise CaseError(f"mesh.file = {str(path)!r}: no such file")
    path = Path(path)
    gmsh, started = _gmsh()
    try:
        gmsh.model.add("user_mesh")
        try:
            gmsh.merge(str(path))
        except Exception as error:  # gmsh raises a bare Exception with its own message
            raise CaseError(f"mesh.file = {str(path)!r}: gmsh cannot read it ({error})") from None
        groups = _groups(gmsh)
        x0, y0, _, x1, y1, _ = gmsh.model.getBoundingBox(-1, -1)
        types, tags, _ = gmsh.model.mesh.getElements(2)
        cells = sum(len(t) for t in tags)
        gmsh.model.remove()
    finally:
        if started:
            gmsh.finalize()
    return groups, (x0, y0, x1, y1), cells


def check_file(path, boundaries, box, scene):
    """Refuse (CaseError, one line naming every problem) a mesh file that does not fit the scene:
    ``boundaries`` {name: tag} must each be a 1D physical group, no other 1D group may be there, the
    file must hold 2D cells, and its bounding box must be [0, W] x [0, H] = ``box`` (W, H). Returns the
    number of 2D cells."""
    groups, (x0, y0, x1, y1), cells = read_file(path)
    curves = {name for name, (dim, _) in groups.items() if dim == 1}
    problems = [f"no 1D physical group named '{name}'" for name in boundaries if name not in curves]
    problems += [f"a 1D physical group '{name}' the {scene} does not know" for name in sorted(curves - set(boundaries))]
    if not cells:
        problems.append("no 2D cells (triangles or quadrilaterals)")
    width, height = box
    scale = max(width, height)
    if max(abs(x0), abs(y0), abs(x1 - width), abs(y1 - height)) > 1e-9 * scale:
        problems.append(f"it spans [{x0:.6g}, {x1:.6g}] x [{y0:.6g}, {y1:.6g}], the case's box is [0, {width:.6g}] x "
                        f"[0, {height:.6g}]")
    if problems:
        raise CaseError(f"mesh.file = {str(path)!r}: {'; '.join(problems)} (the {scene} needs the 1D groups "
                        f"{', '.join(boundaries)} and one 2D group; `python meshes/{scene}_domain.py CASE` writes "
                        "one to start from)")
    return cells


def load(path, boundaries, comm=MPI.COMM_WORLD):
    """(mesh, facet tags) from a checked mesh file, the facets numbered by ``boundaries`` {name: tag}.
    Read on rank 0 and distributed by dolfinx."""
    from fem_granular.compat import gmsh_model_to_mesh

    gmsh, started = _gmsh()
    try:
        gmsh.model.add("user_mesh")
        if comm.rank == 0:
            gmsh.merge(str(path))
            groups = _groups(gmsh)
            surfaces = [entity for dim, tag in groups.values() if dim == 2
                        for entity in gmsh.model.getEntitiesForPhysicalGroup(dim, tag)]
            curves = {name: list(gmsh.model.getEntitiesForPhysicalGroup(*groups[name])) for name in boundaries}
            gmsh.model.removePhysicalGroups()
            for name, tag in boundaries.items():  # the scene's own numbers, the user's names
                gmsh.model.addPhysicalGroup(1, curves[name], tag, name=name)
            gmsh.model.addPhysicalGroup(2, surfaces or [tag for _, tag in gmsh.model.getEntities(2)], 1,
                                        name="domain")
        msh, _, facets = gmsh_model_to_mesh(gmsh.model, comm, 0, gdim=2)
        gmsh.model.remove()
    finally:
        if started:
            gmsh.finalize()
    return msh, facets


def write(path, build, comm=MPI.COMM_WORLD):
    """Write the model ``build(gmsh)`` makes (meshed, with named groups) to ``path`` as binary .msh 4.1
    (rank 0); returns the number of 2D cells."""
    cells = 0
    if comm.rank == 0:
        gmsh, started = _gmsh()
        try:
            gmsh.model.add("written")
            build(gmsh)
            gmsh.option.setNumber("Mesh.Binary", 1)  # (doubles as they are: the mesh read back is the same)
            gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
            gmsh.write(str(path))
            cells = sum(len(t) for t in gmsh.model.mesh.getElements(2)[1])
            gmsh.model.remove()
        finally:
            if started:
                gmsh.finalize()
    return comm.bcast(cells, root=0)

