"""Lagrangian markers: psi carries the grain volume exactly, and the overfill relaxation undoes a
cluster (psi > 1) without losing volume or touching markers away from it."""

from types import SimpleNamespace

import numpy as np
import pytest
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI

from fem_granular.scalars import global_scalar
from fem_granular.scenes.collapse.forms import Geometry
from fem_granular.scenes.collapse.markers import MarkerInterface, PointEvaluator
from fem_granular.scenes.collapse.problem import ColumnSampler

H = 0.1


def interface(kind, sweeps=20, tolerance=0.2):
    msh = mesh.create_rectangle(MPI.COMM_WORLD, [[0.0, 0.0], [2.0, 2.0]], [20, 20], mesh.CellType.triangle)
    psi = fem.Function(fem.functionspace(msh, ("Lagrange", 1)))
    velocity = fem.Function(fem.functionspace(msh, ("Lagrange", 2, (2,))))
    settings = SimpleNamespace(markers_per_cell=3, overfill_sweeps=sweeps, overfill_tolerance=tolerance)
    geom = Geometry(msh, kind)
    return MarkerInterface(psi, velocity, geom, settings, H), geom


def psi_integral(markers, geom):
    form = fem.form(markers.psi * geom.weight * ufl.dx(domain=markers.mesh))
    return global_scalar(form)


def psi_max(markers):
    owned = markers.psi.function_space.dofmap.index_map.size_local
    return markers.mesh.comm.allreduce(float(markers.psi.x.array[:owned].max()), op=MPI.MAX)


@pytest.mark.parametrize("kind", ["axisymmetric", "planar"])
def test_psi_carries_the_marker_volume_exactly(kind):
    markers, geom = interface(kind)
    markers.seed_column(1.0)
    assert psi_integral(markers, geom) == pytest.approx(markers.total_volume(), rel=1e-12)
    expected = 0.5 if kind == "axisymmetric" else 1.0  # int_0^1 r dr, or the unit square
    assert markers.total_volume() == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("kind", ["axisymmetric", "planar"])
def test_overfill_relaxation_spreads_a_cluster_and_keeps_the_volume(kind):
    markers, geom = interface(kind)
    markers.seed_column(1.0)
    # squeeze the markers of a band near the bed to half their height: psi about 2 there
    band = (markers.x[:, 1] < 0.4) & (markers.x[:, 0] > 0.3)
    markers.x[band, 1] *= 0.5
    far = markers.x[:, 1] > 0.8
    before = markers.x.copy()
    markers.update_psi()
    volume = markers.total_volume()
    squeezed = psi_max(markers)
    assert squeezed > 1.6
    markers.relax_overfill()
    assert markers.relaxation_sweeps > 0
    assert psi_max(markers) < squeezed - 0.4  # the cluster is spread out ...
    assert psi_integral(markers, geom) == pytest.approx(volume, rel=1e-12)  # ... no volume is lost ...
    np.testing.assert_array_equal(markers.x[far], before[far])  # ... and the pile far above is untouched


def test_relaxation_leaves_a_seeded_column_alone():
    """The seeding's own nodal noise (psi up to about 1.13) is below the tolerance: nothing moves."""
    markers, _ = interface("axisymmetric")
    markers.seed_column(1.0)
    before = markers.x.copy()
    markers.relax_overfill()
    assert markers.relaxation_sweeps == 0
    np.testing.assert_array_equal(markers.x, before)


def test_column_sampler_reads_what_function_eval_reads():
    """The sampler's stored P1 weights give Function.eval's values at every grid point (and -inf off
    the mesh), on every rank: the thickness and front diagnostics read psi through it."""
    msh = mesh.create_rectangle(MPI.COMM_WORLD, [[0.0, 0.0], [2.0, 1.5]], [13, 9], mesh.CellType.triangle,
                                diagonal=mesh.DiagonalType.crossed)
    Q = fem.functionspace(msh, ("Lagrange", 1))
    psi = fem.Function(Q)
    psi.interpolate(lambda x: np.sin(3.0 * x[0]) * np.cos(2.0 * x[1]) + x[0] * x[1])
    sampler = ColumnSampler(Q, (2.3, 1.5, 0.0), 0.17)  # the grid runs past the mesh's r = 2
    values = sampler.values(psi)
    assert np.isneginf(values[sampler.r > 2.0 + 1e-9]).all()
    inside = sampler.r <= 2.0
    R, Z = np.meshgrid(sampler.r[inside], sampler.z, indexing="ij")
    points = np.column_stack([R.ravel(), Z.ravel(), np.zeros(R.size)])
    expected = PointEvaluator(msh).values(psi, points)[:, 0].reshape(R.shape)
    assert np.max(np.abs(values[inside] - expected)) < 1e-12
    with pytest.raises(ValueError, match="own P1 space"):
        sampler.values(fem.Function(fem.functionspace(msh, ("Lagrange", 1))))
