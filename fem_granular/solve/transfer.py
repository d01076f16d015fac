"""Functions carried from one mesh to another (a re-made mesh), and the leaves of a mixed space.

A mixed space is interpolated leaf by leaf (dolfinx interpolates between non-matching meshes only
into spaces that are not mixed); each leaf is a collapsed sub-space with its dofs in the parent.
"""

import numpy as np
from dolfinx import fem


def leaves(V):
    """[(collapsed space, parent dof indices)] of the leaves of V: V itself when it is not mixed
    (a blocked vector space is one leaf with its block size), else its sub-spaces, recursively."""
    if V.num_sub_spaces == 0 or V.dofmap.index_map_bs > 1:
        size = (V.dofmap.index_map.size_local + V.dofmap.index_map.num_ghosts) * V.dofmap.index_map_bs
        return [(V, np.arange(size, dtype=np.int64))]
    out = []
    for i in range(V.num_sub_spaces):
        sub, dofs = V.sub(i).collapse()
        for leaf, inner in leaves(sub):
            out.append((leaf, np.asarray(dofs, dtype=np.int64).reshape(-1)[inner]))  # 0.11: [map], 0.9: map
    return out


class Transfer:
    """Interpolation of Functions of ``V_from`` into ``V_to`` (the same element on another mesh of the
    same domain), the point location done once. A point of the new mesh that no cell of the old one
    holds within ``padding`` gets zero (dolfinx's rule): both meshes must cover the same domain."""

    def __init__(self, V_to, V_from, padding=1e-8):
        msh = V_to.mesh
        self.cells = np.arange(msh.topology.index_map(msh.topology.dim).size_local, dtype=np.int32)
        self.pairs = []
        for (leaf_to, dofs_to), (leaf_from, dofs_from) in zip(leaves(V_to), leaves(V_from), strict=True):
            data = fem.create_interpolation_data(leaf_to, leaf_from, self.cells, padding)
            self.pairs.append((fem.Function(leaf_to), dofs_to, fem.Function(leaf_from), dofs_from, data))

    def __call__(self, f_from, f_to):
        """f_to <- f_from interpolated (every leaf), ghosts updated."""
        for target, dofs_to, source, dofs_from, data in self.pairs:
            source.x.array[:] = f_from.x.array[dofs_from]
            target.interpolate_nonmatching(source, self.cells, data)
            f_to.x.array[dofs_to] = target.x.array
        f_to.x.scatter_forward()
