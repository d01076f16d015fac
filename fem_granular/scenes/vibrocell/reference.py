"""Analytic and semi-analytic references of the vibrated-granular-gas scene (docs/vibrocell.md §6.1-§6.3).

numpy/scipy only, plus the shared ``closures.brey`` coefficients (which import ufl, never dolfinx);
this module must not import dolfinx.

Contents
--------
* :func:`dilute_column` -- the exact steady 1D dilute vibrated column of docs/vibrocell.md §6.3 (Brey dilute
  coefficients, heat flux with the mu term, vibrating base of docs/vibrocell.md §3.7, q -> 0 at the top). Option
  ``mu_term=False`` gives the JR-like column with mu* = 0 (flat temperature at the top).
* :func:`dilute_column_ode_rhs`, :func:`dilute_heat_flux`, :func:`dilute_dissipation`,
  :func:`base_energy_flux` -- the same physics written in z, independent of the closed form, for
  checking it (solve_bvp, pointwise residuals).
* :func:`isothermal_atmosphere` -- the elastic isothermal atmosphere of docs/vibrocell.md §6.2 (dilute or
  Carnahan-Starling dense).
* :func:`haff` -- Haff's law (docs/vibrocell.md §6.1).

Units
-----
Everything is dimensionless with d = g = 1. Two equivalent unit systems are in use:

* **"Number" units** (docs/vibrocell.md §6.3), grain mass m = 1: number density n (grains per d^3),
  temperature T = m Theta (so T* = Theta*), pressure p = n T, energy flux q per d^2 in units of
  m (g d)^{3/2}, mass coordinate xi = int_z^inf n dz' (grains per d^2 above z), N_A = xi(0).
* **FEM units** (docs/vibrocell.md §2.1), solid density rho_p = 1 per d^3 of solid: solid volume fraction phi,
  Theta, p* = p/(rho_p g d), heat flux q* = q/(rho_p (g d)^{3/2}), column load
  Phi = int phi dy = sigma(0), where sigma = int_y^inf phi dy' (= p* exactly for the static column).

Since one grain has volume pi d^3/6, rho_p = 6 m/(pi d^3) = 6/pi in number units, and

    phi = (pi/6) n,   sigma = (pi/6) xi,   Phi = (pi/6) N_A,   p* = (pi/6) p,   q* = (pi/6) q,
    Theta* = T*,      lengths and times are the same.

Use :func:`phi_from_n`, :func:`n_from_phi`, :func:`load_from_NA`, :func:`NA_from_load`,
:func:`fem_from_number` / :func:`number_from_fem` (pressures, fluxes, mass coordinates). The vibrating
base flux :func:`base_energy_flux` is linear in the contact density, so it gives J in number units
when passed n_c and J* in FEM units when passed phi_c.

Dilute star coefficients
------------------------
Brey, Dufty, Kim & Santos 1998 (docs/vibrocell.md §3.6) = Garzo-Dufty 1999 at phi -> 0. They are imported from the
shared closure module ``fem_granular.scenes.vibrocell.closures.brey`` (so the physics lives in one
place); that module pulls in ``ufl`` through ``fem_granular.ufl_ops`` but not dolfinx.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import special
from scipy.optimize import brentq

from fem_granular.scenes.vibrocell.closures import brey as _brey

SOLID_FRACTION_PER_GRAIN = math.pi / 6.0  #: phi / n  (volume of one grain, d = 1)

# --------------------------------------------------------------------------------------------------
# unit conversions (number units of docs/vibrocell.md §6.3 <-> FEM units of §2.1)


def phi_from_n(n):
    """Solid volume fraction from number density: phi = (pi/6) n."""
    return SOLID_FRACTION_PER_GRAIN * np.asarray(n, dtype=float)


def n_from_phi(phi):
    """Number density from solid volume fraction: n = 6 phi / pi."""
    return np.asarray(phi, dtype=float) / SOLID_FRACTION_PER_GRAIN


def load_from_NA(N_A):
    """Column load Phi = int phi dy (FEM units) from grains per d^2 of base N_A: Phi = (pi/6) N_A."""
    return SOLID_FRACTION_PER_GRAIN * N_A


def NA_from_load(Phi):
    """Grains per d^2 of base from the column load: N_A = 6 Phi / pi."""
    return Phi / SOLID_FRACTION_PER_GRAIN


def fem_from_number(value):
    """Pressure, energy flux, dissipation or mass coordinate: number units (m = 1) -> FEM (rho_p = 1).

    All of these are per unit mass density, so the factor is the same: x* = (pi/6) x. Temperatures,
    lengths, times and velocities need no conversion.
    """
    return SOLID_FRACTION_PER_GRAIN * np.asarray(value, dtype=float)


def number_from_fem(value):
    """Inverse of :func:`fem_from_number`: x = 6 x*/pi."""
    return np.asarray(value, dtype=float) / SOLID_FRACTION_PER_GRAIN


# --------------------------------------------------------------------------------------------------
# dilute (Boltzmann) coefficients, Brey et al. 1998 (docs/vibrocell.md §3.6)


@dataclass(frozen=True)
class DiluteStar:
    """Dimensionless dilute coefficients at restitution alpha (docs/vibrocell.md §3.6)."""

    alpha: float
    c_star: float
    zeta_star: float
    kappa_star: float
    mu_star: float
    eta_star: float
    source: str  # the module they came from


def dilute_star(alpha: float) -> DiluteStar:
    """The dilute star coefficients (Brey, Dufty, Kim & Santos 1998, Phys. Rev. E 58, 4638) of the shared
    closure module ``closures.brey``, as :func:`dilute_column` uses them."""
    a = float(alpha)
    return DiluteStar(
        a,
        float(_brey.c_star(a)),
        float(_brey.zeta_star(a)),
        float(_brey.kappa_star(a)),
        float(_brey.mu_star(a)),
        float(_brey.eta_star(a)),
        _brey.__name__,
    )


# --------------------------------------------------------------------------------------------------
# dilute physics in z (number units, m = d = g = 1), independent of the closed form

#: kappa0 = K sqrt(T): dilute elastic conductivity (with respect to T), K = 75/(64 d^2 sqrt(pi m)).
K_COND = 75.0 / (64.0 * math.sqrt(math.pi))


def dissipation_prefactor(zeta_star: float) -> float:
    """c1 of the dilute dissipation c1 n^2 T^{3/2}: c1 = (24/5) zeta* d^2 sqrt(pi/m)."""
    return 4.8 * zeta_star * math.sqrt(math.pi)


def base_energy_flux(n_c, T, V, e_b=1.0):
    """Energy input of the vibrating base, docs/vibrocell.md §3.7 (upward flux, > 0 into the gas).

    J_in = n_c sqrt(T/(2 pi m)) [ (1+e_b)(1+3 e_b) m V^2/2 - (1-e_b^2) T ]   (m = 1).

    n_c is the contact density p/T (number units). Passing phi_c = p*/Theta instead gives J* in
    FEM units (the expression is linear in the density).
    """
    T = np.asarray(T, dtype=float)
    return (
        np.asarray(n_c, dtype=float)
        * np.sqrt(T / (2.0 * math.pi))
        * ((1.0 + e_b) * (1.0 + 3.0 * e_b) * V * V / 2.0 - (1.0 - e_b * e_b) * T)
    )


def dilute_heat_flux(T, dTdz, n, dndz, kappa_star, mu_star):
    """q = -kappa0 kappa* dT/dz - (T/n) kappa0 mu* dn/dz, kappa0 = K sqrt(T) (docs/vibrocell.md §3.5, number units)."""
    k0 = K_COND * np.sqrt(T)
    return -k0 * kappa_star * dTdz - (T / n) * k0 * mu_star * dndz


def dilute_dissipation(n, T, zeta_star):
    """Collisional dissipation per unit volume, c1 n^2 T^{3/2} = (3/2) n T zeta (number units)."""
    return dissipation_prefactor(zeta_star) * n * n * np.asarray(T) ** 1.5


def dilute_column_ode_rhs(z, y, kappa_star, mu_star, zeta_star):
    """First-order system in z of the static dilute column, state y = (T, ln p, q), p = n T.

    * hydrostatics: dp/dz = -n  ->  d(ln p)/dz = -1/T
    * heat flux: q = -K sqrt(T)[kappa* T' + mu* (T/n) n'] with n = p/T and p' = -n gives
      q = -K sqrt(T)[(kappa* - mu*) T' - mu*], i.e. T' = (mu* - q/(K sqrt T))/(kappa* - mu*)
    * energy: dq/dz = -c1 n^2 T^{3/2} = -c1 p^2 / sqrt(T)

    Vectorised over columns of y (solve_bvp convention).
    """
    T, lp, q = y
    sT = np.sqrt(T)
    p = np.exp(lp)
    dT = (mu_star - q / (K_COND * sT)) / (kappa_star - mu_star)
    return np.vstack([dT, -1.0 / T, -dissipation_prefactor(zeta_star) * p * p / sT])


# --------------------------------------------------------------------------------------------------
# the exact dilute column, docs/vibrocell.md §6.3

_LN2 = math.log(2.0)
_X_SERIES = 1e-8  # below this argument, ln I_nu(x) by its two-term series (error < 1e-17)
_GL_X, _GL_W = np.polynomial.legendre.leggauss(20)


def _log_iv(nu: float, logx):
    """ln I_nu(x) for nu > -1, x = exp(logx) > 0, robust for tiny and large x."""
    logx = np.asarray(logx, dtype=float)
    out = np.empty_like(logx)
    small = logx < math.log(_X_SERIES)
    ls = logx[small]
    x2 = np.exp(2.0 * ls)
    out[small] = nu * (ls - _LN2) - special.gammaln(nu + 1.0) + np.log1p(x2 / (4.0 * (nu + 1.0)))
    x = np.exp(logx[~small])
    out[~small] = np.log(special.ive(nu, x)) + x
    return out


def _expm1_over(a, w):
    """expm1(a w)/a, with the a -> 0 limit w."""
    if a == 0.0:
        return w
    return np.expm1(a * w) / a


def _log1p_over(a, v):
    """log1p(a v)/a, with the a -> 0 limit v."""
    if a == 0.0:
        return v
    return np.log1p(a * v) / a


@dataclass
class DiluteColumn:
    """The exact steady dilute column (docs/vibrocell.md §6.3); number units, d = m = g = 1.

    Closed form in the mass coordinate xi (grains per d^2 above the point, p = xi exactly):

        T(xi) = B^2 xi^{2p} I_p(k xi)^2,                q(xi) = 2 K (kappa* - mu*) k B xi^{p+1} I_{p+1}(k xi)
        z(xi) = int_xi^{xi0} T(xi')/xi' dxi',           p = -mu*/(4(kappa* - mu*)),
        k^2 = c1 / (2 K (kappa* - mu*)),                 B from q(xi0) = J_in(n0 = xi0/T0, T0).

    (p here is the Bessel order, not the pressure.) Derivation: with xi, d/dz = -n d/dxi and p = xi,
    the heat flux becomes q = K [2(kappa*-mu*) xi s' + mu* s] with s = sqrt(T), and dq/dz = -c1 n^2
    T^{3/2} becomes dq/dxi = c1 xi s, so 2(kappa*-mu*) xi s'' + (2kappa*-mu*) s' - (c1/K) xi s = 0, a
    modified Bessel equation with solutions xi^p I_{+-p}(k xi); only I_{+p} has q -> 0 at the top.

    Profiles are exposed both in xi (``*_xi``) and in height z (``T``, ``n``, ``phi``, ``q``,
    ``dTdz``, ``xi``), z -> xi being the numerical inverse of z(xi) (Newton on a 20-point
    Gauss-Legendre table in ln xi, relative accuracy ~1e-14; for k xi < 1e-8 the exact power-law tail).
    ``phi``, ``q_fem``, ``sigma`` are in FEM units (factor pi/6).
    """

    alpha: float
    N_A: float
    V: float
    e_b: float
    kappa_star: float
    mu_star: float
    zeta_star: float
    coefficient_source: str
    K: float = field(init=False)
    c1: float = field(init=False)
    order: float = field(init=False)  # Bessel order p
    k: float = field(init=False)
    logB2: float = field(init=False)
    T0: float = field(init=False)
    n0: float = field(init=False)
    phi0: float = field(init=False)
    q0: float = field(init=False)
    J_in: float = field(init=False)
    top_slope: float = field(init=False)
    z_min: float = field(init=False)
    T_min: float = field(init=False)
    xi_min: float = field(init=False)

    def __post_init__(self):
        ks, ms = self.kappa_star, self.mu_star
        if not ks > ms:
            raise ValueError("need kappa* > mu*")
        if self.N_A <= 0 or self.V <= 0:
            raise ValueError("need N_A > 0 and V > 0")
        self.K = K_COND
        self.c1 = dissipation_prefactor(self.zeta_star)
        if not self.c1 > 0:
            raise ValueError("the column needs dissipation (alpha < 1)")
        self.order = -ms / (4.0 * (ks - ms))
        if not self.order > -1.0:
            raise ValueError("Bessel order must exceed -1")
        self.k = math.sqrt(self.c1 / (2.0 * self.K * (ks - ms)))
        p, k, xi0 = self.order, self.k, float(self.N_A)
        self._u0 = math.log(xi0)
        self._qfac = 2.0 * self.K * (ks - ms) * k
        # B^2 from q(xi0) = J_in: with S0 = xi0^p I_p, Q0 = qfac xi0^{p+1} I_{p+1},
        # B Q0 = (xi0/(B S0)) (2 pi)^{-1/2} [A V^2 - (1-e_b^2) B^2 S0^2] is linear in B^2.
        lx0 = math.log(k * xi0)
        lS0 = p * self._u0 + float(_log_iv(p, lx0))
        lQ0 = math.log(self._qfac) + (p + 1.0) * self._u0 + float(_log_iv(p + 1.0, lx0))
        A = (1.0 + self.e_b) * (1.0 + 3.0 * self.e_b) / 2.0
        denom = math.sqrt(2.0 * math.pi) * math.exp(lQ0 - lS0) + xi0 * (1.0 - self.e_b**2)
        self.logB2 = math.log(xi0 * A * self.V**2 / denom) - 2.0 * lS0
        self.T0 = float(self.T_xi(xi0))
        self.n0 = xi0 / self.T0
        self.phi0 = float(phi_from_n(self.n0))
        self.q0 = float(self.q_xi(xi0))
        self.J_in = float(base_energy_flux(self.n0, self.T0, self.V, self.e_b))
        self.top_slope = ms / (ks - ms)
        self._build_table()
        self._find_minimum()

    # ---- closed form in the mass coordinate (u = ln xi internally) ----

    def _logT_u(self, u):
        u = np.asarray(u, dtype=float)
        p = self.order
        return self.logB2 + 2.0 * p * u + 2.0 * _log_iv(p, math.log(self.k) + u)

    def T_xi(self, xi):
        """Temperature T(xi)."""
        return np.exp(self._logT_u(np.log(xi)))

    def q_xi(self, xi):
        """Upward heat flux q(xi) (number units)."""
        u = np.log(np.asarray(xi, dtype=float))
        p = self.order
        lq = math.log(self._qfac) + 0.5 * self.logB2 + (p + 1.0) * u
        return np.exp(lq + _log_iv(p + 1.0, math.log(self.k) + u))

    def dTdz_xi(self, xi):
        """dT/dz = -(xi/T) dT/dxi = -4p - 2 k xi I_{p+1}(k xi)/I_p(k xi)."""
        u = np.log(np.asarray(xi, dtype=float))
        lx = math.log(self.k) + u
        p = self.order
        return -4.0 * p - 2.0 * np.exp(lx + _log_iv(p + 1.0, lx) - _log_iv(p, lx))

    # ---- z(xi) and its inverse ----

    def _build_table(self):
        """Nodes u_i = ln xi from ln xi0 down to k xi = 1e-8, and z_i = int_{u_i}^{u0} T du exactly."""
        u_end = math.log(_X_SERIES / self.k)
        if u_end >= self._u0:  # tiny column: the power law holds everywhere
            u_end = self._u0
        n_int = max(1, int(math.ceil((self._u0 - u_end) / 0.25)))
        self._u_nodes = np.linspace(self._u0, u_end, n_int + 1)
        a, b = self._u_nodes[1:], self._u_nodes[:-1]
        seg = self._integral(a, b)
        self._z_nodes = np.concatenate([[0.0], np.cumsum(seg)])
        self._u_c = float(self._u_nodes[-1])
        self._z_c = float(self._z_nodes[-1])
        self._T_c = float(np.exp(self._logT_u(self._u_c)))

    def _integral(self, a, b):
        """int_a^b T(u) du, per interval, 20-point Gauss-Legendre (a, b arrays, intervals <= 0.25)."""
        a = np.asarray(a, dtype=float)
        b = np.asarray(b, dtype=float)
        half = 0.5 * (b - a)
        mid = 0.5 * (b + a)
        uu = mid[..., None] + half[..., None] * _GL_X
        return half * (np.exp(self._logT_u(uu)) @ _GL_W)

    def _z_of_u(self, u):
        u = np.asarray(u, dtype=float)
        z = np.empty_like(u)
        tail = u < self._u_c
        ut = u[~tail]
        # index i of the node u_i >= u (nodes decrease)
        i = np.clip(np.searchsorted(-self._u_nodes, -ut, side="right") - 1, 0, len(self._u_nodes) - 1)
        z[~tail] = self._z_nodes[i] + self._integral(ut, self._u_nodes[i])
        # exact tail: T = T_c exp(4p (u - u_c)) there
        four_p = 4.0 * self.order
        z[tail] = self._z_c - self._T_c * _expm1_over(four_p, u[tail] - self._u_c)
        return z

    def z_of_xi(self, xi):
        """Height z(xi) = int_xi^{xi0} T/xi' dxi' of the level with xi grains per d^2 above it."""
        xi = np.asarray(xi, dtype=float)
        if np.any(xi > self.N_A * (1 + 1e-15)) or np.any(xi <= 0):
            raise ValueError("xi must lie in (0, N_A]")
        return self._z_of_u(np.log(np.minimum(xi, self.N_A)))

    def _u_of_z(self, z):
        z = np.asarray(z, dtype=float)
        if np.any(z < 0) or not np.all(np.isfinite(z)):
            raise ValueError("z must be finite and >= 0")
        u = np.empty_like(z)
        tail = z > self._z_c
        four_p = 4.0 * self.order
        u[tail] = self._u_c + _log1p_over(four_p, -(z[tail] - self._z_c) / self._T_c)
        zz = z[~tail]
        j = np.clip(np.searchsorted(self._z_nodes, zz, side="right") - 1, 0, len(self._z_nodes) - 2)
        ua, ub = self._u_nodes[j], self._u_nodes[j + 1]  # ua > ub, z(ua) <= zz <= z(ub)
        za, zb = self._z_nodes[j], self._z_nodes[j + 1]
        w = (zz - za) / np.where(zb > za, zb - za, 1.0)
        uc = ua + w * (ub - ua)
        for _ in range(40):
            f = za + self._integral(uc, ua) - zz  # z(uc) - zz
            step = f / np.exp(self._logT_u(uc))  # z' = -T
            uc = np.clip(uc + step, ub, ua)
            if np.all(np.abs(step) <= 4e-16 * np.maximum(1.0, np.abs(uc))):
                break
        u[~tail] = uc
        return u

    def xi(self, z):
        """Mass coordinate xi(z): grains per d^2 above height z (inverse of :meth:`z_of_xi`)."""
        return np.exp(self._u_of_z(z))

    def T(self, z):
        """Temperature T(z) (= Theta* in FEM units)."""
        return np.exp(self._logT_u(self._u_of_z(z)))

    def n(self, z):
        """Number density n(z)."""
        u = self._u_of_z(z)
        return np.exp(u - self._logT_u(u))

    def phi(self, z):
        """Solid volume fraction phi(z) = (pi/6) n(z) (FEM units)."""
        return phi_from_n(self.n(z))

    def q(self, z):
        """Upward heat flux q(z), number units."""
        return self.q_xi(self.xi(z))

    def q_fem(self, z):
        """Upward heat flux in FEM units, q* = (pi/6) q."""
        return fem_from_number(self.q(z))

    def sigma(self, z):
        """FEM mass coordinate sigma = int_z^inf phi dz' = (pi/6) xi = p* (FEM pressure)."""
        return fem_from_number(self.xi(z))

    def pressure(self, z):
        """Pressure p = n T = xi (number units)."""
        return self.xi(z)

    def dTdz(self, z):
        """dT/dz at height z (closed form)."""
        return self.dTdz_xi(self.xi(z))

    @property
    def Phi(self) -> float:
        """Column load in FEM units, (pi/6) N_A."""
        return load_from_NA(self.N_A)

    # ---- temperature minimum ----

    def _find_minimum(self):
        """dT/dz = 0 <=> 2p I_p(x) + x I_{p+1}(x) = 0, x = k xi (one root for p < 0, none for p = 0)."""
        p = self.order
        if p == 0.0:  # T decreases monotonically to B^2 as z -> infinity
            self.xi_min, self.z_min, self.T_min = 0.0, math.inf, float(np.exp(self.logB2))
            return

        def f(lx):
            x = math.exp(lx)
            return 2.0 * p * special.ive(p, x) + x * special.ive(p + 1.0, x)

        hi = math.log(max(50.0, -20.0 * p))
        lx = brentq(f, -600.0, hi, xtol=1e-15, rtol=1e-15, maxiter=500)
        xi_min = math.exp(lx) / self.k
        if xi_min >= self.N_A:  # T increases with height everywhere: minimum at the base
            self.xi_min, self.z_min, self.T_min = float(self.N_A), 0.0, self.T0
        else:
            self.xi_min = xi_min
            self.z_min = float(self.z_of_xi(xi_min))
            self.T_min = float(self.T_xi(xi_min))

    def summary(self) -> dict:
        return {
            "alpha": self.alpha,
            "N_A": self.N_A,
            "V": self.V,
            "e_b": self.e_b,
            "kappa*": self.kappa_star,
            "mu*": self.mu_star,
            "zeta*": self.zeta_star,
            "T0": self.T0,
            "n0": self.n0,
            "phi0": self.phi0,
            "J_in": self.J_in,
            "z_min": self.z_min,
            "T_min": self.T_min,
            "top_slope": self.top_slope,
        }


def dilute_column(
    alpha: float,
    N_A: float,
    V: float,
    e_b: float = 1.0,
    *,
    mu_term: bool = True,
    kappa_star: float | None = None,
    mu_star: float | None = None,
    zeta_star: float | None = None,
) -> DiluteColumn:
    """The exact 1D dilute vibrated column of docs/vibrocell.md §6.3 (number units, d = m = g = 1).

    alpha: grain restitution; N_A: grains per d^2 of base (FEM load Phi = pi N_A/6); V: rms base
    velocity; e_b: base restitution (docs/vibrocell.md §3.7). ``mu_term=False`` sets mu* = 0 (JR-like: no thermal
    inversion, flat T at the top). The star coefficients default to the Brey dilute values at alpha
    (:func:`dilute_star`) and can be overridden individually.
    """
    star = dilute_star(alpha)
    ks = star.kappa_star if kappa_star is None else float(kappa_star)
    ms = star.mu_star if mu_star is None else float(mu_star)
    zs = star.zeta_star if zeta_star is None else float(zeta_star)
    if not mu_term:
        ms = 0.0
    return DiluteColumn(float(alpha), float(N_A), float(V), float(e_b), ks, ms, zs, star.source)


def isothermal_temperature(alpha: float, load: float, V: float, c_star: float = 0.0) -> float:
    """Kumaran-type isothermal estimate (e_b = 1): T* = (sqrt2/3) V^2/((1-a^2)(1+3c*/32) Phi), Phi the load.

    Balances the input 4 V^2 n0 sqrt(T/2pi) of the base against the dissipation of an isothermal
    exponential atmosphere, int c1 n^2 T^{3/2} dz = c1 N_A^2 sqrt(T)/2. c_star is the Sonine
    coefficient of the cooling rate: Garzo-Dufty's and Brey's zeta* carry (1 + 3c*/32); c_star = 0 is
    Jenkins-Richman's near-elastic rate, the scene's starting temperature whatever the closure (a guess
    the steady solve forgets).
    """
    return (math.sqrt(2.0) / 3.0) * V * V / ((1.0 - alpha**2) * (1.0 + 3.0 * c_star / 32.0) * load)


def near_elastic_isothermal_T(alpha: float, N_A: float, V: float) -> float:
    """The isothermal estimate with the dilute c*(alpha) (Brey et al. 1998) at Phi = pi N_A/6 (FEM load)."""
    return isothermal_temperature(alpha, load_from_NA(N_A), V, dilute_star(alpha).c_star)


# --------------------------------------------------------------------------------------------------
# elastic isothermal atmosphere, docs/vibrocell.md §6.2 (FEM units: phi, Theta, p* = phi Theta Z)


PHI_FREEZE = 0.49  #: end of the Carnahan-Starling branch of g0 (docs/vibrocell.md §3.2)


def cs_compressibility(phi):
    """Z(phi) = 1 + 4 phi g0_CS(phi) = (1 + phi + phi^2 - phi^3)/(1 - phi)^3 (elastic, e = 1)."""
    phi = np.asarray(phi, dtype=float)
    return (1.0 + phi + phi**2 - phi**3) / (1.0 - phi) ** 3


def cs_atmosphere_integrand(s):
    """(1 + 4s + 4s^2 - 4s^3 + s^4)/(s (1-s)^4) = d(s Z)/ds / s (docs/vibrocell.md §6.2)."""
    s = np.asarray(s, dtype=float)
    return (1.0 + 4.0 * s + 4.0 * s**2 - 4.0 * s**3 + s**4) / (s * (1.0 - s) ** 4)


def _cs_dphiZ(phi):
    """d(phi Z)/dphi = (1 + 4phi + 4phi^2 - 4phi^3 + phi^4)/(1 - phi)^4."""
    phi = np.asarray(phi, dtype=float)
    return (1.0 + 4.0 * phi + 4.0 * phi**2 - 4.0 * phi**3 + phi**4) / (1.0 - phi) ** 4


def _cs_F(phi):
    """Antiderivative of the integrand: 1/s + 6/(1-s)^4 + 2/(1-s)^3 -> ln s + 2/(1-s)^3 + 1/(1-s)^2."""
    phi = np.asarray(phi, dtype=float)
    r = 1.0 / (1.0 - phi)
    return np.log(phi) + 2.0 * r**3 + r**2


def _cs_F_of_log(l):
    r = 1.0 / (-np.expm1(l))
    return l + 2.0 * r**3 + r**2


def _cs_F_inverse(target, l_max):
    """ln phi with F(phi) = target; l_max = an upper bound (ln phi0). Newton, monotone from above."""
    target = np.asarray(target, dtype=float)
    l = np.minimum(target - 3.0, l_max)  # F >= ln phi + 3, so this is >= the root
    for _ in range(100):
        phi = np.exp(l)
        g = _cs_F_of_log(l) - target
        dg = _cs_dphiZ(phi)  # dF/dl = d(phi Z)/dphi >= 1
        step = g / dg
        l = l - step
        if np.all(np.abs(step) <= 1e-15 * np.maximum(1.0, np.abs(l))):
            break
    return l


@dataclass
class IsothermalAtmosphere:
    """Elastic isothermal column in FEM units: p*(y) = phi Theta0 Z(phi), dp*/dy = -phi, int_0^H phi = Phi.

    dense=False: Z = 1, phi = phi0 exp(-y/Theta0). dense=True: Carnahan-Starling Z (CS branch of g0,
    so phi0 must stay below the freezing point 0.49 where the FEM's g0 switches to Torquato's form),
    y(phi) = Theta0 [F(phi0) - F(phi)], F(s) = ln s + 2/(1-s)^3 + 1/(1-s)^2 (closed-form integral).
    """

    Theta0: float
    Phi: float
    H: float
    dense: bool
    phi0: float = field(init=False)
    phi_H: float = field(init=False)

    def __post_init__(self):
        T, Phi, H = float(self.Theta0), float(self.Phi), float(self.H)
        if not (T > 0 and Phi > 0 and H > 0):
            raise ValueError("need Theta0, Phi, H > 0")
        if not self.dense:
            frac = 1.0 if math.isinf(H) else -math.expm1(-H / T)
            self.phi0 = Phi / (T * frac)
            self.phi_H = 0.0 if math.isinf(H) else self.phi0 * math.exp(-H / T)
            return
        # mass = p*(0) - p*(H) = Theta0 [phi0 Z(phi0) - phi_H Z(phi_H)], increasing in phi0
        def pz(phi):
            return phi * float(cs_compressibility(phi))

        def excess(phi0):
            return T * (pz(phi0) - pz(self._phi_top(phi0))) - Phi

        # lower bound: the infinite column, Theta0 phi0 Z(phi0) = Phi (mass above H only adds)
        lo = brentq(lambda s: T * pz(s) - Phi, 0.0, 1.0 - 1e-12, xtol=1e-300, rtol=1e-15, maxiter=500)
        if lo >= PHI_FREEZE or excess(PHI_FREEZE) < 0:
            raise ValueError(
                f"phi0 would reach {PHI_FREEZE}: beyond the Carnahan-Starling branch of g0 (docs/vibrocell.md §3.2)"
            )
        if math.isinf(H) or excess(lo) >= 0:
            self.phi0 = lo
        else:
            self.phi0 = brentq(excess, lo, PHI_FREEZE, xtol=1e-300, rtol=1e-15, maxiter=500)
        self.phi_H = self._phi_top(self.phi0)

    def _phi_top(self, phi0):
        if math.isinf(self.H):
            return 0.0
        target = float(_cs_F(phi0)) - self.H / self.Theta0
        return float(np.exp(_cs_F_inverse(np.array([target]), math.log(phi0))[0]))

    def phi(self, y):
        """Solid fraction phi(y), y in [0, H]."""
        y = np.asarray(y, dtype=float)
        if not self.dense:
            return self.phi0 * np.exp(-y / self.Theta0)
        target = float(_cs_F(self.phi0)) - y / self.Theta0
        return np.exp(_cs_F_inverse(target, math.log(self.phi0)))

    def y_of_phi(self, phi):
        """Height where the fraction is phi (phi <= phi0)."""
        phi = np.asarray(phi, dtype=float)
        if not self.dense:
            return self.Theta0 * np.log(self.phi0 / phi)
        return self.Theta0 * (_cs_F(self.phi0) - _cs_F(phi))

    def Z(self, phi):
        """Compressibility used: CS (dense) or 1 (dilute)."""
        return cs_compressibility(phi) if self.dense else np.ones_like(np.asarray(phi, dtype=float))

    def pressure(self, y):
        """p*(y) = phi Theta0 Z(phi) (FEM units); equals the load above y plus p*(H)."""
        ph = self.phi(y)
        return ph * self.Theta0 * self.Z(ph)


def isothermal_atmosphere(Theta0: float, Phi: float, H: float = math.inf, dense: bool = True) -> IsothermalAtmosphere:
    """Elastic (e = 1) isothermal atmosphere at Theta = Theta0 with load Phi = int_0^H phi dy (docs/vibrocell.md §6.2).

    FEM units (phi, Theta, rho_p = 1). H may be ``math.inf``. Returns an object with phi0, phi_H and
    callables phi(y), pressure(y), y_of_phi(phi); accurate to ~1e-13 relative.
    """
    return IsothermalAtmosphere(float(Theta0), float(Phi), float(H), bool(dense))


# --------------------------------------------------------------------------------------------------
# Haff's law (Haff 1983), docs/vibrocell.md §6.1


@dataclass(frozen=True)
class HaffLaw:
    """Homogeneous cooling: dTheta/dt = -zeta(Theta) Theta, zeta(Theta) = zeta0 sqrt(Theta/Theta0).

    Solution Theta(t) = Theta0/(1 + t/t0)^2, t0 = 2/zeta0 (docs/vibrocell.md §6.1).
    """

    Theta0: float
    zeta0: float

    @property
    def t0(self) -> float:
        return 2.0 / self.zeta0

    def zeta(self, Theta):
        return self.zeta0 * np.sqrt(np.asarray(Theta, dtype=float) / self.Theta0)

    def Theta(self, t):
        return self.Theta0 / (1.0 + np.asarray(t, dtype=float) / self.t0) ** 2

    __call__ = Theta


def haff(Theta0: float, zeta0: float) -> HaffLaw:
    """Haff's law with cooling rate zeta0 = zeta(Theta0); see :func:`haff_cooling_rate`."""
    return HaffLaw(float(Theta0), float(zeta0))


def haff_cooling_rate(phi, zeta_star, Theta):
    """zeta(Theta) = zeta* (96 phi/(5 sqrt pi)) sqrt(Theta), FEM units (so that (3/2) phi Theta zeta = Gamma*).

    For JR, zeta* = (5/12)(1 - e^2) g0 gives (8/sqrt pi)(1 - e^2) phi g0 sqrt(Theta).
    """
    return zeta_star * (96.0 / (5.0 * math.sqrt(math.pi))) * np.asarray(phi, dtype=float) * np.sqrt(Theta)
