"""The regularised mu(I) rheology (spec section 3.1): pure functions of UFL expressions or NumPy arrays.

Dimensionless throughout (spec 3.5): lengths in r0, velocities in sqrt(g r0), pressure in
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

from fem_granular.ufl_ops import log, maximum, minimum, sqrt, where_lt


def pressure_floor(p, p_min):
    """p_+ = 1/2 (p + sqrt(p^2 + p_min^2)): smooth, positive, = p for p >> p_min."""
    return 0.5 * (p + sqrt(p * p + p_min * p_min))


def inertial_number(gamma_dot, p_plus, d_star, phi):
    """I = |gamma_dot| d* / sqrt(phi p*) (grain density in I, bulk density in the pressure scale)."""
    return gamma_dot * d_star / sqrt(phi * p_plus)


def _jop_numerator(I, mu_s, mu_2, I_0, mu_inf=None):
    """mu_s I_0 + mu_2 I (+ mu_inf I^2): Jop's mu(I) times (I_0 + I), the one place the law is written."""
    numerator = mu_s * I_0 + mu_2 * I
    return numerator if mu_inf is None else numerator + mu_inf * I * I


def regularised_inertial_number(gamma_dot_sq, pressure, p):
    """I_delta = sqrt(|gamma_dot|^2 + delta^2) d* / sqrt(phi p_+), the inertial number the regularised
    viscosity sees, from the case's parameter set ``p`` (UFL): the diagnostics' and the fields' I."""
    p_plus = pressure_floor(pressure, p.p_min)
    return inertial_number(sqrt(gamma_dot_sq + p.delta ** 2), p_plus, p.d_star, p.phi)


def mu_jop(I, mu_s, mu_2, I_0):
    """mu(I) = mu_s + (mu_2 - mu_s) / (I_0/I + 1), written as (mu_s I_0 + mu_2 I)/(I_0 + I) (finite at I = 0)."""
    return _jop_numerator(I, mu_s, mu_2, I_0) / (I_0 + I)


def mu_barker_gray(I, mu_s, mu_2, I_0, alpha, mu_inf, I_1N, A_minus):
    """Barker & Gray 2017: sqrt(alpha / ln(A_-/I)) below I_1N, (mu_s I_0 + mu_2 I + mu_inf I^2)/(I_0 + I) above."""
    high = _jop_numerator(I, mu_s, mu_2, I_0, mu_inf) / (I_0 + I)
    low = sqrt(alpha / log(A_minus / minimum(maximum(I, 1e-300), I_1N)))  # (I <= I_1N keeps the log positive)
    return where_lt(I, I_1N, low, high)


def mu_prime_over_mu(I, mu_s, mu_2, I_0, mu_inf=0.0):
    """nu(I) = I mu'(I) / mu(I) of the high-I branch (NumPy only)."""
    I = np.asarray(I, dtype=float)
    numerator = _jop_numerator(I, mu_s, mu_2, I_0, mu_inf)
    mu = numerator / (I_0 + I)
    dmu = ((mu_2 + 2 * mu_inf * I) * (I_0 + I) - numerator) / (I_0 + I) ** 2
    return I * dmu / mu, mu


def ill_posedness(I, mu_s, mu_2, I_0, mu_inf=0.0):
    """Barker & Gray 2017 eq. 3.9: C(I) = 4 nu^2 - 4 nu + mu^2 (1 - nu/2)^2; well posed iff C < 0."""
    nu, mu = mu_prime_over_mu(I, mu_s, mu_2, I_0, mu_inf)
    return 4 * nu * nu - 4 * nu + mu * mu * (1 - nu / 2) ** 2


def well_posed_range(mu_s, mu_2, I_0, mu_inf=0.0, lo=1e-9, hi=1e3, samples=4000):
    """(I_1N, I_2N): the roots of C(I) on a log scan refined by bisection (spec 2.1); None if never well posed."""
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


def barker_gray_constants(mu_s, mu_2, I_0, alpha=1.9, mu_inf=0.0):
    """(I_1N, A_-) with A_- = I_1N exp[alpha (I_0 + I_1N)^2 / (mu_s I_0 + mu_2 I_1N + mu_inf I_1N^2)^2]."""
    bounds = well_posed_range(mu_s, mu_2, I_0, mu_inf)
    if bounds is None:
        raise ValueError(f"mu(I) with mu_s={mu_s}, mu_2={mu_2}, I_0={I_0} is nowhere well posed")
    I1 = bounds[0]
    A = I1 * np.exp(alpha * (I_0 + I1) ** 2 / (mu_s * I_0 + mu_2 * I1 + mu_inf * I1 * I1) ** 2)
    return I1, float(A)


def stop_friction(H, mu_s, mu_2, L):
    """Static friction of a layer H thick (Pouliquen 1999's h_stop law inverted, mu_s = tan theta_1, mu_2 = tan
    theta_2): mu_s + (mu_2 - mu_s) / (1 + H/L); -> mu_s for H >> L, mu_2 for H -> 0 (NumPy or UFL)."""
    return mu_s + (mu_2 - mu_s) / (1.0 + H / L)


def friction(I, p):
    """mu(I) for the parameter set ``p`` (a namespace with law, mu_s, mu_2, I_0, and the Barker-Gray constants)."""
    if p.law == "barker_gray":
        return mu_barker_gray(I, p.mu_s, p.mu_2, p.I_0, p.alpha, p.mu_inf, p.I_1N, p.A_minus)
    return mu_jop(I, p.mu_s, p.mu_2, p.I_0)


def viscosity_floor(rate, p):
    """The floor eta_min at shear rate ``rate``: constant (floor "lagree"), or the collisional
    eta_min rate sqrt(d*) = d*^2 rate (floor "bagnold"), the two equal at the grain rate d*^-1/2."""
    return p.eta_min * sqrt(p.d_star) * rate if p.floor == "bagnold" else p.eta_min


def viscosity(gamma_dot_sq, pressure, p):
    """Regularised granular viscosity eta(|gamma_dot|^2, p) (spec 3.1: R1 + p floor + smooth cap + floor).

    Jop law, split so only the yield part needs regularising:
        eta = mu_s p_+ / g_delta + (mu_2 - mu_s) p_+ / (I_0 sqrt(phi p_+)/d* + g_delta),
    with g_delta = sqrt(|gamma_dot|^2 + delta^2). Barker-Gray: mu(I_delta) p_+ / g_delta.
    As a max (large m) the floor acts only where mu(I) p / |gamma_dot| falls below eta_min (thin, fast,
    low-pressure flow); added (m = 1) it also stiffens every fast flow by eta_min |gamma_dot|.
    ``p`` holds law, mu_s, mu_2, I_0, d_star, phi, delta, p_min, eta_max, cap_exponent, eta_min, floor and
    floor_exponent (the case's `regularisation` block: problem.rheology_values).
    """
    p_plus = pressure_floor(pressure, p.p_min)
    g_delta = sqrt(gamma_dot_sq + p.delta * p.delta)
    if p.law == "barker_gray":
        eta = friction(inertial_number(g_delta, p_plus, p.d_star, p.phi), p) * p_plus / g_delta
    else:
        eta = p.mu_s * p_plus / g_delta + (p.mu_2 - p.mu_s) * p_plus / (
            p.I_0 * sqrt(p.phi * p_plus) / p.d_star + g_delta)
    n = p.cap_exponent
    capped = (eta ** (-n) + p.eta_max ** (-n)) ** (-1.0 / n)
    floor = viscosity_floor(g_delta, p)
    m = p.floor_exponent
    if m == 1.0:
        return capped + floor
    return (capped ** m + floor ** m) ** (1.0 / m)


def bagnold(z, h, theta, mu_s, mu_2, I_0, d_star, phi):
    """Steady uniform layer on an incline (spec 4, T1, the corrected formula), dimensionless.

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
    (spec 4, T2), dimensionless, at a uniform pressure and no mean pressure gradient.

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


def parameters(**values):
    """A namespace of rheology parameters with the Barker-Gray constants filled in when needed."""
    p = SimpleNamespace(**values)
    if getattr(p, "law", "jop") == "barker_gray" and not hasattr(p, "I_1N"):
        p.I_1N, p.A_minus = barker_gray_constants(p.mu_s, p.mu_2, p.I_0, p.alpha, p.mu_inf)
    return p
