"""The regularised mu(I) rheology (docs/collapse.md §3.1-3.4): pure functions of UFL expressions or NumPy arrays.

Dimensionless throughout (docs/collapse.md §1.2): lengths in r0, velocities in sqrt(g r0), pressure in
rho_b g r0 with the bulk density rho_b = phi rho_s, viscosity in rho_b sqrt(g r0^3).

Glossary (symbol -> meaning):
    gamma_dot  |gamma_dot| = sqrt(2 D:D), the Jop/seed shear-rate invariant
    p          pressure; p_plus the smoothed floor 1/2 (p + sqrt(p^2 + p_min^2))
    I          inertial number |gamma_dot| d / sqrt(p/rho_s) = |gamma_dot| d* / sqrt(phi p*)
    mu_s       static friction coefficient mu(0)
    mu_2       limiting friction coefficient mu(inf) (mu_a in Lacaze & Kerswell)
    I_0        inertial number where mu is halfway between mu_s and mu_2
    d_star     grain diameter over r0
    phi        solid volume fraction (rho_b = phi rho_s)
    delta      shear-rate regularisation (R1): |gamma_dot| -> sqrt(|gamma_dot|^2 + delta^2)
    eta_max    viscosity cap, smooth harmonic: eta -> (eta^-n + eta_max^-n)^(-1/n)
    eta_min    viscosity floor (Lagree 2011 2.3.1: rho d sqrt(g d), i.e. d*^1.5), blended as
               (eta^m + eta_min^m)^(1/m) with floor_exponent m: m = 1 adds it (the cases' default),
               large m is Lagree's and Basilisk's max(eta, eta_min)
               floor "bagnold" makes it rate dependent, eta_min |gamma_dot| sqrt(d/g) = rho d^2 |gamma_dot|: the
               collisional (Bagnold) stress rho d^2 gamma_dot^2, equal to Lagree's floor at the grain rate sqrt(g/d)
    alpha, mu_inf, I_1N, A_minus   Barker & Gray 2017 partial regularisation (low-I branch)
    H, L       local grain thickness and Pouliquen's h_stop length (stop_friction), in r0
"""

from types import SimpleNamespace

import numpy as np

from fem_granular.scenes import lookup
from fem_granular.ufl_ops import sqrt

from . import barker_gray, jop
from .common import inertial_number, pressure_floor

LAWS = {law.NAME: law for law in (jop, barker_gray)}
"""The registry of friction laws: name (the case's ``physics.law``) -> module. A law is one module of this
package with NAME, SUMMARY, friction(I, p), viscosity(g_delta, p_plus, p) (eta before the cap and the floor),
constants(values) (its derived constants, from the other values) and the two properties the case checks,
WELL_POSED_AT_LOW_I (else grids finer than d/4 are refused) and HOLDS_STOP_LENGTH; a new law is a new
module plus its name in this tuple."""


def get_law(name):
    """LAWS[name], with a message listing the names otherwise."""
    return lookup(LAWS, name, "friction law")


def regularised_inertial_number(gamma_dot_sq, pressure, p):
    """I_delta = sqrt(|gamma_dot|^2 + delta^2) d* / sqrt(phi p_+), the inertial number the regularised
    viscosity sees, from the case's parameter set ``p`` (UFL): the diagnostics' and the fields' I."""
    p_plus = pressure_floor(pressure, p.p_min)
    return inertial_number(sqrt(gamma_dot_sq + p.delta ** 2), p_plus, p.d_star, p.phi)


def mu_prime_over_mu(I, mu_s, mu_2, I_0, mu_inf=0.0):
    """nu(I) = I mu'(I) / mu(I) of the high-I branch (NumPy only)."""
    I = np.asarray(I, dtype=float)
    numerator = jop.numerator(I, mu_s, mu_2, I_0, mu_inf)
    mu = numerator / (I_0 + I)
    dmu = ((mu_2 + 2 * mu_inf * I) * (I_0 + I) - numerator) / (I_0 + I) ** 2
    return I * dmu / mu, mu


def ill_posedness(I, mu_s, mu_2, I_0, mu_inf=0.0):
    """Barker & Gray 2017 eq. 3.9: C(I) = 4 nu^2 - 4 nu + mu^2 (1 - nu/2)^2; well posed iff C < 0."""
    nu, mu = mu_prime_over_mu(I, mu_s, mu_2, I_0, mu_inf)
    return 4 * nu * nu - 4 * nu + mu * mu * (1 - nu / 2) ** 2


def well_posed_range(mu_s, mu_2, I_0, mu_inf=0.0, lo=1e-9, hi=1e3, samples=4000):
    """(I_1N, I_2N): the roots of C(I) by log scan + bisection (docs/collapse.md §3.3); None if never well posed."""
    I = np.logspace(np.log10(lo), np.log10(hi), samples)
    C = ill_posedness(I, mu_s, mu_2, I_0, mu_inf)
    negative = np.flatnonzero(C < 0)
    if negative.size == 0:
        return None

    def root(a, b):
        fa = ill_posedness(a, mu_s, mu_2, I_0, mu_inf)
        for _ in range(100):
            m = np.sqrt(a * b)
            fm = ill_posedness(m, mu_s, mu_2, I_0, mu_inf)
            if np.sign(fm) == np.sign(fa):
                a, fa = m, fm
            else:
                b = m
        return float(np.sqrt(a * b))

    i, j = negative[0], negative[-1]
    lower = root(I[i - 1], I[i]) if i > 0 else float(I[0])
    upper = root(I[j], I[j + 1]) if j + 1 < I.size else float(I[-1])
    return lower, upper


def lower_well_posed_bound(mu_s, mu_2, I_0, mu_inf=0.0):
    """I_1N, below which the mu(I) curve (mu_s, mu_2, I_0, mu_inf) is ill posed; ValueError if nowhere well posed."""
    bounds = well_posed_range(mu_s, mu_2, I_0, mu_inf)
    if bounds is None:
        raise ValueError(f"mu(I) with mu_s={mu_s}, mu_2={mu_2}, I_0={I_0} is nowhere well posed")
    return bounds[0]


def stop_friction(H, mu_s, mu_2, L):
    """Static friction of a layer H thick (Pouliquen 1999's h_stop law inverted, mu_s = tan theta_1, mu_2 = tan
    theta_2): mu_s + (mu_2 - mu_s) / (1 + H/L); -> mu_s for H >> L, mu_2 for H -> 0 (NumPy or UFL)."""
    return mu_s + (mu_2 - mu_s) / (1.0 + H / L)


def friction(I, p):
    """mu(I) of the law ``p.law`` with the parameter set ``p`` (see ``parameters``)."""
    return LAWS[p.law].friction(I, p)


def viscosity_floor(rate, p):
    """The floor eta_min at shear rate ``rate``: constant (floor "lagree"), or the collisional
    eta_min rate sqrt(d*) = d*^2 rate (floor "bagnold"), the two equal at the grain rate d*^-1/2."""
    return p.eta_min * sqrt(p.d_star) * rate if p.floor == "bagnold" else p.eta_min


def viscosity(gamma_dot_sq, pressure, p):
    """Regularised granular viscosity eta(|gamma_dot|^2, p) (docs/collapse.md §3.4: R1 + p floor + cap + floor).

    The law's eta = mu(I_delta) p_+ / g_delta with g_delta = sqrt(|gamma_dot|^2 + delta^2) (``LAWS[p.law]``;
    Jop's is split so only its yield part needs regularising), then the smooth cap and the floor.
    As a max (large m) the floor acts only where mu(I) p / |gamma_dot| falls below eta_min (thin, fast,
    low-pressure flow); added (m = 1) it also stiffens every fast flow by eta_min |gamma_dot|.
    ``p`` holds law, mu_s, mu_2, I_0, d_star, phi, delta, p_min, eta_max, cap_exponent, eta_min, floor and
    floor_exponent (``parameter_values`` of the case's `physics` and `regularisation` blocks).
    """
    p_plus = pressure_floor(pressure, p.p_min)
    g_delta = sqrt(gamma_dot_sq + p.delta * p.delta)
    eta = LAWS[p.law].viscosity(g_delta, p_plus, p)
    n = p.cap_exponent
    capped = (eta ** (-n) + p.eta_max ** (-n)) ** (-1.0 / n)
    floor = viscosity_floor(g_delta, p)
    m = p.floor_exponent
    if m == 1.0:
        return capped + floor
    return (capped ** m + floor ** m) ** (1.0 / m)


def bagnold(z, h, theta, mu_s, mu_2, I_0, d_star, phi):
    """Steady uniform layer on an incline (docs/collapse.md §6.1, T1), dimensionless.

    I_theta = I_0 (tan theta - mu_s)/(mu_2 - tan theta);
    u(z) = (2/3) (I_theta/d*) sqrt(phi cos theta) [h^{3/2} - (h - z)^{3/2}];  p = cos theta (h - z).
    Returns (u, p, I_theta).
    """
    t = np.tan(theta)
    if not mu_s < t < mu_2:
        raise ValueError(f"tan(theta) = {t:.4g} must lie in (mu_s, mu_2) = ({mu_s}, {mu_2}) for a steady flow")
    I_theta = I_0 * (t - mu_s) / (mu_2 - t)
    depth = np.maximum(h - np.asarray(z, dtype=float), 0.0)
    u = (2.0 / 3.0) * (I_theta / d_star) * np.sqrt(phi * np.cos(theta)) * (h ** 1.5 - depth ** 1.5)
    return u, np.cos(theta) * depth, I_theta


def shear_rate_at_stress(tau, pressure, p, iterations=200):
    """|gamma_dot| at which the regularised law carries the shear stress ``tau`` (NumPy, by bisection).

    eta(g^2, P) g rises monotonically with g for every law here, so the root is unique; without a
    viscosity floor it stays below mu_2 p_+ (Jop), and a larger stress raises ValueError."""
    tau = np.asarray(tau, dtype=float)
    lo = np.zeros_like(tau)
    hi = np.ones_like(tau)
    for _ in range(60):
        short = viscosity(hi * hi, pressure, p) * hi < tau
        if not np.any(short):
            break
        hi = np.where(short, 2.0 * hi, hi)
    else:
        raise ValueError(f"a shear stress up to {tau.max():.4g} at pressure {pressure:.4g} is more than the "
                         f"law can carry (mu_2 p = {p.mu_2 * pressure:.4g} without a viscosity floor)")
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        low = viscosity(mid * mid, pressure, p) * mid < tau
        lo, hi = np.where(low, mid, lo), np.where(low, hi, mid)
    return 0.5 * (lo + hi)


def vertical_pipe(r, geometry, pressure, p, radius=1.0, panels=4000, order=8):
    """Fully developed flow down a vertical pipe (axisymmetric) or channel (planar) of half-width ``radius``
    (docs/collapse.md §6.1, T2), dimensionless, at a uniform pressure and no mean pressure gradient.

    Gravity is carried by the wall shear: d(w tau)/dr = w, w = r or 1, so tau_rz = r/2 (pipe) or r
    (channel); |gamma_dot|(r) inverts tau = eta(gamma_dot^2, P) gamma_dot for the regularised law ``p``,
    and u_z(r) = -int_r^R |gamma_dot| ds (no slip at the wall, downward). With eta_max -> inf and
    delta -> 0 the core r < r_c = mu_s P / k (k = 1/2 or 1) moves as a plug.
    Returns u_z at ``r`` (Gauss-Legendre on ``panels`` panels; the plug's edge falls inside one)."""
    k = 0.5 if geometry == "axisymmetric" else 1.0
    r = np.asarray(r, dtype=float)
    nodes, weights = np.polynomial.legendre.leggauss(order)
    edges = np.linspace(0.0, radius, panels + 1)

    def integral(a, b):  # int_a^b |gamma_dot| ds, elementwise, one Gauss rule per pair
        s = 0.5 * (a + b)[..., None] + 0.5 * (b - a)[..., None] * nodes
        return 0.5 * (b - a) * (shear_rate_at_stress(k * s, pressure, p) * weights).sum(axis=-1)

    per_panel = integral(edges[:-1], edges[1:])
    from_edge_to_wall = np.concatenate([np.cumsum(per_panel[::-1])[::-1], [0.0]])
    upper = np.minimum(np.searchsorted(edges, r, side="right"), panels)
    return -(integral(r, edges[upper]) + from_edge_to_wall[upper])


def parameter_values(physics, regularisation=None):
    """The rheology's plain floats (and its law's name) for a case's ``physics`` and ``regularisation``
    blocks, derived values included: the one place a case becomes the parameter set ``p`` of ``viscosity``
    and ``friction`` (the forms turn the floats into fem.Constant; the depth-averaged model needs no
    regularisation)."""
    ph, reg = physics, regularisation
    values = {"law": ph.law, "mu_s": ph.mu_s, "mu_2": ph.mu_2, "I_0": ph.I_0, "d_star": ph.d_star, "phi": ph.phi,
              "alpha": ph.alpha, "mu_inf": ph.mu_inf}
    if reg is not None:
        values.update(delta=reg.delta, p_min=reg.p_min, eta_max=reg.eta_max, cap_exponent=reg.cap_exponent,
                      floor_exponent=reg.floor_exponent, floor=reg.floor, eta_min=reg.eta_min_scale * ph.d_star ** 1.5)
    return derived(values)


def derived(values):
    """``values`` with what follows from them filled in where absent: I_1N (the lower bound of the
    well-posed range, which the diagnostics use whatever the law) and the law's own constants."""
    values = dict(values)
    values.setdefault("law", "jop")
    if "I_1N" not in values:
        values["I_1N"] = lower_well_posed_bound(values["mu_s"], values["mu_2"], values["I_0"],
                                                values.get("mu_inf", 0.0))
    law = get_law(values["law"])
    values.update({k: v for k, v in law.constants(values).items() if k not in values})
    return values


def parameters(**values):
    """The parameter set ``p`` (a namespace of floats) of ``viscosity`` and ``friction``, derived values
    filled in (``derived``)."""
    return SimpleNamespace(**derived(values))
