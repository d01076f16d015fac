"""Set-up of a vibrocell problem: graded mesh with tagged sides, mixed space (l, u, th) with l, th
the logarithms of phi, Theta or the fields themselves (``numerics``), parameters as Constants,
no-slip conditions, the time history and the SNES solver."""

import logging
import math
from types import SimpleNamespace

import basix.ufl
import numpy as np
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI

from fem_granular.case.size import describe_size, lu_bytes
from fem_granular.scalars import global_dofs, global_scalar
from fem_granular.scenes.vibrocell.closures import CLOSURES
from fem_granular.scenes.vibrocell.forms import BASE, BOUNDARIES, LEFT, RIGHT, TOP, State, physical, residual
from fem_granular.scenes.vibrocell.size import estimate_size
from fem_granular.solve import NonlinearSolver
from fem_granular.solve.stepping import TimeHistory

log = logging.getLogger(__name__)


def case_mesh(case, comm=MPI.COMM_WORLD):
    """(mesh, facet tags) of a case: its mesh.file (a 2D cell), else the built-in grid with its sides tagged."""
    if case.mesh.file and case.dimension == 2:
        from fem_granular.mesh_files import load

        log.info("reading mesh %s", case.mesh.file)
        return load(case.mesh.file, BOUNDARIES, comm)
    msh = cell_mesh(case, comm)
    return msh, side_tags(msh, case)


def write_case_mesh(case, path, comm=MPI.COMM_WORLD):
    """Write the built-in 2D grid of a case to ``path`` (binary .msh 4.1, quadrilaterals, the groups base,
    left, right, top): read back as ``mesh.file`` it is the grid :func:`cell_mesh` builds (the vertices and
    cells alike; dolfinx numbers them the same way). Returns its number of cells."""
    from fem_granular.mesh_files import write

    W, H, m = case.cell.width, case.cell.height, case.mesh
    nx, ny = m.cells_x, m.cells_y
    xs = np.linspace(0.0, W, nx + 1)
    ys = H * (np.linspace(0.0, H, ny + 1) / H) ** m.grading

    def node(i, j):
        return 1 + j * (nx + 1) + i

    def build(gmsh):
        surface = gmsh.model.addDiscreteEntity(2)
        sides = {}
        for name, (ii, jj) in {"base": (range(nx + 1), [0]), "top": (range(nx + 1), [ny]),
                               "left": ([0], range(ny + 1)), "right": ([nx], range(ny + 1))}.items():
            sides[name] = (gmsh.model.addDiscreteEntity(1), [node(i, j) for j in jj for i in ii])
        X, Y = np.meshgrid(xs, ys)
        coords = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)]).ravel()
        gmsh.model.mesh.addNodes(2, surface, list(range(1, X.size + 1)), coords)
        quads = [q for j in range(ny) for i in range(nx)
                 for q in (node(i, j), node(i + 1, j), node(i + 1, j + 1), node(i, j + 1))]  # counter-clockwise
        gmsh.model.mesh.addElementsByType(surface, 3, [], quads)
        for name, (curve, nodes) in sides.items():
            lines = [n for a, b in zip(nodes[:-1], nodes[1:]) for n in (a, b)]
            gmsh.model.mesh.addElementsByType(curve, 1, [], lines)
            gmsh.model.addPhysicalGroup(1, [curve], BOUNDARIES[name], name=name)
        gmsh.model.addPhysicalGroup(2, [surface], 1, name="domain")

    return write(path, build, comm)


def cell_mesh(case, comm=MPI.COMM_WORLD):
    """1D column [0, H] or 2D cell [0, W] x [0, H] (quadrilaterals), graded toward the base."""
    H, W, m = case.cell.height, case.cell.width, case.mesh
    size = estimate_size(case)
    size["bytes"] = lu_bytes(size["dofs"], "vibrocell", comm.size)
    # 1D columns are instantaneous (and every 2D cell builds one first): only 2D grids say so at INFO
    log.log(logging.INFO if case.dimension == 2 else logging.DEBUG, "building mesh: %s (%s)", describe_size(size),
            f"{m.cells_x} x {m.cells_y} quadrilaterals" if case.dimension == 2 else f"{m.cells_y} intervals")
    if case.dimension == 1:
        msh = mesh.create_interval(comm, m.cells_y, [0.0, H])
    else:
        msh = mesh.create_rectangle(comm, [[0.0, 0.0], [W, H]], [m.cells_x, m.cells_y], mesh.CellType.quadrilateral)
    vertical = msh.geometry.dim - 1 if case.dimension == 2 else 0
    x = msh.geometry.x
    x[:, vertical] = H * (x[:, vertical] / H) ** m.grading
    return msh


def side_tags(msh, case):
    tdim = msh.topology.dim
    H, W = case.cell.height, case.cell.width
    if case.dimension == 1:
        sides = {BASE: lambda x: np.isclose(x[0], 0.0), TOP: lambda x: np.isclose(x[0], H)}
    else:
        sides = {BASE: lambda x: np.isclose(x[1], 0.0), TOP: lambda x: np.isclose(x[1], H),
                 LEFT: lambda x: np.isclose(x[0], 0.0), RIGHT: lambda x: np.isclose(x[0], W)}
    facets, values = [], []
    for tag, marker in sides.items():
        found = mesh.locate_entities_boundary(msh, tdim - 1, marker)
        facets.append(found)
        values.append(np.full(found.size, tag, dtype=np.int32))
    facets = np.concatenate(facets)
    values = np.concatenate(values)
    order = np.argsort(facets)
    # a corner vertex (1D: the ends) keeps one tag; in 2D facets are edges and unique per side
    facets, first = np.unique(facets[order], return_index=True)
    return mesh.meshtags(msh, tdim - 1, facets, values[order][first])


class VibrocellProblem:
    """The hydrodynamic system on one mesh with one closure; parameters in Constants."""

    def __init__(self, case, msh=None, comm=MPI.COMM_WORLD, petsc_options=None, sources=None):
        """``sources(problem)`` (manufactured solutions) returns the forcings of ``forms.residual``."""
        self.case = case
        tags = None
        if msh is None:
            msh, tags = case_mesh(case, comm)
        self.mesh = msh
        self.gdim = case.dimension
        self.closure = CLOSURES[case.physics.closure]
        self.log_density = case.numerics.density_unknown == "log"
        self.log_temperature = case.numerics.temperature_unknown == "log"
        cell = self.mesh.basix_cell()
        k = case.mesh.velocity_degree
        P_low = basix.ufl.element("Lagrange", cell, k - 1)
        P_u = basix.ufl.element("Lagrange", cell, k, shape=(self.gdim,))
        self.W = fem.functionspace(self.mesh, basix.ufl.mixed_element([P_low, P_u, P_low]))
        self.w = fem.Function(self.W, name="state")
        self.history = TimeHistory(self.w)

        c = lambda value: fem.Constant(self.mesh, float(value))  # noqa: E731
        b, walls = case.base, case.walls
        self.params = SimpleNamespace(
            e=c(case.physics.restitution), g=c(case.physics.gravity),
            base=SimpleNamespace(type=b.type, V=c(b.V_star), e_b=c(b.e_base), factor=c(b.input_factor),
                                 contact_density=b.contact_density),
            walls=SimpleNamespace(e_left=c(walls.e_wall_left), e_right=c(walls.e_wall_right), loss=walls.loss))

        self.tags = tags if tags is not None else side_tags(self.mesh, case)
        self.dx = ufl.Measure("dx", domain=self.mesh, metadata={"quadrature_degree": 2 * k + 2})
        self._integrals = {}
        self.ds = ufl.Measure("ds", domain=self.mesh, subdomain_data=self.tags,
                              metadata={"quadrature_degree": 2 * k + 2})
        l, u, th = ufl.split(self.w)
        self.state = State(l, u, th, self.log_density, self.log_temperature)
        (_, _, _), (l_n, u_n, th_n), (l_nm1, u_nm1, th_nm1) = self.history.split()
        phi_of = lambda l_k: physical(l_k, self.log_density)  # noqa: E731
        Theta_of = lambda th_k: physical(th_k, self.log_temperature)  # noqa: E731
        previous = {"phi": (phi_of(l), phi_of(l_n), phi_of(l_nm1)), "u": (u, u_n, u_nm1),
                    "Theta": (Theta_of(th), Theta_of(th_n), Theta_of(th_nm1))}
        ddt = lambda name: self.history.ddt(*previous[name])  # noqa: E731
        tests = ufl.TestFunctions(self.W)
        F = residual(self.closure, self.state, tests, ddt, self.params, self.dx, self.ds, self.gdim,
                     sources(self) if sources else None)

        fdim = self.mesh.topology.dim - 1
        V_u, _ = self.W.sub(1).collapse()
        zero_u = fem.Function(V_u)
        boundary = self.tags.find(BASE)
        for tag in (TOP, LEFT, RIGHT):
            boundary = np.concatenate([boundary, self.tags.find(tag)])
        dofs_u = fem.locate_dofs_topological((self.W.sub(1), V_u), fdim, boundary)
        self.bcs = [fem.dirichletbc(zero_u, dofs_u, self.W.sub(1))]
        if b.type == "thermal":
            dofs_th = fem.locate_dofs_topological(self.W.sub(2), fdim, self.tags.find(BASE))
            self.theta_base = fem.Constant(self.mesh, self.temperature_unknown(b.Theta_base))
            self.bcs.append(fem.dirichletbc(self.theta_base, dofs_th, self.W.sub(2)))
        self.solver = NonlinearSolver(F, self.w, self.bcs, name="vibrocell_", petsc_options=petsc_options)
        self.subspaces = [self.W.sub(i).collapse() for i in range(3)]

    # ---- state ---------------------------------------------------------------------------
    def target_mass(self):
        """int phi: N pi/6 in the 2D cell, the column load Phi in the 1D column."""
        return self.case.target_mass

    def mass(self):
        return self.integral("mass", lambda: self.state.phi * self.dx)

    def integral(self, name, integrand):
        """The global value of the form ``integrand()``, compiled on the first call under ``name`` and kept
        (the mass, the diagnostics' and the transient history's scalars: one compilation per problem)."""
        form = self._integrals.get(name)
        if form is None:
            form = self._integrals[name] = fem.form(integrand())
        return global_scalar(form)

    # ---- unknowns <-> fields (NumPy) ----------------------------------------------------------
    def density(self, l):
        """phi from values of the density unknown l."""
        return np.exp(l) if self.log_density else np.asarray(l)

    def temperature(self, th):
        """Theta from values of the temperature unknown th."""
        return np.exp(th) if self.log_temperature else np.asarray(th)

    def density_unknown(self, phi):
        return np.log(phi) if self.log_density else phi

    def temperature_unknown(self, Theta):
        return np.log(Theta) if self.log_temperature else Theta

    def set_state(self, l_of_y, th_of_y):
        """A state at rest with the unknowns l = l_of_y(height), th = th_of_y(height), phi scaled to the
        exact grain count; it becomes the time history too."""
        (V_l, dofs_l), (V_th, dofs_th) = self.subspaces[0], self.subspaces[2]
        height = self.gdim - 1
        self.w.x.array[:] = 0.0
        self.w.x.array[dofs_l] = l_of_y(V_l.tabulate_dof_coordinates()[:, height])
        self.w.x.array[dofs_th] = th_of_y(V_th.tabulate_dof_coordinates()[:, height])
        self.w.x.scatter_forward()
        scale = self.target_mass() / self.mass()
        if self.log_density:
            self.w.x.array[dofs_l] += math.log(scale)
        else:
            self.w.x.array[dofs_l] *= scale
        self.w.x.scatter_forward()
        self.history.store()
        self.history.store()

    def set_atmosphere(self, Theta0):
        """Isothermal atmosphere phi0 exp(-g y/Theta0) at rest (uniform for g = 0), scaled to the grain count."""
        g = self.case.physics.gravity
        # ln phi is written directly, not as log(exp(.)): the same initial state to the last bit
        # (the dilute H = 300 column's pseudo-time path, and its round-off floor, depend on it)
        self.set_state(lambda y: -g * y / Theta0 if self.log_density else np.exp(-g * y / Theta0),
                       lambda y: self.temperature_unknown(Theta0) + 0 * y)

    def set_uniform(self, Theta0):
        """Uniform density at Theta0, at rest, with the exact grain count."""
        self.set_state(lambda y: self.density_unknown(1.0 + 0 * y),
                       lambda y: self.temperature_unknown(Theta0 + 0 * y))

    def field(self, index):
        """A collapsed copy of one component's unknown (0: l, 1: u, 2: th; ``density``/``temperature``
        turn l, th into phi, Theta)."""
        V, dofs = self.subspaces[index]
        f = fem.Function(V)
        f.x.array[:] = self.w.x.array[dofs]
        return f

    @property
    def dofs(self):
        return global_dofs(self.W)
