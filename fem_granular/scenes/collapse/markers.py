"""Lagrangian material markers for the granular phase (a particle-in-cell interface).

Why: a diffuse (conservative level-set) interface is 3-4 cells wide, so a spreading front one or
two cells thick is all interface: it is blended with the light phase, loses its weight and strength,
and the re-sharpening smears it into a fog of psi < 1/2 (docs/collapse_study.md). Markers carry the
grains' volume exactly, have no numerical diffusion, and keep a layer one cell thick as grains.

- Seeding: a regular grid of spacing h/n in the column; marker i carries the volume
  V_i = w(r_i) dr dz (w = r axisymmetric, 1 planar), which it keeps.
- Motion: Heun's method with the (u, p) step's velocity, dx/dt = u(x).
- psi on P1: the lumped particle-to-grid map psi_j = sum_i V_i phi_j(x_i) / int phi_j w dx; the
  phi_j sum to one, so int psi w dx = sum_i V_i exactly.
- Overfill relaxation: the Taylor-Hood velocity is divergence free only weakly, so markers can
  drift together (psi > 1) where a falling column hits the bed. Grains cannot pack beyond psi = 1,
  so after each advection the markers of overfull cells are moved down the gradient of the excess
  max(psi - 1, 0) (a few damped sweeps), which restores psi <= 1 locally and keeps every volume.
- Markers are replicated on every rank; each rank evaluates u at the markers inside its own cells
  and an allreduce assembles them, so every rank holds the same positions (serial = parallel).
"""

import numpy as np
import ufl
from dolfinx import fem, geometry, la
from mpi4py import MPI

from fem_granular.compat import geometry_dofmap
from fem_granular.errors import AdmissibilityError


def cell_vertices(msh, cells):
    """(vertices (n, 3, 2), e1, e2, det): the corners of (affine, triangular) local ``cells`` and their edges."""
    vertices = msh.geometry.x[geometry_dofmap(msh.geometry)[cells]][:, :, :2]
    e1, e2 = vertices[:, 1] - vertices[:, 0], vertices[:, 2] - vertices[:, 0]
    return vertices, e1, e2, e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]


def barycentric(msh, cells, xy):
    """Barycentric coordinates of points ``xy`` in local ``cells``: the P1 basis values there, in the
    order of the cell's vertices (which is the order of its P1 dofs)."""
    vertices, e1, e2, det = cell_vertices(msh, cells)
    rhs = xy - vertices[:, 0]
    l1 = (rhs[:, 0] * e2[:, 1] - rhs[:, 1] * e2[:, 0]) / det
    l2 = (e1[:, 0] * rhs[:, 1] - e1[:, 1] * rhs[:, 0]) / det
    return np.column_stack([1.0 - l1 - l2, l1, l2])


class PointEvaluator:
    """Values of a Function at arbitrary points, identical on every rank (each point from one owner)."""

    def __init__(self, msh):
        self.mesh = msh
        tdim = msh.topology.dim
        owned = np.arange(msh.topology.index_map(tdim).size_local, dtype=np.int32)
        self.tree = geometry.bb_tree(msh, tdim, entities=owned)
        self.comm = msh.comm

    def barycentric_gradients(self, cells):
        """Gradients of the three barycentric coordinates in each (affine) cell, shape (n, 3, 2)."""
        _, e1, e2, det = cell_vertices(self.mesh, cells)
        g1 = np.column_stack([e2[:, 1], -e2[:, 0]]) / det[:, None]
        g2 = np.column_stack([-e1[:, 1], e1[:, 0]]) / det[:, None]
        return np.stack([-(g1 + g2), g1, g2], axis=1)

    def locate(self, points, guess=None):
        """(cells, mine, found): the local cell of each point (-1 if not here), whether this rank owns
        it, whether any rank has it. ``guess`` (last cells) spares the tree search for points that stayed."""
        cells = np.full(len(points), -1, dtype=np.int32)
        if guess is not None:
            have = np.flatnonzero(guess >= 0)
            if have.size:
                inside = (barycentric(self.mesh, guess[have], points[have, :2]) >= -1e-10).all(axis=1)
                cells[have[inside]] = guess[have[inside]]
        here = (cells >= 0).astype(np.int8)
        anywhere = np.empty_like(here)
        self.comm.Allreduce(here, anywhere, op=MPI.MAX)
        todo = np.flatnonzero(anywhere == 0)
        if todo.size:
            subset = np.ascontiguousarray(points[todo])
            colliding = geometry.compute_colliding_cells(
                self.mesh, geometry.compute_collisions_points(self.tree, subset), subset)
            offsets, flat = colliding.offsets, colliding.array
            has = np.diff(offsets) > 0
            cells[todo[has]] = flat[offsets[:-1][has]]
        rank = np.where(cells >= 0, self.comm.rank, self.comm.size).astype(np.int32)
        owner = np.empty_like(rank)
        self.comm.Allreduce(rank, owner, op=MPI.MIN)
        return cells, owner == self.comm.rank, owner < self.comm.size

    def values(self, f, points, located=None):
        """f at the points, shape (n, value size); points found nowhere get NaN."""
        cells, mine, found = located if located is not None else self.locate(points)
        size = f.function_space.dofmap.index_map_bs
        local = np.zeros((len(points), size))
        if mine.any():
            local[mine] = f.eval(points[mine], cells[mine]).reshape(-1, size).real
        out = np.empty_like(local)
        self.comm.Allreduce(local, out, op=MPI.SUM)
        out[~found] = np.nan
        return out


class MarkerInterface:
    """Markers for the grains and the P1 indicator psi they define: the markers' implementation of
    ``interface.Interface``. ``width``: the box's, for the thickness bins (default: the mesh's extent)."""

    def __init__(self, psi, velocity, geom, settings, h, width=None):
        self.psi = psi
        self.velocity = velocity  # a collapsed P2 Function, refreshed by the caller before advect()
        self.geom = geom
        self.settings = settings
        self.h = h
        Q = psi.function_space
        msh = Q.mesh
        self.mesh = msh
        self.evaluator = PointEvaluator(msh)
        phi = ufl.TestFunction(Q)
        lumped = fem.assemble_vector(fem.form(phi * geom.weight * ufl.dx(domain=msh)))
        lumped.scatter_reverse(la.InsertMode.add)
        lumped.scatter_forward()
        self.lumped = lumped.array.copy()
        self.axisymmetric = geom.kind == "axisymmetric"
        self.cell_dofs = Q.dofmap.list
        self.bounds = (msh.comm.allreduce(float(msh.geometry.x[:, 0].max()), op=MPI.MAX),
                       msh.comm.allreduce(float(msh.geometry.x[:, 1].max()), op=MPI.MAX))
        self.x = np.zeros((0, 3))
        self.volume = np.zeros(0)
        self.spacing = h
        self.edges = np.arange(0.0, (self.bounds[0] if width is None else width) + h, h)  # thickness bins
        self.bins = 0.5 * (self.edges[1:] + self.edges[:-1])

    def seed_column(self, a, r0=1.0):
        """Markers on a regular grid of spacing h/n in [0, r0] x [0, a] (cell centres of that grid)."""
        n = self.settings.markers_per_cell
        spacing = self.h / n
        nr, nz = max(1, int(round(r0 / spacing))), max(1, int(round(a / spacing)))
        dr, dz = r0 / nr, a / nz
        R, Z = np.meshgrid((np.arange(nr) + 0.5) * dr, (np.arange(nz) + 0.5) * dz, indexing="ij")
        self.x = np.zeros((R.size, 3))
        self.x[:, 0], self.x[:, 1] = R.ravel(), Z.ravel()
        weight = self.x[:, 0] if self.axisymmetric else np.ones(len(self.x))
        self.volume = weight * dr * dz
        self.spacing = spacing
        self.update_psi()

    def _clamp(self, x):
        eps = 1e-9 * self.h
        x[:, 0] = np.clip(x[:, 0], eps, self.bounds[0] - eps)
        x[:, 1] = np.clip(x[:, 1], eps, self.bounds[1] - eps)
        return x

    def _velocity(self, x, located):
        return self.evaluator.values(self.velocity, x, located)[:, :2]

    def advect(self, dt, speed_max, h_min, context=None):
        """Heun step of every marker with the current velocity, then psi from the new positions."""
        located = self.evaluator.locate(self.x, self.cells)
        u0 = self._velocity(self.x, located)
        trial = self.x.copy()
        trial[:, :2] += dt * u0
        trial = self._clamp(trial)
        u1 = self._velocity(trial, self.evaluator.locate(trial, located[0]))
        self.x[:, :2] += 0.5 * dt * (u0 + u1)
        self.x = self._clamp(self.x)
        self.update_psi()
        self.relax_overfill()

    def relax_overfill(self):
        """Move markers of overfull cells down grad(excess), excess = max(psi - 1 - tolerance, 0).

        Each sweep shifts a marker by -h^2 grad(excess)/2, at most h/4, so the excess spreads to
        the neighbouring cells like a damped diffusion acting only where psi is clearly above 1
        (the tolerance stays above the seeding's own +-13 % nodal noise). Volumes are kept.
        """
        sweeps, tolerance = self.settings.overfill_sweeps, self.settings.overfill_tolerance
        comm = self.mesh.comm
        self.relaxation_sweeps = 0
        for _ in range(sweeps):
            excess = np.maximum(self.psi.x.array - 1.0 - tolerance, 0.0)
            owned = self.psi.function_space.dofmap.index_map.size_local
            if comm.allreduce(float(excess[:owned].max(initial=0.0)), op=MPI.MAX) <= 0.0:
                return
            cells, mine, _ = self.evaluator.locate(self.x, self.cells)
            shift = np.zeros((len(self.x), 2))
            if mine.any():
                c = cells[mine]
                gradient = np.einsum("nj,njk->nk", excess[self.cell_dofs[c]], self.evaluator.barycentric_gradients(c))
                step = -0.5 * self.h * self.h * gradient
                length = np.linalg.norm(step, axis=1)
                too_long = length > 0.25 * self.h
                step[too_long] *= (0.25 * self.h / length[too_long])[:, None]
                shift[mine] = step
            total = np.empty_like(shift)
            comm.Allreduce(shift, total, op=MPI.SUM)
            self.x[:, :2] += total
            self.x = self._clamp(self.x)
            self.update_psi()
            self.relaxation_sweeps += 1

    def update_psi(self):
        """psi_j = sum_i V_i phi_j(x_i) / int phi_j w dx (conservative, lumped particle-to-grid)."""
        cells, mine, found = self.evaluator.locate(self.x, getattr(self, "cells", None))
        self.cells = cells
        psi = self.psi
        psi.x.array[:] = 0.0
        if mine.any():
            c = cells[mine]
            bary = barycentric(self.mesh, c, self.x[mine, :2])
            np.add.at(psi.x.array, self.cell_dofs[c], self.volume[mine, None] * bary)
        psi.x.scatter_reverse(la.InsertMode.add)
        owned = psi.function_space.dofmap.index_map.size_local
        psi.x.array[:owned] /= self.lumped[:owned]
        psi.x.scatter_forward()
        self.lost = int((~found).sum())

    def thickness(self, r_edges):
        """Grain thickness per r bin from the markers' own areas (V_i / w(r_i)), identical on every rank."""
        # axisymmetric: the marker's area in the (r, z) plane is V_i / r_i (floored near the axis)
        area = self.volume / (np.maximum(self.x[:, 0], 0.5 * self.spacing) if self.axisymmetric else 1.0)
        index = np.clip(np.searchsorted(r_edges, self.x[:, 0], side="right") - 1, 0, len(r_edges) - 2)
        total = np.bincount(index, weights=area, minlength=len(r_edges) - 1)
        return total / np.diff(r_edges)

    def grain_thickness(self, sample=None):
        """(r, H): the markers' own thickness per bin of width h (psi's profile is not needed)."""
        return self.bins, self.thickness(self.edges)

    def fraction_beyond(self, front, r=None, smeared=None, weight=None):
        return float(self.volume[self.x[:, 0] > front].sum() / self.total_volume())

    def check(self, row, t, bounds):
        if self.lost:
            raise AdmissibilityError(f"{self.lost} markers left the mesh at t = {t:.4g}")
        if row["clamp_deficit"] > bounds.clamp_bound:
            raise AdmissibilityError(
                f"markers clustered at t = {t:.4g}: {100 * row['clamp_deficit']:.2g} % of the granular volume is "
                f"above psi = 1 (max psi {row['psi_max']:.3g}; bound diagnostics.clamp_bound = "
                f"{bounds.clamp_bound:g}), so the flow no longer sees it; the discrete velocity compresses the "
                "grains (lower time.dt_max, refine)")

    def state(self):
        """The markers (replicated on every rank) and the cell each one was last found in, by its
        original (input) cell index from the rank that owns it, so a restart finds the same cells."""
        msh = self.mesh
        comm = msh.comm
        cells = self.cells
        holder = np.where(cells >= 0, comm.rank, comm.size).astype(np.int32)
        owner = np.empty_like(holder)
        comm.Allreduce(holder, owner, op=MPI.MIN)
        mine = (owner == comm.rank) & (cells >= 0)
        local = np.where(mine, msh.topology.original_cell_index[cells], -1).astype(np.int64)
        original = np.empty_like(local)
        comm.Allreduce(local, original, op=MPI.MAX)
        return {"marker_x": self.x, "marker_volume": self.volume, "marker_cell": original,
                "marker_spacing": self.spacing, "markers_lost": self.lost}

    def restore(self, state):
        """The markers of :meth:`state`, their cells looked up again on this rank's part of the mesh."""
        msh = self.mesh
        tdim = msh.topology.dim
        owned = msh.topology.index_map(tdim).size_local
        local_of = np.full(msh.topology.index_map(tdim).size_global, -1, dtype=np.int32)
        local_of[msh.topology.original_cell_index[:owned]] = np.arange(owned, dtype=np.int32)
        original = state["marker_cell"]
        self.x, self.volume = state["marker_x"].copy(), state["marker_volume"].copy()
        self.cells = np.where(original >= 0, local_of[np.maximum(original, 0)], -1).astype(np.int32)
        self.spacing, self.lost = state["marker_spacing"], state["markers_lost"]

    def take(self, other):
        """The markers of ``other`` (another mesh's interface), located afresh here; psi re-made."""
        self.x, self.volume, self.spacing = other.x.copy(), other.volume.copy(), other.spacing
        self.cells = None
        self.update_psi()

    def total_volume(self):
        return float(self.volume.sum())
