"""Set-up of the incline problem: mesh, mixed space, parameters as fem.Constant, plane conditions.

Parameters live in ``fem.Constant`` objects, so continuation and figure families change values
without recompiling a form.
"""

from types import SimpleNamespace

import numpy as np
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI

from fem_granular.scalars import global_dofs, global_scalar
from fem_granular.scenes.incline import closures as c
from fem_granular.scenes.incline.case import plane_components
from fem_granular.scenes.incline.forms import FIELDS, Fields, plane_slope_T, surface_slope_T, weak_form
from fem_granular.solve import NonlinearSolver

def interval_mesh(cells, comm=MPI.COMM_WORLD):
    return mesh.create_interval(comm, cells, [0.0, 1.0])


ATOL_PER_CELL = 1e-11
"""The incline's default snes_atol is this times the cell count. A converged solve ends at the round-off
floor of |F|, which grows with the cells: 2.2e-11 to 7e-11 at 200 P2 cells and 8.9e-10 at 2000 in the
bundled cases, about 30 times below this; Newton's last step lands there in any case (2e-7 -> 2.5e-11)."""


def solver_defaults(cells):
    """The incline's SNES tolerances under the case's own options: an absolute tolerance a converged solve
    can meet (the shared default 1e-12 is below the round-off floor, so a converged solve would fail the
    residual test), rtol 1e-12 so that Newton goes on to it."""
    return {"snes_atol": ATOL_PER_CELL * cells, "snes_rtol": 1e-12}


class InclineProblem:
    """One model of the incline system on one mesh: its unknown ``w``, forms and SNES solver.

    ``params``: the case's parameter set (``Physics.parameters()``, floats with the derived sin and cos of
    theta); the forms see it as ``self.p``, the same names as fem.Constant. ``sources`` (optional, name ->
    callable(p, y) returning UFL) are manufactured forcings.
    """

    def __init__(self, msh, model, params, degree=2, petsc_options=None, sources=None, exact_plane=None):
        values = vars(params)
        self.mesh = msh
        self.model = model
        self.names = FIELDS[model]
        self.degree = degree
        self.p = SimpleNamespace(**{k: fem.Constant(msh, float(v)) for k, v in values.items()})
        self.W = fem.functionspace(msh, ("Lagrange", degree, (len(self.names),)))
        self.w = fem.Function(self.W, name="w")
        parts = ufl.split(self.w)
        tests = ufl.split(ufl.TestFunction(self.W))
        self.fields = Fields(**dict(zip(self.names, parts)))
        test_fields = Fields(**dict(zip(self.names, tests)))
        if model == "laminar":
            test_fields.T = 0.0
        self.y = ufl.SpatialCoordinate(msh)[0]
        self.dx = ufl.Measure("dx", domain=msh, metadata={"quadrature_degree": 3 * degree + 2})

        # |G_n| at the plane with T = 0; fixed at set-up (it only scales a block).
        self.n_scale = abs(float(c.normal_stress_slope(c.n_b(params), 0.0, params)))
        forcing = {k: f(self.p, self.y) for k, f in (sources or {}).items()}
        F = weak_form(model, self.fields, test_fields, self.p, self.n_scale, self.dx, forcing)

        plane = mesh.locate_entities_boundary(msh, 0, lambda x: np.isclose(x[0], 0.0))
        self.plane_values = exact_plane or self._plane_values()
        self.bcs = []
        for i, name in enumerate(self.names):
            dofs = fem.locate_dofs_topological(self.W.sub(i), 0, plane)
            self.bcs.append(fem.dirichletbc(self.plane_values[name], dofs, self.W.sub(i)))
        options = {**solver_defaults(msh.topology.index_map(1).size_global), **(petsc_options or {})}
        self.solver = NonlinearSolver(F, self.w, self.bcs, name=f"incline_{model}_", petsc_options=options)
        # Compiled once: the scalar spaces of each field and the boundary-slope functionals of T.
        self.subspaces = [self.W.sub(i).collapse() for i in range(len(self.names))]
        self.slope_forms = None
        if model != "laminar":
            self.slope_forms = tuple(fem.form(g(model, self.fields, self.p, self.y, self.dx))
                                     for g in (plane_slope_T, surface_slope_T))

    def _plane_values(self):
        """Plane conditions (50) as UFL-free Constants kept in step with the parameters."""
        self._plane_constants = {name: fem.Constant(self.mesh, 0.0) for name in self.names}
        self.refresh_plane_values()
        return self._plane_constants

    def refresh_plane_values(self):
        plane = c.plane_conditions(self.parameters())
        for name, const in getattr(self, "_plane_constants", {}).items():
            const.value = plane[name]

    def values(self):
        """The current parameters as a dict of floats."""
        return {k: float(v.value) for k, v in vars(self.p).items()}

    def parameters(self):
        """The current parameter set as floats (the shape ``params`` came in)."""
        return SimpleNamespace(**self.values())

    def set(self, **values):
        """Change parameters (Constants, no recompilation); theta_deg brings its sin and cos along."""
        if "theta_deg" in values:
            values = {**values, **plane_components(values["theta_deg"])}
        for k, v in values.items():
            getattr(self.p, k).value = float(v)
        self.refresh_plane_values()

    def component(self, name):
        """Index of a field in ``w``."""
        return self.names.index(name)

    def set_initial(self, **profiles):
        """Set fields from callables y -> value (numpy); fields not given are left as they are."""
        for name, func in profiles.items():
            sub, dofs = self.subspaces[self.component(name)]
            y = sub.tabulate_dof_coordinates()[:, 0]
            self.w.x.array[dofs] = func(y)
        self.w.x.scatter_forward()

    def solve(self, context=None):
        return self.solver.solve(context)

    def plane_and_surface_slopes(self):
        """(T'(0), T'(1)) from the T equation's boundary fluxes (collective)."""
        return tuple(global_scalar(form) for form in self.slope_forms)

    def save(self):
        return self.w.x.array.copy()

    def restore(self, state):
        self.w.x.array[:] = state
        self.w.x.scatter_forward()

    @property
    def dofs(self):
        return global_dofs(self.W)
