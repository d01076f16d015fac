"""Closures of Fang's dense-flow model on the inclined moving plane, dimensionless (docs/incline.md §3).

Glossary (paper symbol -> name here -> meaning):

    y        y            distance from the plane over the layer depth L (0 plane, 1 free surface)
    u        u            velocity along the plane over the belt speed V0 (positive with the belt)
    nu       nu = nu_m n  solid volume fraction; ``n`` = nu / nu_m is the unknown
    1 - nu   porosity
    T        T            turbulent coldness theta^T / theta^M (coldness convention, docs/incline.md §3.4)
    e        e            dimensionless turbulent dissipation eps-bar (first-order model)
    k        tke          dimensionless turbulent kinetic energy (n - 1)^2
    sigma    sigma        belt slip ratio V_s / V0; u(0) = sigma
    varsigma varsigma     boundary energy-source factor in T(0) = T_b + varsigma (1 - sigma)^2
    varsigma' varsigma_prime  same for e(0) = eps_b + varsigma' (1 - sigma)^2
    Xi_1     Xi_1         viscous stress group of (46)
    Xi_2     Xi_2         turbulent production group of (48)/(49)
    chi      chi          configurational-pressure group of (47)
    S_1, S_2 S_1, S_2     internal-friction groups in (46) and (47)
    xi       xi           zero-order dissipation coefficient, dissipation = xi T'^2
    kappa    kappa        first-order branch constant, e' = kappa T'
    G_x, G_y G_x, G_y     gravity numbers along and across the plane (project choice, docs/incline.md §3.5)

Every function is pure and written with arithmetic only, so it takes UFL expressions (inside the
forms) and NumPy arrays (the solve_bvp peer, unit tests) alike. ``p`` is any object with the
parameter attributes: floats or ``dolfinx.fem.Constant``.
"""


def n_b(p):
    """Dimensionless volume fraction at the plane, nu_b / nu_m."""
    return p.nu_b / p.nu_m


def n_inf(p):
    """Dimensionless random-close-packing limit nu_inf / nu_m, where the viscosity diverges."""
    return p.nu_inf / p.nu_m


def viscosity_divergence(n, p):
    """M(n) = (n_inf - n)^-8: the shared factor of the laminar and turbulent viscosities (28)."""
    return (n_inf(p) - n) ** -8


def porosity_factor(n, p):
    """F(n) = ((1 - nu_m n) / (1 - nu_s))^2, the stiffness factor's porosity dependence (q = 2)."""
    return ((1 - p.nu_m * n) / (1 - p.nu_s)) ** 2


def porosity_factor_slope(n, p):
    """dF/dn."""
    return -2 * p.nu_m * (1 - p.nu_m * n) / (1 - p.nu_s) ** 2


def regularised_sign(w, p):
    """sgn_delta(w) = w / sqrt(w^2 + delta^2), the friction direction sgn(u')."""
    return w / (w * w + p.delta * p.delta) ** 0.5


def shear_stress(n, T, du, p):
    """Bracket of (46): Xi_1 M(n)(1 + T) u' + S_1 F(n) sgn_delta(u')."""
    return p.Xi_1 * viscosity_divergence(n, p) * (1 + T) * du + p.S_1 * porosity_factor(n, p) * regularised_sign(du, p)


def normal_stress(n, T, p):
    """Bracket of (47): chi n (1 - n)(1 + T) + S_2 F(n) (configurational pressure + friction)."""
    return p.chi * n * (1 - n) * (1 + T) + p.S_2 * porosity_factor(n, p)


def normal_stress_slope(n, T, p):
    """G_n = d(normal_stress)/dn; (47) is well posed for n only while G_n < 0."""
    return p.chi * (1 - 2 * n) * (1 + T) + p.S_2 * porosity_factor_slope(n, p)


def normal_stress_T_slope(n, p):
    """d(normal_stress)/dT = chi n (1 - n) (normal_stress is affine in T)."""
    return p.chi * n * (1 - n)


def gravity_x(n, p):
    """Right-hand side of (46): the down-slope weight G_x n sin(theta)."""
    return p.G_x * n * p.sin_theta


def gravity_y(n, p):
    """Right-hand side of (47): the plane-normal weight G_y n cos(theta)."""
    return p.G_y * n * p.cos_theta


def production(n, T, du, p):
    """Turbulent production Xi_2 M(n) T u'^2 (turbulent viscosity only, no laminar part)."""
    return p.Xi_2 * viscosity_divergence(n, p) * T * du * du


def dissipation_zero_order(dT, p):
    """Zero-order dissipation xi T'^2 (vanishes at the free surface, where T' = 0)."""
    return p.xi * dT * dT


def dissipation_first_order(n, e):
    """First-order dissipation n e."""
    return n * e


def dissipation(model, n, dT, e, p):
    """The dissipation in the T equation of ``model``: xi T'^2 (zero_order), n e (first_order), 0 (laminar)."""
    if model == "zero_order":
        return dissipation_zero_order(dT, p)
    if model == "first_order":
        return dissipation_first_order(n, e)
    return 0.0 * n


def turbulent_kinetic_energy(n):
    """k-bar = (n - 1)^2 (k = alpha (nu - nu_m)^2, eq. 31)."""
    return (n - 1) ** 2


def plane_coldness(p):
    """T(0) = T_b + varsigma (1 - sigma)^2: the plane as a source of turbulent energy."""
    return p.T_b + p.varsigma * (1 - p.sigma) ** 2


def plane_dissipation(p):
    """e(0) = eps_b + varsigma' (1 - sigma)^2."""
    return p.eps_b + p.varsigma_prime * (1 - p.sigma) ** 2


def plane_conditions(p):
    """The plane's values (50), per field: u(0) = sigma, n(0) = n_b, T(0) = T_0, e(0) = e_0."""
    return {"u": p.sigma, "n": n_b(p), "T": plane_coldness(p), "e": plane_dissipation(p)}
