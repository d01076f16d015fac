"""Size of an incline run from its case alone (no dolfinx): the interval [0, 1] of ``mesh.cells`` cells,
one vector Lagrange space of degree ``mesh.degree`` with a component per field of the model
(problem.InclineProblem: laminar u, n; zero_order u, n, T; first_order u, n, T, e), so
(degree cells + 1) x fields dofs, exactly what ``InclineProblem.dofs`` reports. A turbulent model
also builds the laminar problem (2 fields) on the same mesh: its memory is in lu_bytes' fit.
"""

from fem_granular.case.size import lu_bytes
from fem_granular.scenes.incline.forms import FIELDS


def estimate_size(case):
    """{'cells', 'dofs', 'bytes', 'keys'} of an incline case (exact; bytes from fem_granular.case.size.lu_bytes)."""
    m = case.mesh
    dofs = (m.degree * m.cells + 1) * len(FIELDS[case.physics.model])
    keys = {"mesh.cells": m.cells, "mesh.degree": m.degree, "physics.model": case.physics.model}
    return {"cells": m.cells, "dofs": dofs, "bytes": lu_bytes(dofs, "incline"), "keys": keys}
