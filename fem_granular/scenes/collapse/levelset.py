"""Conservative level set psi (Olsson & Kreiss 2005) on P1, r-weighted, mass-exact by construction.

Advection (Crank-Nicolson, conservative Galerkin + SUPG):
    int (psi - psi_n)/dt phi w - int psi_mid u.grad(phi) w + int tau (u.grad phi) R w = 0,
    R = (psi - psi_n)/dt + u.grad(psi_mid),  tau = (4/dt^2 + 4|u|^2/h^2)^(-1/2).
Re-sharpening (one linearly implicit pseudo-step of d psi/d tau + div(psi(1-psi) n) = div(eps (grad psi.n) n)):
    int (psi - psi_0)/dtau phi w - int psi_0 (1 - psi_0) n.grad(phi) w + int eps (grad psi.n)(n.grad phi) w = 0.
Both hold for phi = 1 with no boundary term (u.n = 0 on the walls, psi = 0 at the open top), so the
granular volume int psi w dx changes only by round-off. Both are linear: one KSP solve each
(the shared SNES wrapper with snes_type ksponly).
"""

import numpy as np
import ufl
from dolfinx import fem

from fem_granular.errors import AdmissibilityError
from fem_granular.solve import NonlinearSolver

LINEAR = {"snes_type": "ksponly"}


class ConservativeLevelSet:
    """The level-set implementation of ``interface.Interface``: psi itself is the unknown."""

    def __init__(self, psi, velocity, geom, settings, h, petsc_options=None):
        V = psi.function_space
        self.h = h
        msh = V.mesh
        self.psi = psi
        self.psi_n = fem.Function(V, name="psi_n")
        self.psi_0 = fem.Function(V, name="psi_0")
        self.dt = fem.Constant(msh, 1e-3)
        self.dtau = fem.Constant(msh, 1.0)
        w = geom.weight
        phi = ufl.TestFunction(V)
        h = ufl.CellDiameter(msh)
        dx = ufl.Measure("dx", domain=msh, metadata={"quadrature_degree": 4})
        u = velocity
        options = {**(petsc_options or {}), **LINEAR}

        mid = 0.5 * (psi + self.psi_n)
        F = ((psi - self.psi_n) / self.dt * phi - mid * ufl.dot(u, ufl.grad(phi))) * w * dx
        if settings.supg:
            speed_sq = ufl.dot(u, u)
            tau = (4.0 / self.dt ** 2 + 4.0 * speed_sq / h ** 2) ** -0.5
            residual = (psi - self.psi_n) / self.dt + ufl.dot(u, ufl.grad(mid))
            F += tau * ufl.dot(u, ufl.grad(phi)) * residual * w * dx
        self.advection = NonlinearSolver(F, psi, [], name="collapse_psi_adv_", petsc_options=options)

        grad0 = ufl.grad(self.psi_0)
        normal = grad0 / ufl.sqrt(ufl.dot(grad0, grad0) + 1e-12)
        eps = settings.width * h
        G = ((psi - self.psi_0) / self.dtau * phi
             - self.psi_0 * (1 - self.psi_0) * ufl.dot(normal, ufl.grad(phi))
             + eps * ufl.dot(ufl.grad(psi), normal) * ufl.dot(normal, ufl.grad(phi))) * w * dx
        self.sharpen = NonlinearSolver(G, psi, [], name="collapse_psi_ls_", petsc_options=options)
        self.settings = settings
        self.moved = 0.0  # interface displacement since the last re-sharpening, in cells

    def advect(self, dt, speed_max, h_min, context=None):
        """psi^n -> psi^{n+1} with the current velocity; re-sharpen when it has moved far enough."""
        self.psi_n.x.array[:] = self.psi.x.array
        self.dt.value = dt
        self.advection.solve(context)
        self.moved += speed_max * dt / h_min
        if self.moved >= self.settings.reinit_distance:
            self.resharpen(h_min, context)
            self.moved = 0.0

    def resharpen(self, h_min, context=None):
        self.psi_0.x.array[:] = self.psi.x.array
        self.dtau.value = self.settings.reinit_dtau * h_min
        self.sharpen.solve(context)

    def seed_column(self, a):
        self.column(self.psi, self.settings.width, self.h, a)

    def grain_thickness(self, sample):
        return sample()

    def fraction_beyond(self, front, r, smeared, weight):
        beyond = r > front
        return float(np.sum(smeared[beyond] * weight[beyond]) / max(np.sum(smeared * weight), 1e-300))

    def check(self, row, t, bounds):
        low, high = row["psi_min"], row["psi_max"]
        if low < -0.2 or high > 1.2:
            raise AdmissibilityError(f"level set out of bounds at t = {t:.4g}: psi in [{low:.3g}, {high:.3g}] "
                                     "(allowed [-0.2, 1.2]); the time step is too large for the advection "
                                     "(lower time.dt_max or time.cfl)")

    def state(self):
        return {"moved": self.moved}

    def restore(self, state):
        self.moved = state["moved"]

    @staticmethod
    def column(psi, width_cells, h, a, r0=1.0):
        """Initial psi: a smoothed Heaviside of the signed distance to the column [0, r0] x [0, a]."""
        eps = width_cells * h

        def value(x):
            dr, dz = x[0] - r0, x[1] - a
            outside = np.hypot(np.maximum(dr, 0.0), np.maximum(dz, 0.0))
            inside = np.minimum(np.maximum(dr, dz), 0.0)
            distance = outside + inside
            return 0.5 * (1.0 - np.tanh(distance / (2.0 * eps)))

        psi.interpolate(value)
        psi.x.scatter_forward()
