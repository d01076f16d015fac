"""The collapse domain: cell sizes where the size fields put them."""

import numpy as np
import pytest
from dolfinx import mesh as dmesh
from mpi4py import MPI

from fem_granular.scenes.collapse.mesh import collapse_mesh

SIZES = {"width": 3.0, "height": 4.5, "h_fine": 0.1, "h_coarse": 0.3, "column_height": 4.0, "band": 1.1}


def _median_edges(msh, regions):
    """Median mean-edge length of the cells whose midpoint (r, z) each region's predicate selects,
    and the global cell count."""
    tdim = msh.topology.dim
    msh.topology.create_connectivity(tdim, 0)
    cells = np.arange(msh.topology.index_map(tdim).size_local, dtype=np.int32)
    vertices = dmesh.entities_to_geometry(msh, tdim, cells, False)
    pts = msh.geometry.x[vertices][:, :, :2]
    edges = np.linalg.norm(pts - np.roll(pts, 1, axis=1), axis=2).mean(axis=1)
    r, z = pts.mean(axis=1).T
    out = {}
    for name, where in regions.items():
        values = MPI.COMM_WORLD.allgather(edges[where(r, z)])
        out[name] = float(np.median(np.concatenate(values)))
    return out, MPI.COMM_WORLD.allreduce(cells.size)


def _cells(msh):
    return MPI.COMM_WORLD.allreduce(msh.topology.index_map(2).size_local)


BAND, TOP = SIZES["band"], SIZES["column_height"]
REGIONS = {"band": lambda r, z: z < BAND - 0.1,
           "column": lambda r, z: (r < 0.9) & (z > BAND + 0.5) & (z < TOP - 0.2),
           "light": lambda r, z: (r > 2.0) & (z > BAND + 1.5)}


@pytest.mark.parametrize("h_column", [None, 0.2])
def test_fine_band_graded_column_coarse_light_phase(h_column):
    msh, _ = collapse_mesh(**SIZES, h_column=h_column)
    sizes, cells = _median_edges(msh, REGIONS)
    expected_column = h_column or SIZES["h_fine"]
    assert sizes["band"] == pytest.approx(SIZES["h_fine"], rel=0.2)
    assert sizes["column"] == pytest.approx(expected_column, rel=0.2)
    assert sizes["light"] == pytest.approx(SIZES["h_coarse"], rel=0.2)
    if h_column:
        assert cells < 0.8 * _cells(collapse_mesh(**SIZES)[0])


def test_light_phase_coarsens_beyond_the_grains_reach():
    """h_far leaves the column, the band and their transition layers as they were, and grows the
    light phase to h_far one far_distance beyond them."""
    sizes = {**SIZES, "width": 8.0, "height": 9.0}
    reach = 1.15 + 3 * SIZES["h_coarse"]  # the column box and its transition layer
    regions = {**REGIONS,
               "transition": lambda r, z: (r > 1.25) & (r < reach - 0.1) & (z > BAND + 0.5) & (z < TOP - 0.2),
               "far": lambda r, z: (r > reach + 1.5) & (z > BAND + 3 * SIZES["h_coarse"] + 1.5)}
    old, old_cells = _median_edges(collapse_mesh(**sizes)[0], regions)
    new, new_cells = _median_edges(collapse_mesh(**sizes, h_far=0.9, far_distance=1.0)[0], regions)
    for name in ("band", "column", "transition"):
        assert new[name] == pytest.approx(old[name], rel=0.1), name
    assert old["far"] == pytest.approx(SIZES["h_coarse"], rel=0.2)
    assert new["far"] == pytest.approx(0.9, rel=0.2)
    assert new_cells < 0.85 * old_cells
