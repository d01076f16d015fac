"""Global scalars of compiled forms: the one place a local scalar assembly is summed over the ranks; the
owned part of a dof list.

(scifem.assemble_scalar does the same, but needs dolfinx >= 0.10 and a compiled build: not on Debian
trixie's 0.9.)
"""

import numpy as np
from dolfinx import fem


def global_scalar(form):
    """The value of the compiled scalar form ``form`` over the whole mesh (collective)."""
    return form.mesh.comm.allreduce(fem.assemble_scalar(form))


def owned_of(space, dofs):
    """The entries of ``dofs`` (local dof indices of ``space``, e.g. a sub-space's collapse map) that this
    rank owns (ghosts dropped), as an array."""
    dofs = np.asarray(dofs).reshape(-1)
    return dofs[dofs < space.dofmap.index_map.size_local * space.dofmap.index_map_bs]


def global_dofs(space):
    """The number of unknowns of the function space ``space`` over all ranks (blocks counted)."""
    return space.dofmap.index_map.size_global * space.dofmap.index_map_bs
