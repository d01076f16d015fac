"""Set-up of a collapse: mesh, Taylor-Hood (u, p), the grain indicator psi, parameters as fem.Constant,
boundary conditions, diagnostics.

Unknowns (dimensionless, docs/collapse.md §1.2): w = (u, p) on P2^2 x P1; psi on P1 (from markers or a level
set). The (u, p) solve sees psi frozen at its last value; psi is advanced after each accepted step
(a staggered scheme, docs/collapse.md §4.3).
"""

from types import SimpleNamespace

import basix.ufl
import numpy as np
import ufl
from dolfinx import fem, geometry
from mpi4py import MPI

from fem_granular.compat import interpolation_points
from fem_granular.scalars import global_dofs, global_scalar, owned_of
from fem_granular.scenes.collapse import forms
from fem_granular.scenes.collapse.deposit import front_radius, volume_radius
from fem_granular.scenes.collapse.interface import make_interface
from fem_granular.scenes.collapse.markers import barycentric
from fem_granular.scenes.collapse.mesh import AXIS, BASE, WALL, case_mesh
from fem_granular.scenes.collapse.rheology import parameter_values, regularised_inertial_number, stop_friction
from fem_granular.scenes.collapse.size import mesh_sizes
from fem_granular.solve import NonlinearSolver
from fem_granular.solve.stepping import TimeHistory
from fem_granular.solve.transfer import Transfer

# Collapse defaults under the case's own options: a transient residual reaches 1e-12 only by luck, and
# rtol 1e-6 moves the a = 8 runout by 1e-6 and its height by 1e-4 of 1e-8's, with 15 % fewer Newton iterations.
SOLVER_DEFAULTS = {"snes_rtol": 1e-6, "snes_atol": 1e-10, "snes_stol": 1e-12, "snes_max_it": 25}
LAGGED_DEFAULTS = {"snes_type": "ksponly"}
"""time.linearisation lagged: the step's equations are linear in (u, p), one LU solve is exact."""


def constants(msh, values):
    """The parameter namespace of the forms: floats become fem.Constant (changeable without recompiling);
    names (law, floor) and the exponents stay as they are."""
    numbers = ("cap_exponent", "floor_exponent")
    return SimpleNamespace(**{k: v if isinstance(v, str) or k in numbers else fem.Constant(msh, float(v))
                              for k, v in values.items()})


class CollapseProblem:
    """One collapse on one mesh: the (u, p) solver with its time history, the interface, the diagnostics."""

    def __init__(self, case, comm=MPI.COMM_WORLD, msh=None, facets=None):
        self.case = case
        ph = case.physics
        if msh is None:
            msh, facets = case_mesh(case, comm)
        self.mesh, self.facets = msh, facets
        self.geom = forms.Geometry(msh, ph.geometry)
        tdim = msh.topology.dim
        cells = np.arange(msh.topology.index_map(tdim).size_local, dtype=np.int32)
        cell_sizes = msh.h(tdim, cells)
        self.h_min = comm.allreduce(float(cell_sizes.min()) if cells.size else np.inf, op=MPI.MIN)
        sizes = mesh_sizes(case)
        self.h_fine = sizes["h_fine"]
        # cells of the far light phase (mesh.far_factor): coarser than its coarse size, with a margin
        D0 = fem.functionspace(msh, ("DG", 0))
        self.far_cells = fem.Function(D0, name="far_cells")
        if sizes["h_far"] > sizes["h_coarse"]:
            self.far_cells.x.array[D0.dofmap.list[cells, 0]] = cell_sizes > 1.5 * sizes["h_coarse"]
            self.far_cells.x.scatter_forward()

        cell = msh.basix_cell()
        P2 = basix.ufl.element("Lagrange", cell, 2, shape=(2,))
        P1 = basix.ufl.element("Lagrange", cell, 1)
        self.W = fem.functionspace(msh, basix.ufl.mixed_element([P2, P1]))
        self.V, self.V_dofs = self.W.sub(0).collapse()
        self.w = fem.Function(self.W, name="w")
        self.history = TimeHistory(self.w)
        self.Q = fem.functionspace(msh, ("Lagrange", 1))
        self.psi = fem.Function(self.Q, name="psi")

        values = parameter_values(ph, case.regularisation)
        values.update(rho_air=case.two_phase.rho_air, eta_air=case.two_phase.eta_air,
                      mu_w=case.base.mu_w, epsilon=case.base.epsilon)
        self.p = constants(msh, values)
        self.mu_static = None
        if ph.stop_length > 0:  # h_stop: mu_s becomes a cell field of the local grain thickness, lagged a step
            self.mu_static = fem.Function(D0, name="mu_static")
            self.mu_static_r = D0.tabulate_dof_coordinates()[:, 0]
            self.p.mu_s = self.mu_static
        u, pr = ufl.split(self.w)
        (u_now, _), (u_n, _), (u_nm1, _) = self.history.split()
        v, q = ufl.TestFunctions(self.W)
        self.u, self.pressure = u, pr
        quadrature = {"quadrature_degree": case.mesh.quadrature_degree}
        dx = ufl.Measure("dx", domain=msh, metadata=quadrature)
        self.dx = dx
        self.eta_g = forms.granular_viscosity(u, pr, self.geom, self.p)
        lagged = None  # "newton": the step's nonlinear equations solved; "lagged": one linear solve per step
        if case.time.linearisation == "lagged":
            lagged = ufl.split(self.history.extrapolated())  # (u*, p*): viscosity, convection, bed friction
        eta_step = self.eta_g if lagged is None else forms.granular_viscosity(*lagged, self.geom, self.p)
        rho = forms.mixture(self.psi, 1.0, self.p.rho_air)
        eta = forms.mixture(self.psi, eta_step, self.p.eta_air)
        gravity = ufl.as_vector((0.0, -1.0))
        F = forms.momentum_residual(u, pr, v, q, self.geom, dx, rho, eta,
                                    ddt_u=self.history.ddt(u_now, u_n, u_nm1), body_force=gravity,
                                    advecting=None if lagged is None else lagged[0])
        ds = ufl.Measure("ds", domain=msh, subdomain_data=facets, metadata=quadrature)
        if case.base.condition == "coulomb":
            F += forms.coulomb_bed(u, pr, v, self.psi, self.geom, ds(BASE), self.p.mu_w, self.p.epsilon,
                                   self.p.p_min, lagged=lagged)
        self.bcs = self._conditions(case.base.condition)
        options = {**SOLVER_DEFAULTS, **(LAGGED_DEFAULTS if lagged else {}), **case.solver.petsc_options}
        self.solver = NonlinearSolver(F, self.w, self.bcs, name="collapse_up_", petsc_options=options)
        self.velocity = fem.Function(self.V, name="velocity")  # u of the last accepted step: moves the interface
        self.interface = make_interface(case, self.psi, self.velocity, self.geom, self.h_fine,
                                        case.solver.petsc_options)
        self.diagnostics = Diagnostics(self)

    def take_state(self, old):
        """Continue ``old``, the same case on another mesh of the box (mesh.follow_grains): (u, p) at every
        time level interpolated onto this mesh, the markers carried over (psi re-made from them, so the
        granular volume is kept to round-off), the diagnostics' running values."""
        transfer = Transfer(self.W, old.W)
        if old.history.u_nm2 is not None:
            self.history.keep_third_level()
        for name in ("u_n", "u_nm1", "u_nm2"):
            source = getattr(old.history, name)
            if source is not None:
                transfer(source, getattr(self.history, name))
        self.w.x.array[:] = self.history.u_n.x.array  # (the last accepted step)
        self.history.steps_kept = old.history.steps_kept
        self.interface.take(old.interface)
        self.diagnostics.volume0, self.diagnostics.Ep0 = old.diagnostics.volume0, old.diagnostics.Ep0
        self.diagnostics.dissipated = old.diagnostics.dissipated
        self.velocity.x.array[:] = self.w.x.array[self.V_dofs]
        self.velocity.x.scatter_forward()
        self.update_static_friction()

    def _conditions(self, base):
        msh, facets = self.mesh, self.facets
        fdim = msh.topology.dim - 1
        msh.topology.create_connectivity(fdim, fdim + 1)
        W0 = self.W.sub(0)
        bcs = []

        def component(i, tag):
            sub = W0.sub(i)
            collapsed, _ = sub.collapse()
            zero = fem.Function(collapsed)
            dofs = fem.locate_dofs_topological((sub, collapsed), fdim, facets.find(tag))
            bcs.append(fem.dirichletbc(zero, dofs, sub))

        component(0, AXIS)  # u_r = 0 on the axis (symmetry plane x = 0 in planar mode)
        component(0, WALL)  # free slip on the far wall
        component(1, BASE)  # no penetration
        if base == "no_slip":
            component(0, BASE)
        return bcs

    def initial_state(self):
        """Column at rest with the hydrostatic pressure of the grains (docs/collapse.md §3.7; p = 0: no yield)."""
        a = self.case.physics.aspect_ratio
        self.interface.seed_column(a)
        self.w.x.array[:] = 0.0
        pressure = fem.Function(self.Q)
        pressure.interpolate(lambda x: np.where(x[0] <= 1.0, np.maximum(a - x[1], 0.0), 0.0))
        self.w.sub(1).interpolate(pressure)
        self.w.x.scatter_forward()
        self.history.store()
        self.history.store()
        self.history.steps_kept = 0
        self.update_static_friction()
        self.diagnostics.start()

    def advance_interface(self, dt, context=None):
        """Move the interface with the velocity of the step just accepted."""
        self.velocity.x.array[:] = self.w.x.array[self.V_dofs]
        self.velocity.x.scatter_forward()
        self.interface.advect(dt, self.speed_max(), self.h_min, context)
        self.update_static_friction()

    def update_static_friction(self):
        """mu_s(H(r)) of the h_stop closure from the current interface (no-op with the local law)."""
        if self.mu_static is None:
            return
        ph = self.case.physics
        r, H = self.diagnostics.grain_thickness()
        self.mu_static.x.array[:] = stop_friction(np.interp(self.mu_static_r, r, H), ph.mu_s, ph.mu_2,
                                                  ph.stop_length * ph.d_star)

    def velocity_dofs(self):
        """The owned dofs of w that hold velocity components."""
        return owned_of(self.W, self.V_dofs)

    def speed_max(self):
        values = self.w.x.array[self.V_dofs].reshape(-1, 2)
        local = float(np.sqrt((values ** 2).sum(axis=1)).max()) if values.size else 0.0
        return self.mesh.comm.allreduce(local, op=MPI.MAX)

    @property
    def dofs(self):
        return global_dofs(self.W)


class Diagnostics:
    """Scalars of the current state: granular volume, energies, front, height, static zone (collective)."""

    def __init__(self, problem):
        self.problem = pb = problem
        geom, psi, u = pb.geom, pb.psi, pb.u
        w = geom.weight
        dx = pb.dx
        core = ufl.conditional(ufl.gt(psi, 0.5), 1.0, 0.0)
        s = forms.clamp01(psi)
        I = regularised_inertial_number(geom.gamma_dot_sq(u), pb.pressure, pb.p)
        eta_mu = pb.eta_g
        forms_ = {
            "volume": psi * w * dx,
            "clamped_volume": s * w * dx,
            "core_volume": core * w * dx,
            "Ek_r": 0.5 * s * u[0] ** 2 * w * dx,
            "Ek_z": 0.5 * s * u[1] ** 2 * w * dx,
            "Ek_core": 0.5 * core * ufl.dot(u, u) * w * dx,
            "Ep": s * geom.z * w * dx,
            "dissipation": 2.0 * forms.mixture(psi, eta_mu, pb.p.eta_air) * geom.strain_product(u, u) * w * dx,
            "ill_posed": core * ufl.conditional(ufl.lt(I, pb.p.I_1N), 1.0, 0.0) * w * dx,
            "capped": core * ufl.conditional(ufl.gt(eta_mu, 0.5 * pb.p.eta_max), 1.0, 0.0) * w * dx,
            "far": s * pb.far_cells * w * dx,
        }
        self.scalar_forms = {k: fem.form(f) for k, f in forms_.items()}
        self.speed_limit = fem.Constant(pb.mesh, 0.0)
        speed = ufl.sqrt(ufl.dot(u, u))
        self.static_form = fem.form(core * ufl.conditional(ufl.lt(speed, self.speed_limit), 1.0, 0.0) * w * dx)
        self.sampler = ColumnSampler(pb.Q, pb.case.box(), pb.h_fine)
        # max |u| over the grains, read at cell midpoints
        D0 = fem.functionspace(pb.mesh, ("DG", 0))
        self.owned = D0.dofmap.index_map.size_local
        self.core_speed = fem.Function(D0)
        self.core_speed_expr = fem.Expression(core * speed, interpolation_points(D0.element))
        self.volume0 = None
        self.Ep0 = None
        self.dissipated = 0.0

    def _scalar(self, name):
        return global_scalar(self.scalar_forms[name])

    def thicknesses(self):
        """(r, core, smeared) on every rank: int H(psi - 1/2) dz and int psi dz along verticals."""
        return self.sampler.thicknesses(self.problem.psi)

    def grain_thickness(self, core=None):
        """(r, H) on every rank: the interface's grain thickness (``core``: psi's (r, core thickness)
        profile when it is already sampled)."""
        return self.problem.interface.grain_thickness(lambda: core if core is not None else self.thicknesses()[:2])

    front = staticmethod(front_radius)

    def start(self):
        self.volume0 = self._scalar("volume")
        self.Ep0 = self._scalar("Ep")
        self.dissipated = 0.0

    def sample(self, dt=0.0):
        """The diagnostics row of the current state (``dt``: the step just taken, for the dissipation)."""
        pb = self.problem
        comm = pb.mesh.comm
        d_star = pb.case.physics.d_star
        values = {k: self._scalar(k) for k in ("volume", "clamped_volume", "core_volume", "Ek_r", "Ek_z", "Ek_core", "Ep",
                                               "dissipation", "ill_posed", "capped", "far")}
        self.dissipated += dt * values["dissipation"]
        self.core_speed.interpolate(self.core_speed_expr)
        local = self.core_speed.x.array[: self.owned]
        u_max = comm.allreduce(float(local.max()) if local.size else 0.0, op=MPI.MAX)
        self.speed_limit.value = 0.05 * u_max
        static = global_scalar(self.static_form)
        r, core, smeared = self.thicknesses()
        threshold = pb.case.diagnostics.front_thickness * d_star
        weight = r if pb.geom.kind == "axisymmetric" else np.ones_like(r)
        r_front, primary = self.grain_thickness((r, core))  # the interface's (the markers' own, not psi's)
        front = self.front(r_front, primary, threshold)
        # outside the front: material the definition leaves out (psi fog, detached grains)
        fog = pb.interface.fraction_beyond(front, r, smeared, weight)
        core_volume = max(values["core_volume"], 1e-300)
        Ek = values["Ek_r"] + values["Ek_z"]
        return {
            "volume": values["volume"], "mass_drift": values["volume"] / self.volume0 - 1.0,
            # grains the momentum equation does not see: psi > 1 is clamped in the blend
            "clamp_deficit": 1.0 - values["clamped_volume"] / values["volume"],
            "Ek_r": values["Ek_r"] / self.Ep0, "Ek_z": values["Ek_z"] / self.Ep0, "Ek": Ek / self.Ep0,
            "Ek_core": values["Ek_core"] / self.Ep0, "Ep": values["Ep"] / self.Ep0,
            "energy_residual": (self.Ep0 - values["Ep"] - Ek - self.dissipated) / self.Ep0,
            "front": front, "runout": front - 1.0,
            "front_half_d": self.front(r_front, primary, 0.5 * threshold),
            "front_two_d": self.front(r_front, primary, 2 * threshold),
            "front_five_d": self.front(r_front, primary, 5 * threshold),
            "front_h0_20": self.front(r_front, primary, 0.05 * pb.case.physics.aspect_ratio),  # 0.05 h0, in r0
            "front_r0_100": self.front(r_front, primary, 0.01),  # 0.01 r0: a threshold fixed in r0, not in d
            "front_volume_99": volume_radius(r_front, primary, 0.99, pb.geom.kind),
            "front_core": self.front(r, core, threshold),
            "front_psi": self.front(r, smeared, threshold),
            "height": float(core.max()), "height_axis": float(core[0]),
            "fog_fraction": fog, "u_max": u_max,
            "static_fraction": static / core_volume,
            "ill_posed_fraction": values["ill_posed"] / core_volume,
            "capped_fraction": values["capped"] / core_volume,
            "far_fraction": values["far"] / values["volume"],
        }


class ColumnSampler:
    """A P1 function (psi) on a fixed grid of vertical lines (r_i, z_j), read where each rank owns the cell.

    The grid's cells and P1 basis values are found once, so a reading is a weighted sum of nodal
    values (what ``Function.eval`` computes, at a fraction of its cost; it ran twice a step).
    The thickness along a line is integrated with the crossing of psi = 1/2 located linearly
    between samples, so it resolves the surface below the sample spacing.
    """

    def __init__(self, space, box, h):
        msh = space.mesh
        width, height, _ = box
        self.r = np.arange(0.0, width + 1e-12, 0.5 * h)
        self.z = np.linspace(0.0, height, int(np.ceil(height / (0.25 * h))) + 1)
        R, Z = np.meshgrid(self.r, self.z, indexing="ij")
        points = np.zeros((R.size, 3))
        points[:, 0], points[:, 1] = R.ravel(), Z.ravel()
        tdim = msh.topology.dim
        owned = np.arange(msh.topology.index_map(tdim).size_local, dtype=np.int32)
        tree = geometry.bb_tree(msh, tdim, entities=owned)
        colliding = geometry.compute_colliding_cells(msh, geometry.compute_collisions_points(tree, points), points)
        offsets = colliding.offsets
        self.found = np.diff(offsets) > 0
        cells = colliding.array[offsets[:-1][self.found]]
        self.space = space
        self.dofs = space.dofmap.list[cells]
        self.weights = barycentric(msh, cells, points[self.found, :2])
        self.comm = msh.comm
        self.shape = R.shape

    def values(self, f):
        """f at every grid point, shape (len(r), len(z)), on every rank."""
        if f.function_space != self.space:
            raise ValueError(f"ColumnSampler reads functions of its own P1 space, not {f.function_space}")
        local = np.full(self.found.size, -np.inf)
        local[self.found] = np.einsum("nk,nk->n", self.weights, f.x.array[self.dofs])
        values = np.empty_like(local)
        self.comm.Allreduce(local, values, op=MPI.MAX)
        return values.reshape(self.shape)

    def thicknesses(self, psi):
        """(r, core, smeared) from one reading of psi: int H(psi - 1/2) dz and int psi dz along each line."""
        v = self.values(psi)
        dz = np.diff(self.z)
        s = np.clip(v, 0.0, 1.0)
        smeared = np.sum(0.5 * (s[:, 1:] + s[:, :-1]) * dz, axis=1)
        s = v - 0.5
        a, b = s[:, :-1], s[:, 1:]
        both = (a > 0) & (b > 0)
        mixed = (a > 0) != (b > 0)
        positive = np.where(a > 0, a, b)
        fraction = np.where(mixed, positive / np.maximum(np.abs(a) + np.abs(b), 1e-300), 0.0)
        return self.r, np.sum((both + fraction) * dz, axis=1), smeared
