"""XDMF output that ParaView opens: every field interpolated to P1 (or DG0 as cell data)."""

import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from dolfinx import fem, io
from mpi4py import MPI

from fem_granular.compat import geometry_dofmap, interpolation_points
from fem_granular.output.run_dir import NonFiniteResult, OutputWriteError, no_room


_collectors = []


@contextmanager
def collect_fields():
    """Within it, every XDMF file written leaves its last frame's functions in the yielded dict:
    file stem -> {field name: dolfinx Function (P1 or DG0)} (the Python API's ``Result.fields``)."""
    store = {}
    _collectors.append(store)
    try:
        yield store
    finally:
        _collectors.remove(store)


class FieldWriter:
    """An XDMF file (mesh once, then functions at times ``t``), written collectively by all ranks.

    ``fields`` maps a name to a UFL expression (or Function) of the mesh; each is interpolated into
    P1, or DG0 where ``cell_fields`` names it, before writing, since XDMF holds only those. Vector
    and tensor expressions get a P1/DG0 space of their shape. ``write_s`` accumulates this rank's
    wall time of interpolating and writing.
    """

    def __init__(self, path, mesh, fields, cell_fields=()):
        self.mesh = mesh
        self.write_s = 0.0
        self.stem = Path(path).stem
        geometry = mesh.geometry.x.size + geometry_dofmap(mesh.geometry).size
        self.h5 = Path(path).with_suffix(".h5")
        self._ensure_room(geometry, "(the mesh)")
        self.file = io.XDMFFile(mesh.comm, str(path), "w")
        self.file.write_mesh(mesh)
        spaces = {}
        self.targets = []
        for name, expr in fields.items():
            family = ("DG", 0) if name in cell_fields else ("Lagrange", 1)
            shape = tuple(getattr(expr, "ufl_shape", ()))
            if (family, shape) not in spaces:
                spaces[family, shape] = fem.functionspace(mesh, (*family, shape) if shape else family)
            space = spaces[family, shape]
            target = fem.Function(space, name=name)
            self.targets.append((target, fem.Expression(expr, interpolation_points(space.element))))

    def write(self, t=0.0):
        """Write every field at ``t``; a field with NaN or infinity anywhere raises
        :class:`NonFiniteResult` on every rank before anything of this time is written."""
        t0 = time.perf_counter()
        for target, expression in self.targets:
            target.interpolate(expression)
        local = np.array([np.isfinite(target.x.array).all() for target, _ in self.targets], dtype=np.int32)
        finite = np.empty_like(local)
        self.mesh.comm.Allreduce(local, finite, op=MPI.MIN)
        bad = [target.name for (target, _), ok in zip(self.targets, finite) if not ok]
        if bad:
            raise NonFiniteResult(f"fields.xdmf at t = {t:g}: {', '.join(bad)} not finite")
        self._ensure_room(sum(target.x.array.size for target, _ in self.targets), f"at t = {t:g}")
        for target, _ in self.targets:
            self.file.write_function(target, t)
        for store in _collectors:
            store[self.stem] = {target.name: target for target, _ in self.targets}
        self.write_s += time.perf_counter() - t0

    def _ensure_room(self, values, what):
        """Refuse (OutputWriteError, on every rank) a write of ``values`` numbers (this rank's) that the disk
        or the file size limit has no room for: HDF5 reports a failed write only on stderr, and aborts the
        process when the file is closed."""
        needed = self.mesh.comm.allreduce(values) * 8 * 2 + 2**16  # (float64, with a margin for metadata)
        error = no_room(self.h5, needed) if self.mesh.comm.rank == 0 else None
        error = self.mesh.comm.bcast(error, root=0)
        if error is not None:
            raise OutputWriteError(f"{self.h5.with_suffix('.xdmf').name} {what}: {error}")

    def close(self):
        self.file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
