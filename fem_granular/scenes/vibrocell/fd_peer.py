"""An explicit finite-volume time-marching solver of the vibrocell equations: the benchmark's peer.

The same model as ``forms.residual`` (mass, momentum and granular energy, docs/vibrocell.md §3.1; the
closures of ``closures.CLOSURES``; the boundary laws of ``boundary``: vibrating base input J_in,
side-wall losses D_w, zero-flux lid, no slip everywhere), discretised the way the seed describes
its own solver: a uniform grid, second-order central differences, forward Euler with an adaptive
step from a stability bound, marched until the state stops changing. NumPy, fully vectorised,
serial.

Grid (MAC, staggered). ``nx`` x ``ny`` cells of size hx = W/nx, hy = H/ny. phi and Theta live at
cell centres (arrays (ny, nx)), the x velocity U on the vertical faces (ny, nx + 1), the y velocity
V on the horizontal faces (ny + 1, nx). No slip: the normal velocity is zero on the boundary faces;
the tangential one is zero on the wall through a mirrored ghost value (-U, -V). The 1D column
(``dimension`` 1) is the same code with one column, no U and no side walls.

Discrete equations (c: cell centre, f: face, k: cell corner)

    mass      d phi/dt = -div F,  F = phi_f u_f,  phi_f from MUSCL with van Leer's limiter
              (second order away from extrema, positive for Courant numbers below 1/2). The
              update is a difference of face fluxes and every boundary flux is zero, so
              sum(phi) hx hy is constant to round-off (the test checks it).
    momentum  phi_f (du/dt + u . grad u) = -grad p + div tau - phi_f g e_y,   u at its faces;
              tau = eta (grad u + grad u^T - 2/3 div u I) + lambda_b div u I; tau_xx, tau_yy at
              centres, tau_xy at corners (eta averaged from the adjacent cells); u . grad u central.
              The hydrostatic balance (p_c - p_c')/hy = -(phi_c + phi_c')/2 has an x-independent
              discrete solution, so elastic walls give no spurious roll.
    energy    3/2 phi_c (dTheta/dt + u . grad Theta) = -div q - p div u + tau : grad u - Gamma,
              q_f = -kappa_f dTheta/dn - mu_f d ln(phi)/dn (coefficients averaged to the face);
              3/2 phi u . grad Theta = 3/2 [div(F Theta_f) - Theta_c div F] (the mass flux's own
              advective form); tau : grad u from centres (normal parts) and corners (shear part,
              averaged to the centre).
    boundary  base face: q_y = J_in; lid: q_y = 0; left: q_x = -D_left; right: q_x = +D_right,
              with phi and Theta extrapolated to the wall log-linearly from the first two cells
              (f_wall = f_0^(3/2) f_1^(-1/2): second order, positive): the seed's "off-centre
              differences at the boundaries".

Time step (forward Euler, "first-order adaptive steps"). Per cell,

    1/dt_c = (|u| + c) (1/hx + 1/hy) + 2 max(nu, chi) (1/hx^2 + 1/hy^2) + Gamma/(Theta phi_cap)
             (+ the base and wall flux stiffness on the first cells)

with the adiabatic sound speed c^2 = dp/dphi + (p/Theta)^2 Theta/(3/2 phi^2), the momentum
diffusivity nu = (4/3 eta + lambda_b)/phi_cap and the thermal one chi = kappa/(3/2 phi_cap);
dt = cfl min(dt_c), at most dt_max. In the dilute top (phi ~ 1e-5 at the lid of the calibrated
cases) the thermal diffusivity kappa/(3/2 phi) is ~1e4, so the diffusive bound dt ~ phi h^2/kappa
governs by orders of magnitude; the acoustic Courant bound is never the active one.

``capacity_floor`` (default 0: physical time). phi_cap = max(phi, capacity_floor) replaces phi in
the *time-derivative* coefficients of momentum and energy only (not in the mass equation, so the
grain count stays exact). That is local pseudo-time in the near-vacuum: it changes the transient,
not the steady state (the steady discrete equations do not contain phi_cap), and lifts the
diffusive bound of the dilute top. It is offered as the stronger peer; the physical-time marcher
is what "time-marching to steady state" means literally.

Floors. phi needs none (MUSCL keeps it positive). Theta is kept >= ``theta_floor`` (1e-10; an
activation is counted in ``FDResult.theta_floor_hits`` and is zero in every run reported).

Steady state. Every ``check_every`` steps the change since the last check is measured:
r = max(|d phi|_inf/|phi|_inf, |d Theta/Theta|_inf, |d u|_inf/u_s) / (elapsed time), with
u_s = max(|u|_inf, 1e-2 sqrt(max Theta)) in 2D (the roll speed is an output) and sqrt(max Theta) in
1D (u = 0 at steady state and no output: a Mach number change), the Theta and u norms over the continuum region
phi > ``monitor`` (1e-3, where the benchmark measures errors). Above it (phi ~ 1e-5 at the lid,
Knudsen number >> 1) the gas relaxes at its collision frequency, p/eta ~ 4e-4 in the calibrated
cases, i.e. over thousands of time units: a physical slow mode of the model that only time
marching has to wait for, irrelevant to the profiles where phi > 1e-3. Marching stops when
r < ``tol`` (relative change per unit time), at ``t_max``, or after ``max_wall`` seconds
(``FDResult.converged`` tells which).

Outputs: Theta and phi along the centre line and at both walls, the base temperature, the peak
packing, the grain count, and in 2D the roll (``roll``): mass streamfunction by line integration of
the discrete mass flux (Psi = 0 on the base, Psi_(j+1) = Psi_j + F_x hy; path independent where
div F = 0), its extremum as the centre (refined by a parabola through the neighbouring corners in x
and in y, as roll.py refines it on the Psi polynomial), omega = sum_R phi (r x u) / sum_R phi |r|^2 over
R = {|Psi| >= 0.1 |Psi|_max, phi > 1e-3}, as in ``roll.roll_diagnostics``.
"""

import math
import time
from dataclasses import dataclass, field

import numpy as np

from fem_granular.scenes.vibrocell import boundary
from fem_granular.scenes.vibrocell.closures import CLOSURES


@dataclass
class FDResult:
    """What a marched run produced (arrays at cell centres; y the cell-centre heights)."""

    nx: int
    ny: int
    converged: bool
    reason: str
    steps: int
    t: float
    wall_s: float
    rate: float
    dt_last: float
    dt_limit: str
    tol: float
    mass: float
    mass_initial: float
    target_mass: float
    theta_floor_hits: int
    y: np.ndarray
    x: np.ndarray
    phi: np.ndarray
    Theta: np.ndarray
    U: np.ndarray
    V: np.ndarray
    profiles: dict = field(default_factory=dict)
    Theta_base: float = float("nan")
    phi_peak: float = float("nan")
    roll: dict | None = None
    history: list = field(default_factory=list)

    def t_steady_estimate(self, tol):
        """The time at which the change rate would reach ``tol``: this run's own time if it did, else an
        exponential fit of the rate over the second half of the history (nan if it is not decaying)."""
        if self.converged:
            return self.t
        h = [r for r in self.history if r["t"] >= 0.5 * self.t]
        if len(h) < 3:
            return float("nan")
        t = np.array([r["t"] for r in h])
        lr = np.log([r["rate"] for r in h])
        slope = np.polyfit(t, lr, 1)[0]
        if slope >= 0:
            return float("nan")
        return float(self.t + (lr[-1] - math.log(tol)) / -slope)

    @property
    def mass_error(self):
        return abs(self.mass - self.mass_initial) / self.mass_initial


def _van_leer(a, b):
    """Limited slope of two one-sided differences (0 at extrema)."""
    prod = a * b
    return np.where(prod > 0, 2 * prod / np.where(prod > 0, a + b, 1.0), 0.0)


def _muscl_faces(f, vel, axis):
    """Upwind-biased face values of the cell field ``f`` on the interior faces along ``axis``
    (shape: one fewer than f along axis), MUSCL with van Leer's limiter; first order next to the
    boundary. ``vel`` holds the face velocities there (same shape)."""
    f = np.moveaxis(f, axis, 0)
    vel = np.moveaxis(vel, axis, 0)
    d = np.diff(f, axis=0)                     # d[k] = f[k+1] - f[k], faces k+1/2
    slope = np.zeros_like(f)
    slope[1:-1] = _van_leer(d[:-1], d[1:])     # limited slope per cell
    left = f[:-1] + 0.5 * slope[:-1]           # from the cell below/left of the face
    right = f[1:] - 0.5 * slope[1:]
    out = np.where(vel > 0, left, right)
    return np.moveaxis(out, 0, axis)


def _parabola_offset(line, k):
    """Sub-grid position (in cells, within +-1/2) of the extremum of the parabola through line[k-1:k+2]."""
    if k == 0 or k == len(line) - 1:
        return 0.0
    a, b, c = line[k - 1], line[k], line[k + 1]
    curvature = a - 2 * b + c
    return float(np.clip(0.5 * (a - c) / curvature, -0.5, 0.5)) if curvature != 0 else 0.0


def _wall_value(f0, f1):
    """Log-linear extrapolation to the wall from the first two cell centres: f0^1.5 / f1^0.5."""
    return f0 * np.sqrt(f0 / f1)


class FDPeer:
    """The explicit marcher on one grid for one vibrocell case (any closure, 1D or 2D)."""

    def __init__(self, case, nx, ny, cfl=0.5, capacity_floor=0.0, theta_floor=1e-10, dt_max=0.5):
        self.case = case
        self.dim = case.dimension
        self.nx = 1 if self.dim == 1 else int(nx)
        self.ny = int(ny)
        self.H, self.W = case.cell.height, case.cell.width
        self.hy = self.H / self.ny
        self.hx = self.W / self.nx if self.dim == 2 else 1.0
        self.closure = CLOSURES[case.physics.closure]
        self.e = case.physics.restitution
        self.g = case.physics.gravity
        self.base = case.base
        self.walls = case.walls
        self.cfl = cfl
        self.capacity_floor = capacity_floor
        self.theta_floor = theta_floor
        self.dt_max = dt_max
        self.y = (np.arange(self.ny) + 0.5) * self.hy
        self.x = (np.arange(self.nx) + 0.5) * self.hx if self.dim == 2 else np.array([0.5 * self.W])
        if self.base.type not in ("vibrating", "seed_literal", "adiabatic"):
            raise ValueError(f"fd_peer: base type {self.base.type!r} is not supported (a thermal base is a "
                             "Dirichlet condition; the peer implements the flux laws)")
        self.cell_area = self.hx * self.hy if self.dim == 2 else self.hy

    # ---- set-up ---------------------------------------------------------------------------
    def target_mass(self):
        return self.case.target_mass

    def atmosphere(self, Theta0):
        """The FEM's initial state: isothermal atmosphere at rest, scaled to the grain count."""
        phi = np.exp(-self.g * self.y / Theta0)[:, None] * np.ones((1, self.nx))
        phi *= self.target_mass() / (phi.sum() * self.cell_area)
        T = np.full_like(phi, Theta0)
        U = np.zeros((self.ny, self.nx + 1))
        V = np.zeros((self.ny + 1, self.nx))
        return phi, U, V, T

    # ---- boundary laws --------------------------------------------------------------------
    def _base_flux(self, phi_b, T_b):
        b = self.base
        p = self.closure.pressure(phi_b, T_b, self.e)
        if b.type == "vibrating":
            return boundary.vibrating_base_input(p, phi_b, T_b, b.V_star, b.e_base, b.contact_density, b.input_factor)
        if b.type == "seed_literal":
            return boundary.seed_literal_base_input(p, T_b, b.e_base)
        return 0.0 * phi_b

    # ---- right-hand side and stable step --------------------------------------------------
    def rates(self, phi, U, V, T, want_dt=True):
        """Time derivatives (dphi, dU, dV, dT) and the stable step with its limiting cause."""
        cl, e, hx, hy, dim = self.closure, self.e, self.hx, self.hy, self.dim
        ny, nx = phi.shape
        p = cl.pressure(phi, T, e)
        eta = cl.shear_viscosity(phi, T, e)
        lam = cl.bulk_viscosity(phi, T, e)
        kap = cl.conductivity(phi, T, e)
        mu = cl.mu_coefficient(phi, T, e)
        Gam = cl.dissipation(phi, T, e)
        lnphi = np.log(phi)
        cap = np.maximum(phi, self.capacity_floor) if self.capacity_floor > 0 else phi

        # velocity gradients at centres and corners (ghost mirror for no slip)
        dvdy = (V[1:] - V[:-1]) / hy
        if dim == 2:
            dudx = (U[:, 1:] - U[:, :-1]) / hx
            dudy_k = np.empty((ny + 1, nx + 1))
            dudy_k[1:-1] = (U[1:] - U[:-1]) / hy
            dudy_k[0] = 2 * U[0] / hy
            dudy_k[-1] = -2 * U[-1] / hy
            dvdx_k = np.empty((ny + 1, nx + 1))
            dvdx_k[:, 1:-1] = (V[:, 1:] - V[:, :-1]) / hx
            dvdx_k[:, 0] = 2 * V[:, 0] / hx
            dvdx_k[:, -1] = -2 * V[:, -1] / hx
            eta_pad = np.pad(eta, 1, mode="edge")
            eta_k = 0.25 * (eta_pad[1:, 1:] + eta_pad[:-1, 1:] + eta_pad[1:, :-1] + eta_pad[:-1, :-1])
            shear_k = dudy_k + dvdx_k
            txy = eta_k * shear_k
        else:
            dudx = np.zeros_like(phi)
        div = dudx + dvdy
        bulk = (lam - 2.0 / 3.0 * eta) * div
        tyy = 2 * eta * dvdy + bulk

        # mass fluxes
        Fy = np.zeros((ny + 1, nx))
        Vi = V[1:-1]
        Fy[1:-1] = _muscl_faces(phi, Vi, 0) * Vi
        dphi = -(Fy[1:] - Fy[:-1]) / hy
        if dim == 2:
            Fx = np.zeros((ny, nx + 1))
            Ui = U[:, 1:-1]
            Fx[:, 1:-1] = _muscl_faces(phi, Ui, 1) * Ui
            dphi -= (Fx[:, 1:] - Fx[:, :-1]) / hx

        # y momentum on the interior horizontal faces
        rho_y = 0.5 * (phi[1:] + phi[:-1])
        cap_y = 0.5 * (cap[1:] + cap[:-1]) if cap is not phi else rho_y
        force_y = -(p[1:] - p[:-1]) / hy + (tyy[1:] - tyy[:-1]) / hy - rho_y * self.g
        adv_y = Vi * (V[2:] - V[:-2]) / (2 * hy)
        if dim == 2:
            force_y += (txy[1:-1, 1:] - txy[1:-1, :-1]) / hx
            U_at_y = 0.25 * (U[1:, 1:] + U[1:, :-1] + U[:-1, 1:] + U[:-1, :-1])
            Vpad = np.concatenate([-Vi[:, :1], Vi, -Vi[:, -1:]], axis=1)
            adv_y = adv_y + U_at_y * (Vpad[:, 2:] - Vpad[:, :-2]) / (2 * hx)
        dV = np.zeros_like(V)
        dV[1:-1] = (force_y - rho_y * adv_y) / cap_y

        dU = np.zeros_like(U)
        if dim == 2:
            txx = 2 * eta * dudx + bulk
            rho_x = 0.5 * (phi[:, 1:] + phi[:, :-1])
            cap_x = 0.5 * (cap[:, 1:] + cap[:, :-1]) if cap is not phi else rho_x
            force_x = (-(p[:, 1:] - p[:, :-1]) + (txx[:, 1:] - txx[:, :-1])) / hx + (txy[1:, 1:-1] - txy[:-1, 1:-1]) / hy
            V_at_x = 0.25 * (V[1:, 1:] + V[1:, :-1] + V[:-1, 1:] + V[:-1, :-1])
            Upad = np.concatenate([-Ui[:1], Ui, -Ui[-1:]], axis=0)
            adv_x = Ui * (U[:, 2:] - U[:, :-2]) / (2 * hx) + V_at_x * (Upad[2:] - Upad[:-2]) / (2 * hy)
            dU[:, 1:-1] = (force_x - rho_x * adv_x) / cap_x

        # energy: heat fluxes on faces, boundary laws, work, dissipation, advection
        qy = np.zeros((ny + 1, nx))
        qy[1:-1] = (-0.5 * (kap[1:] + kap[:-1]) * (T[1:] - T[:-1])
                    - 0.5 * (mu[1:] + mu[:-1]) * (lnphi[1:] - lnphi[:-1])) / hy
        phi_b, T_b = _wall_value(phi[0], phi[1]), _wall_value(T[0], T[1])
        J = self._base_flux(phi_b, T_b)
        qy[0] = J
        div_q = (qy[1:] - qy[:-1]) / hy
        heating = -p * div + tyy * dvdy
        Ty_f = 0.5 * (T[1:] + T[:-1])
        adv_T = np.zeros_like(T)
        adv_T[:-1] += Fy[1:-1] * (Ty_f - T[:-1]) / hy
        adv_T[1:] -= Fy[1:-1] * (Ty_f - T[1:]) / hy
        if dim == 2:
            qx = np.zeros((ny, nx + 1))
            qx[:, 1:-1] = (-0.5 * (kap[:, 1:] + kap[:, :-1]) * (T[:, 1:] - T[:, :-1])
                           - 0.5 * (mu[:, 1:] + mu[:, :-1]) * (lnphi[:, 1:] - lnphi[:, :-1])) / hx
            phi_L, T_L = _wall_value(phi[:, 0], phi[:, 1]), _wall_value(T[:, 0], T[:, 1])
            phi_R, T_R = _wall_value(phi[:, -1], phi[:, -2]), _wall_value(T[:, -1], T[:, -2])
            D_L = boundary.wall_loss(self.closure.pressure(phi_L, T_L, e), T_L, self.walls.e_wall_left,
                                     self.walls.loss)
            D_R = boundary.wall_loss(self.closure.pressure(phi_R, T_R, e), T_R, self.walls.e_wall_right,
                                     self.walls.loss)
            qx[:, 0] = -D_L
            qx[:, -1] = D_R
            div_q = div_q + (qx[:, 1:] - qx[:, :-1]) / hx
            heating = heating + txx * dudx
            sk = eta_k * shear_k * shear_k
            heating = heating + 0.25 * (sk[1:, 1:] + sk[:-1, 1:] + sk[1:, :-1] + sk[:-1, :-1])
            Tx_f = 0.5 * (T[:, 1:] + T[:, :-1])
            Fxi = Fx[:, 1:-1]
            adv_T[:, :-1] += Fxi * (Tx_f - T[:, :-1]) / hx
            adv_T[:, 1:] -= Fxi * (Tx_f - T[:, 1:]) / hx
        dT = (-div_q + heating - Gam - 1.5 * adv_T) / (1.5 * cap)

        if not want_dt:
            return dphi, dU, dV, dT, None, None
        # stability bound
        eps = 1e-6
        dpdphi = (cl.pressure(phi * (1 + eps), T, e) - p) / (eps * phi)
        c2 = dpdphi + (p / T) ** 2 * T / (1.5 * phi * phi)
        speed = np.sqrt(np.maximum(c2, 0.0)) + 0.5 * np.abs(V[1:] + V[:-1])
        inv_h = 1 / hy + (1 / hx if dim == 2 else 0.0)
        inv_h2 = 1 / hy**2 + (1 / hx**2 if dim == 2 else 0.0)
        r_acoustic = speed * inv_h
        if dim == 2:
            r_acoustic += 0.5 * np.abs(U[:, 1:] + U[:, :-1]) * inv_h
        nu = (4.0 / 3.0 * eta + lam) / cap
        chi = kap / (1.5 * cap)
        r_visc = 2 * nu * inv_h2
        r_heat = 2 * chi * inv_h2
        r_source = Gam / (T * cap)
        r_bnd = np.zeros_like(T)
        r_bnd[0] += 1.5 * np.abs(J) / (2 * T_b) / (hy * 1.5 * cap[0])
        if dim == 2:
            r_bnd[:, 0] += 1.5 * 1.5 * D_L / T_L / (hx * 1.5 * cap[:, 0])
            r_bnd[:, -1] += 1.5 * 1.5 * D_R / T_R / (hx * 1.5 * cap[:, -1])
        total = r_acoustic + np.maximum(r_visc, r_heat) + r_source + r_bnd
        k = int(np.argmax(total))
        parts = {"acoustic": r_acoustic.flat[k], "viscous": r_visc.flat[k], "thermal diffusion": r_heat.flat[k],
                 "dissipation": r_source.flat[k], "boundary flux": r_bnd.flat[k]}
        j, i = divmod(k, nx)
        where = f"{max(parts, key=parts.get)} at y={self.y[j]:.3g}" + (f", x={self.x[i]:.3g}" if dim == 2 else "")
        dt = min(self.cfl / total.flat[k], self.dt_max)
        return dphi, dU, dV, dT, dt, where

    # ---- marching -------------------------------------------------------------------------
    def march(self, state=None, tol=1e-6, t_max=5000.0, max_wall=None, check_every=None, max_steps=None,
              Theta0=None, monitor=1e-3, log=None):
        """Forward Euler to steady state; returns an ``FDResult``."""
        if state is None:
            from mpi4py import MPI  # noqa: F401  (MPI before dolfinx, which scene imports)

            from fem_granular.scenes.vibrocell.scene import initial_temperature

            state = self.atmosphere(Theta0 or initial_temperature(self.case))
        phi, U, V, T = (a.copy() for a in state)
        mass0 = phi.sum() * self.cell_area
        check_every = check_every or max(50, 20 * self.ny // 10)
        t, steps, hits = 0.0, 0, 0
        last = (phi.copy(), U.copy(), V.copy(), T.copy(), 0.0)
        rate, converged, reason = float("inf"), False, "t_max"
        history = []
        t0 = time.perf_counter()
        dt, where = float("nan"), ""
        while True:
            dphi, dU, dV, dT, dt, where = self.rates(phi, U, V, T)
            phi = phi + dt * dphi
            U = U + dt * dU
            V = V + dt * dV
            T = T + dt * dT
            low = T < self.theta_floor
            if low.any():
                hits += int(low.sum())
                T = np.maximum(T, self.theta_floor)
            if not np.all(np.isfinite(T)) or (phi <= 0).any():
                reason, converged = "blew up (non-finite or non-positive state)", False
                break
            t += dt
            steps += 1
            if steps % check_every == 0:
                p0, U0, V0, T0, t_last = last
                elapsed = t - t_last
                dense = phi > monitor
                if not dense.any():
                    dense = np.ones_like(phi, dtype=bool)
                Uc = 0.5 * (np.abs(U[:, 1:]) + np.abs(U[:, :-1])) + 0.5 * (np.abs(V[1:]) + np.abs(V[:-1]))
                dUc = (0.5 * (np.abs(U - U0)[:, 1:] + np.abs(U - U0)[:, :-1])
                       + 0.5 * (np.abs(V - V0)[1:] + np.abs(V - V0)[:-1]))
                u_s = max(Uc[dense].max(), 1e-2 * math.sqrt(T.max())) if self.dim == 2 else math.sqrt(T.max())
                parts = (np.abs(phi - p0).max() / phi.max(), (np.abs(T - T0) / T)[dense].max(),
                         dUc[dense].max() / u_s)
                rate = max(parts) / elapsed
                wall = time.perf_counter() - t0
                history.append({"step": steps, "t": t, "dt": dt, "rate": rate, "wall_s": wall,
                                "Theta_base": float(_wall_value(T[0], T[1]).mean())})
                if log is not None and len(history) % 50 == 0:
                    log(f"[fd {self.nx}x{self.ny}] step {steps} t={t:.4g} dt={dt:.3g} ({where}) rate={rate:.2e} "
                        f"wall={wall:.1f}s parts(phi,T,u)/dt=" + " ".join(f"{q / elapsed:.1e}" for q in parts)
                        + f" |u|max={u_s:.2e}")
                last = (phi.copy(), U.copy(), V.copy(), T.copy(), t)
                if rate < tol:
                    converged, reason = True, "steady"
                    break
                if max_wall is not None and wall > max_wall:
                    reason = f"wall-time limit {max_wall:g} s"
                    break
            if t >= t_max:
                reason = "t_max"
                break
            if max_steps is not None and steps >= max_steps:
                reason = "max_steps"
                break
        wall = time.perf_counter() - t0
        res = FDResult(self.nx, self.ny, converged, reason, steps, t, wall, rate, dt, where, tol,
                       phi.sum() * self.cell_area, mass0, self.target_mass(), hits, self.y, self.x, phi, T, U, V,
                       history=history)
        self._diagnose(res)
        return res

    # ---- diagnostics ----------------------------------------------------------------------
    def _diagnose(self, res):
        phi, T = res.phi, res.Theta
        if self.dim == 1:
            res.profiles = {"centre": (self.y, phi[:, 0], T[:, 0])}
        else:
            nx = self.nx
            if nx % 2 == 0:
                mid = lambda f: 0.5 * (f[:, nx // 2 - 1] + f[:, nx // 2])  # noqa: E731
            else:
                mid = lambda f: f[:, nx // 2]  # noqa: E731
            res.profiles = {"centre": (self.y, mid(phi), mid(T)),
                            "left": (self.y, _wall_value(phi[:, 0], phi[:, 1]), _wall_value(T[:, 0], T[:, 1])),
                            "right": (self.y, _wall_value(phi[:, -1], phi[:, -2]), _wall_value(T[:, -1], T[:, -2]))}
            res.roll = self.roll(phi, res.U, res.V)
        y, ph, th = res.profiles["centre"]
        res.Theta_base = float(_wall_value(th[0], th[1]))
        res.phi_peak = float(ph.max())

    def roll(self, phi, U, V):
        """Roll centre and omega as in ``roll.roll_diagnostics``, from the discrete mass flux."""
        ny, nx, hx, hy = self.ny, self.nx, self.hx, self.hy
        Fx = np.zeros((ny, nx + 1))
        Ui = U[:, 1:-1]
        Fx[:, 1:-1] = _muscl_faces(phi, Ui, 1) * Ui
        psi = np.zeros((ny + 1, nx + 1))                  # at corners, Psi = 0 on the base
        psi[1:] = np.cumsum(Fx * hy, axis=0)              # phi u = d Psi / dy
        k = int(np.argmax(np.abs(psi)))
        jc, ic = divmod(k, nx + 1)
        xc, yc = ic * hx + _parabola_offset(psi[jc, :], ic) * hx, jc * hy + _parabola_offset(psi[:, ic], jc) * hy
        psi_max = psi.flat[k]
        psi_c = 0.25 * (psi[1:, 1:] + psi[:-1, 1:] + psi[1:, :-1] + psi[:-1, :-1])
        region = (np.abs(psi_c) >= 0.1 * abs(psi_max)) & (phi > 1e-3)
        uc = 0.5 * (U[:, 1:] + U[:, :-1])
        vc = 0.5 * (V[1:] + V[:-1])
        rx = self.x[None, :] - xc
        ry = self.y[:, None] - yc
        num = (region * phi * (rx * vc - ry * uc)).sum()
        den = (region * phi * (rx * rx + ry * ry)).sum()
        return {"omega_roll": float(num / den) if den > 0 else 0.0, "roll_centre_x": float(xc),
                "roll_centre_y": float(yc), "psi_extremum": float(psi_max),
                "roll_area": float(region.sum() * hx * hy), "psi_top_residual": float(np.abs(psi[-1]).max())}


def solve(case, nx, ny, **kwargs):
    """Build the marcher and march; ``kwargs`` split between ``FDPeer`` and ``FDPeer.march``."""
    build = {k: kwargs.pop(k) for k in ("cfl", "capacity_floor", "theta_floor", "dt_max") if k in kwargs}
    return FDPeer(case, nx, ny, **build).march(**kwargs)
