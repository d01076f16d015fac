"""A mesh that follows the grains (``mesh.follow_grains``, docs/collapse.md §4.4).

The built-in mesh is fine over the whole runout path for the whole run. Here the mesh is re-made
with gmsh around the grains as they are: fine (h, or the column's size above the bed band) over a
zone that holds every marker with ``mesh.follow_margin`` cells to spare, and ahead of the front by the
distance the fastest grain covers in ``mesh.follow_every`` steps; outside it the cells grow at the
built-in mesh's rate to its far size. A new mesh is made when a marker comes within two cells of the
zone's edge, or, checked every ``follow_every`` steps, when the zone the grains now need is a fifth
smaller (the fine cells the grains have left). (u, p) are interpolated onto the new mesh at every
time level; the markers carry the grains over unchanged, so the granular volume is kept to round-off.
"""

import logging
import math

import numpy as np

from fem_granular.solve.checkpoint import rows_from_arrays, rows_to_arrays

log = logging.getLogger("fem_granular.collapse")

AHEAD = 1.5
"""Look-ahead of the zone beyond the front: this many times the distance the fastest grain covers in
``follow_every`` steps at the current dt."""
SHRINK = 0.8
"""A new mesh coarsens the old zone when the zone the grains need now is below this fraction of it."""
CLEARANCE = 2.0
"""A marker this many fine cells from the zone's edge asks for a new mesh."""


class GrainZone:
    """Where a re-made mesh is fine: from the bed up to ``top`` over each r bin of width 2h (r0 units;
    -inf where the zone has nothing). ``sizes``: mesh_sizes(case); ``width``: the box's."""

    def __init__(self, top, sizes, width):
        self.sizes = sizes
        self.bin = 2.0 * sizes["h_fine"]
        self.edges = np.arange(0.0, width + self.bin, self.bin)
        # per bin; -inf where the zone has nothing
        self.top = np.full(len(self.edges) - 1, -np.inf) if top is None else np.asarray(top, dtype=float)
        if self.top.shape != (len(self.edges) - 1,):
            raise ValueError(f"a zone of this box has {len(self.edges) - 1} bins, not {self.top.shape}")

    @classmethod
    def around(cls, x, sizes, width, height, margin, ahead=0.0):
        """The zone of markers at ``x`` (n x 2 or 3): over each bin, the highest marker of the bins within
        ``margin``, plus ``margin``, rounded up to a whole cell; beyond the front, the front bin's height for
        ``margin`` + ``ahead`` more; at most the box's ``height``."""
        zone = cls(None, sizes, width)
        h = sizes["h_fine"]
        top = zone.top.copy()
        np.maximum.at(top, zone._bin_of(x[:, 0]), x[:, 1])
        last = np.flatnonzero(np.isfinite(top)).max()
        reach = zone.edges[:-1] <= x[:, 0].max() + margin + ahead
        top[last:][reach[last:]] = max(top[last], 0.0)
        spread = int(math.ceil(margin / zone.bin))
        widened = top.copy()
        for k in range(1, spread + 1):
            widened[:-k] = np.maximum(widened[:-k], top[k:])
            widened[k:] = np.maximum(widened[k:], top[:-k])
        zone.top = np.where(np.isfinite(widened), np.minimum(np.ceil((widened + margin) / h) * h, height), -np.inf)
        return zone

    def _bin_of(self, r):
        return np.clip(np.searchsorted(self.edges, r, side="right") - 1, 0, len(self.edges) - 2)

    def boxes(self):
        """The gmsh Box fields (x_min, x_max, y_min, y_max, v_in, v_out, thickness): runs of bins of one
        height, fine below the bed band and at the column's size above it, each growing to the far size
        at the built-in mesh's rate (size.size_boxes)."""
        s = self.sizes
        h_far = max(s["h_far"] or s["h_coarse"], s["h_coarse"])
        transition = 3 * s["h_coarse"]
        out = []
        for size, low, high in ((s["h_fine"], -1.0, s["band"]), (s["h_column"], s["band"], math.inf)):
            tops = np.minimum(self.top, high)
            start = None
            for i in range(len(tops) + 1):
                current = tops[i] if i < len(tops) else -np.inf
                if start is not None and current != tops[start]:
                    if tops[start] > max(low, 0.0):
                        grading = transition * (h_far - size) / (s["h_coarse"] - size) if size < s["h_coarse"] \
                            else transition
                        x_min = self.edges[start] if start > 0 else -1.0
                        out.append((float(x_min), float(self.edges[i]), low, float(tops[start]), size, h_far, grading))
                    start = None
                if start is None and i < len(tops) and np.isfinite(current):
                    start = i
        return out

    def holds(self, x, clearance):
        """Whether every marker is ``clearance`` below the zone's top in its bin (and inside its r extent)."""
        return bool((x[:, 1] <= self.top[self._bin_of(x[:, 0])] - clearance).all())

    def fine_area(self):
        """The zone's area in units of fine cells (h^2): what its cells cost, roughly."""
        s = self.sizes
        top = np.where(np.isfinite(self.top), np.maximum(self.top, 0.0), 0.0)
        band = np.minimum(top, s["band"])
        column = (top - band) * (s["h_fine"] / s["h_column"]) ** 2
        return float(((band + column) * self.bin).sum() / s["h_fine"] ** 2)


def column_points(a, h, r0=1.0):
    """Points filling the column [0, r0] x [0, a] at spacing h: the zone of the release."""
    R, Z = np.meshgrid(np.linspace(0.0, r0, int(math.ceil(r0 / h)) + 1), np.linspace(0.0, a, int(math.ceil(a / h)) + 1))
    return np.column_stack([R.ravel(), Z.ravel()])


class MeshFollower:
    """When to re-make the mesh, and around what (the case's mesh.follow_* keys)."""

    def __init__(self, case):
        from fem_granular.scenes.collapse.size import mesh_sizes

        self.case = case
        self.sizes = mesh_sizes(case)
        self.width, self.height, _ = case.box()
        self.h = self.sizes["h_fine"]
        self.margin = case.mesh.follow_margin * self.h
        self.every = case.mesh.follow_every
        self.zone = None
        self.checked = 0
        self.rows = []  # meshes.csv: per mesh made, its first step and time, cells, dofs and seconds to make

    def record(self, step, t, problem, seconds):
        """A row of meshes.csv for ``problem``'s mesh (collective); returns its index."""
        cells = problem.mesh.comm.allreduce(problem.mesh.topology.index_map(2).size_local)
        self.rows.append({"step": step, "t": t, "cells": cells, "dofs": problem.dofs, "seconds": seconds})
        return len(self.rows) - 1

    @property
    def remesh_s(self):
        """The seconds spent making meshes after the first."""
        return sum(row["seconds"] for row in self.rows[1:])

    def zone_of(self, x, ahead=0.0):
        return GrainZone.around(x, self.sizes, self.width, self.height, self.margin, ahead)

    def initial_zone(self):
        return self.zone_of(column_points(self.case.physics.aspect_ratio, self.h))

    def due(self, step, x, speed, dt):
        """The zone of a new mesh if one is due after accepted step ``step``, else None."""
        ahead = AHEAD * speed * self.every * dt
        if not self.zone.holds(x, CLEARANCE * self.h):
            return self.zone_of(x, ahead)
        if step - self.checked >= self.every:
            self.checked = step
            candidate = self.zone_of(x, ahead)
            if candidate.fine_area() < SHRINK * self.zone.fine_area():
                return candidate
        return None

    def mesh(self, zone, comm, step=0):
        """(mesh, facet_tags) around ``zone``, which becomes the current one."""
        from fem_granular.scenes.collapse.mesh import collapse_mesh

        msh, facets = collapse_mesh(**self.sizes, boxes=zone.boxes(), comm=comm)
        self.zone, self.checked = zone, step
        return msh, facets

    def state(self):
        return {"follow_top": self.zone.top, "follow_checked": self.checked,
                **{f"mesh.{k}": v for k, v in rows_to_arrays(self.rows).items()}}

    def restore(self, state):
        """The zone and meshes of a checkpoint (a restart re-makes its mesh: gmsh makes the same mesh of the
        same fields)."""
        self.zone = GrainZone(state["follow_top"], self.sizes, self.width)
        self.checked = int(state["follow_checked"])
        self.rows = rows_from_arrays({k[5:]: v for k, v in state.items() if k.startswith("mesh.")})
