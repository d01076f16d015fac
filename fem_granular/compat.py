"""Every difference between dolfinx 0.9 (Debian trixie) and 0.11 (the pinned wheel), and nothing else."""

import dolfinx

DOLFINX_VERSION = tuple(int(part) for part in dolfinx.__version__.split(".")[:2])


def interpolation_points(element):
    """Reference interpolation points of a dolfinx FiniteElement (a method in 0.9, a property in 0.11)."""
    points = element.interpolation_points
    return points() if callable(points) else points


def geometry_dofmap(geometry):
    """The cell -> geometry node map (``dofmap`` in 0.9, ``dofmaps[0]`` in 0.11, where ``dofmap`` is deprecated)."""
    maps = getattr(geometry, "dofmaps", None)
    return maps[0] if maps is not None and not callable(maps) else geometry.dofmap


def gmsh_model_to_mesh(model, comm, rank, gdim):
    """(mesh, cell_tags, facet_tags) from a gmsh model (``io.gmshio`` in 0.9, ``io.gmsh`` in 0.11)."""
    if DOLFINX_VERSION >= (0, 10):
        from dolfinx.io import gmsh as gmsh_io
    else:
        from dolfinx.io import gmshio as gmsh_io
    return tuple(gmsh_io.model_to_mesh(model, comm, rank, gdim=gdim)[:3])


def petsc_option_used(name):
    """Whether PETSc read option ``name`` (full name, without the dash) from its database; None where
    petsc4py cannot tell (``Options.used`` is in petsc4py 3.25, not in Debian trixie's 3.22)."""
    from petsc4py import PETSc

    db = PETSc.Options()
    return db.used(name) if hasattr(db, "used") else None
