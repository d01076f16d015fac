"""Checks of the analytic vibro-cell references (docs/vibrocell.md §6.1-§6.3); pure numpy/scipy, no dolfinx."""

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_bvp, solve_ivp

from fem_granular.scenes.vibrocell import reference as ref

# docs/vibrocell.md §6.3 reference numbers: (alpha, N_A) -> fractions xi/xi0 and T* there (digits as printed)
PROFILE = {
    (0.9, 2.0): ([0.5, 0.1, 0.01, 1e-3, 1e-4], ["13.9367", "13.1322", "17.1807", "22.7207", "30.0502"]),
    (0.98, 1.0): ([0.5, 0.1, 0.01], ["201.234", "205.41", "215.37"]),
}
Z_ROUNDED = {  # the z* = z(xi) printed next to them
    (0.9, 2.0): ["12.515", "33.071", "67.65", "113.29", "173.66"],
    (0.98, 1.0): ["140.66", "466.9", "951.2"],
}


def half_unit(printed: str) -> float:
    """Half a unit in the last printed digit of ``printed``."""
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    return 0.5 * 10.0 ** (-decimals)


def agrees(value, printed: str) -> bool:
    return abs(value - float(printed)) <= half_unit(printed) * (1 + 1e-9)


@pytest.fixture(scope="module")
def col09():
    return ref.dilute_column(0.9, 2.0, 3.0)


@pytest.fixture(scope="module")
def col098():
    return ref.dilute_column(0.98, 1.0, 3.0)


# --- coefficients and units -------------------------------------------------------------------------


@pytest.mark.parametrize(
    "alpha, c, zeta, eta, kappa, mu",
    [
        (0.98, "-0.009078", "0.016486", "1.008269", "1.009868", "0.020566"),
        (0.90, "-0.029121", "0.078951", "1.043320", "1.068491", "0.115695"),
        (0.80, "-0.025154", "0.149646", "1.092221", "1.186024", "0.271521"),
    ],
)
def test_dilute_star_matches_the_printed_table(alpha, c, zeta, eta, kappa, mu):
    """The phi = 0 rows of the table of docs/vibrocell.md §3.5 (GD99 at phi -> 0 = Brey 1998, §3.6)."""
    s = ref.dilute_star(alpha)
    for got, printed in [(s.c_star, c), (s.zeta_star, zeta), (s.eta_star, eta), (s.kappa_star, kappa), (s.mu_star, mu)]:
        assert agrees(got, printed), (got, printed)


def test_unit_conversions():
    assert ref.phi_from_n(6.0 / math.pi) == pytest.approx(1.0, rel=1e-15)
    assert ref.n_from_phi(ref.phi_from_n(0.3)) == pytest.approx(0.3, rel=1e-15)
    assert ref.load_from_NA(38.79) == pytest.approx(20.31, abs=5e-3)  # docs/vibrocell.md §6.7: N = 256 grains
    assert ref.NA_from_load(ref.load_from_NA(2.0)) == pytest.approx(2.0, rel=1e-15)
    assert ref.number_from_fem(ref.fem_from_number(1.7)) == pytest.approx(1.7, rel=1e-15)
    # the base flux is linear in the contact density: J* (FEM) = (pi/6) J (number units)
    J = ref.base_energy_flux(0.07, 20.0, 3.0, 0.8)
    J_fem = ref.base_energy_flux(ref.phi_from_n(0.07), 20.0, 3.0, 0.8)
    assert J_fem == pytest.approx(float(ref.fem_from_number(J)), rel=1e-15)
    # e_b = 1: J_in = 2 rho V^2 sqrt(2 Theta/pi) (docs/vibrocell.md §3.7); e_b < 1: zero at the thermostat Theta_b
    assert ref.base_energy_flux(0.3, 5.0, 2.0) == pytest.approx(2 * 0.3 * 4 * math.sqrt(10 / math.pi), rel=1e-15)
    e_b, V = 0.7, 2.0
    Theta_b = (1 + 3 * e_b) * V**2 / (2 * (1 - e_b))
    assert abs(ref.base_energy_flux(0.3, Theta_b, V, e_b)) < 1e-12


# --- docs/vibrocell.md §6.3 reference numbers -----------------------------------------------------


def assert_profile_as_printed(c, key):
    """T and z at the printed fractions xi/xi0 of the column ``key`` = (alpha, N_A), digits as printed."""
    fr, Ts = PROFILE[key]
    xi = key[1] * np.array(fr)
    for got, printed in (*zip(c.T_xi(xi), Ts), *zip(c.z_of_xi(xi), Z_ROUNDED[key])):
        assert agrees(got, printed), (got, printed)


def test_printed_numbers_alpha_09(col09):
    c = col09
    assert agrees(c.T0, "26.05536")
    assert agrees(c.n0, "0.076760")
    assert agrees(c.phi0, "0.040191")
    assert_profile_as_printed(c, (0.9, 2.0))
    assert agrees(c.top_slope, "0.1214")
    assert agrees(c.T_min, "12.436")
    assert agrees(c.z_min, "22.13")
    assert 12.515 < c.z_min < 33.071  # docs/vibrocell.md §6.3: the minimum lies between the first two profile points


def test_printed_numbers_alpha_098(col098):
    c = col098
    assert agrees(c.T0, "206.4669")
    assert_profile_as_printed(c, (0.98, 1.0))
    assert agrees(c.top_slope, "0.0208")
    # near-elastic isothermal estimate (docs/vibrocell.md §6.3): 204.79 by the formula, within 1 % of T0
    est = ref.near_elastic_isothermal_T(0.98, 1.0, 3.0)
    assert agrees(est, "204.79")
    assert abs(est / c.T0 - 1) < 0.01


@pytest.mark.parametrize("e_b", [1.0, 0.8])
def test_base_condition_and_profiles_by_xi(e_b):
    c = ref.dilute_column(0.9, 2.0, 3.0, e_b=e_b)
    assert c.q0 == pytest.approx(float(ref.base_energy_flux(c.n0, c.T0, 3.0, e_b)), rel=1e-13)
    assert c.n0 * c.T0 == pytest.approx(2.0, rel=1e-15)  # p(0) = m g N_A
    assert c.T(np.array([0.0]))[0] == pytest.approx(c.T0, rel=1e-14)
    assert c.phi(np.array([0.0]))[0] == pytest.approx(c.phi0, rel=1e-14)


# --- independent checks ---------------------------------------------------------------------------


@pytest.mark.parametrize("alpha, N_A, e_b, mu_term", [(0.9, 2.0, 1.0, True), (0.9, 2.0, 1.0, False), (0.8, 1.0, 0.7, True)])
def test_pointwise_balance_laws_in_z(alpha, N_A, e_b, mu_term):
    """Finite differences of the z-callables (through the inverse of z(xi)) satisfy hydrostatics,
    the heat-flux law with the mu term, and the energy balance dq/dz = -c1 n^2 T^{3/2}."""
    c = ref.dilute_column(alpha, N_A, 3.0, e_b=e_b, mu_term=mu_term)
    z = np.array([0.5, 3.0, 10.0, 25.0, 60.0, 150.0])
    h = 2e-4  # central differences: truncation ~(h/L)^2, rounding ~1e-16/h
    zz = np.concatenate([z - h, z, z + h])
    T, n, q = (f(zz).reshape(3, -1) for f in (c.T, c.n, c.q))
    d = lambda a: (a[2] - a[0]) / (2 * h)  # noqa: E731
    p = n * T
    assert np.allclose(d(p), -n[1], rtol=1e-7, atol=0)
    flux = ref.dilute_heat_flux(T[1], d(T), n[1], d(n), c.kappa_star, c.mu_star)
    # at the top q -> 0 by cancellation of its two terms: measure the error against their size
    scale = ref.dilute_heat_flux(T[1], np.abs(d(T)), n[1], np.abs(d(n)), -c.kappa_star, -c.mu_star)
    rounding = ref.K_COND * np.sqrt(T[1]) * (c.kappa_star + c.mu_star) * T[1] * 1e-15 / h
    assert np.all(np.abs(flux - q[1]) <= 1e-7 * scale + rounding)
    assert np.allclose(d(q), -ref.dilute_dissipation(n[1], T[1], c.zeta_star), rtol=1e-6, atol=0)
    assert np.allclose(d(T), c.dTdz(z), rtol=1e-7, atol=1e-10)


@pytest.mark.parametrize("alpha, N_A, H", [(0.9, 2.0, 400.0), (0.98, 1.0, 3000.0)])
def test_solve_bvp_in_z_agrees(alpha, N_A, H):
    """Independent solution: solve_bvp on the z-system (T, ln p, q) with the base flux, p(0) = N_A
    and zero flux at a far top, from an isothermal guess."""
    V = 3.0
    s = ref.dilute_star(alpha)
    col = ref.dilute_column(alpha, N_A, V)

    def rhs(z, y):
        return ref.dilute_column_ode_rhs(z, y, s.kappa_star, s.mu_star, s.zeta_star)

    def bc(ya, yb):
        T0, p0 = ya[0], math.exp(ya[1])
        return np.array([ya[1] - math.log(N_A), ya[2] - ref.base_energy_flux(p0 / T0, T0, V), yb[2]])

    z = np.linspace(0.0, H, 200)
    Tg = ref.near_elastic_isothermal_T(alpha, N_A, V)
    guess = np.vstack([np.full_like(z, Tg), math.log(N_A) - z / Tg, np.zeros_like(z)])
    sol = solve_bvp(rhs, bc, z, guess, tol=1e-9, max_nodes=100000)
    assert sol.status == 0, sol.message
    assert sol.sol(0.0)[0] == pytest.approx(col.T0, rel=1e-9)
    zz = np.linspace(0.0, 0.5 * H, 11)
    assert np.allclose(sol.sol(zz)[0], col.T(zz), rtol=1e-8, atol=0)
    assert np.allclose(np.exp(sol.sol(zz)[1]), col.xi(zz), rtol=1e-7, atol=0)
    assert np.allclose(sol.sol(zz)[2], col.q(zz), rtol=1e-6, atol=1e-9 * col.q0)


def test_height_of_mass_level_by_quadrature(col09):
    """z(xi) = int_xi^xi0 T/xi' dxi' by adaptive quadrature, and the inverse xi(z) round trip."""
    xi = 2.0 * np.array([0.9, 0.5, 0.1, 1e-2, 1e-4, 1e-7])
    for x, zc in zip(xi, col09.z_of_xi(xi)):
        zq = quad(lambda u: float(col09.T_xi(math.exp(u))), math.log(x), math.log(2.0), epsabs=0, epsrel=1e-13, limit=200)[0]
        assert zc == pytest.approx(zq, rel=1e-12)
    z = np.array([0.0, 1e-6, 0.3, 7.0, 22.0, 140.0, 1e3, 1e5])
    assert np.allclose(col09.z_of_xi(col09.xi(z)), z, rtol=1e-13, atol=1e-12)


def test_thermal_inversion_and_top(col09):
    c = col09
    # top slope dT/dz -> mu*/(kappa* - mu*): closed form at great height and finite differences
    assert c.top_slope == pytest.approx(c.mu_star / (c.kappa_star - c.mu_star), rel=1e-15)
    zt = np.array([1e4 - 1.0, 1e4 + 1.0])
    assert (np.diff(c.T(zt))[0] / 2.0) == pytest.approx(c.top_slope, rel=1e-8)
    # the minimum: dT/dz = 0 there, T larger on both sides
    assert abs(c.dTdz(np.array([c.z_min]))[0]) < 1e-12
    assert np.all(c.T(np.array([c.z_min - 0.5, c.z_min + 0.5])) > c.T_min)
    assert c.T(np.array([c.z_min]))[0] == pytest.approx(c.T_min, rel=1e-13)
    # q -> 0 at the top, as xi^{2p+2}
    xi = np.array([1e-6, 1e-7])
    ratio = c.q_xi(xi[1]) / c.q_xi(xi[0])
    assert ratio == pytest.approx(0.1 ** (2 * c.order + 2), rel=1e-9)


def test_mu_zero_column_is_flat_at_top():
    c = ref.dilute_column(0.9, 2.0, 3.0, mu_term=False)
    assert c.mu_star == 0.0 and c.order == 0.0 and c.top_slope == 0.0
    assert math.isinf(c.z_min)
    T = c.T(np.array([0.0, 50.0, 200.0, 2000.0]))
    assert np.all(np.diff(T) < 0)  # monotone cooling with height, no inversion
    assert T[-1] == pytest.approx(c.T_min, rel=1e-12)  # B^2, the isothermal top
    assert c.T0 != pytest.approx(ref.dilute_column(0.9, 2.0, 3.0).T0, rel=1e-3)


# --- docs/vibrocell.md §6.2 isothermal atmosphere -------------------------------------------------


def test_atmosphere_integrand_is_cs_dpZ_over_phi():
    s = np.linspace(0.01, 0.6, 25)
    g0 = lambda x: (1 - x / 2) / (1 - x) ** 3  # noqa: E731  (docs/vibrocell.md §3.2, CS branch)
    pZ = lambda x: x * (1 + 4 * x * g0(x))  # noqa: E731
    h = 1e-20
    dpZ = np.imag(pZ(s + 1j * h)) / h  # complex step: exact to rounding
    assert np.allclose(ref.cs_atmosphere_integrand(s), dpZ / s, rtol=1e-13, atol=0)
    assert np.allclose(ref.cs_compressibility(s), 1 + 4 * s * g0(s), rtol=1e-14)
    # the closed-form y(phi) against quadrature of the integrand
    a = ref.isothermal_atmosphere(1.3, 0.5)
    for phi in [0.2, 0.05, 1e-3]:
        yq = 1.3 * quad(ref.cs_atmosphere_integrand, phi, a.phi0, epsabs=0, epsrel=1e-13)[0]
        assert float(a.y_of_phi(phi)) == pytest.approx(yq, rel=1e-12)


@pytest.mark.parametrize(
    "Theta0, Phi, H, dense",
    [
        (1.0, 0.5, math.inf, True),
        (1.0, 0.5, 3.0, True),
        (0.5, 0.2, 10.0, True),
        (10.0, 0.01, 5.0, True),
        (2.0, 0.3, math.inf, False),
        (2.0, 0.3, 1.0, False),
    ],
)
def test_isothermal_atmosphere_mass_and_hydrostatics(Theta0, Phi, H, dense):
    a = ref.isothermal_atmosphere(Theta0, Phi, H, dense=dense)
    top = H if math.isfinite(H) else 80.0 * Theta0
    mass = quad(a.phi, 0.0, top, epsabs=1e-15, epsrel=1e-13, limit=200)[0]
    assert mass == pytest.approx(Phi, rel=1e-11)
    y = np.linspace(0.02, min(top, 20.0) - 0.02, 9)
    h = 1e-3
    dp = (a.pressure(y + h) - a.pressure(y - h)) / (2 * h)
    assert np.allclose(dp, -a.phi(y), rtol=2e-6, atol=0)  # FD truncation ~h^2
    assert float(a.phi(0.0)) == pytest.approx(a.phi0, rel=1e-14)
    if math.isfinite(H):
        assert float(a.phi(H)) == pytest.approx(a.phi_H, rel=1e-12)
        assert float(a.pressure(0.0)) - float(a.pressure(H)) == pytest.approx(Phi, rel=1e-12)
    assert np.allclose(a.y_of_phi(a.phi(y)), y, rtol=1e-13, atol=1e-13)
    if not dense:
        assert np.allclose(a.phi(y), a.phi0 * np.exp(-y / Theta0), rtol=1e-15)


def test_dense_atmosphere_limits():
    dilute = ref.isothermal_atmosphere(5.0, 1e-6, math.inf, dense=False)
    dense = ref.isothermal_atmosphere(5.0, 1e-6, math.inf, dense=True)
    assert dense.phi0 == pytest.approx(dilute.phi0, rel=1e-5)  # Z = 1 + 4 phi + ...
    with pytest.raises(ValueError):
        ref.isothermal_atmosphere(0.01, 0.3, 50.0, dense=True)  # would pass the CS branch (0.49)


# --- docs/vibrocell.md §6.1 Haff ----------------------------------------------------------------------


def test_haff_law():
    phi, Theta0 = 0.1, 2.0
    zeta_star = ref.dilute_star(0.9).zeta_star
    zeta0 = float(ref.haff_cooling_rate(phi, zeta_star, Theta0))
    law = ref.haff(Theta0, zeta0)
    assert law.t0 == pytest.approx(2.0 / zeta0, rel=1e-15)
    assert float(law.zeta(Theta0)) == pytest.approx(zeta0, rel=1e-15)
    # (3/2) phi dTheta/dt = -Gamma* with Gamma* = (144/(5 sqrt pi)) zeta* phi^2 Theta^{3/2}
    gamma = lambda th: 144 / (5 * math.sqrt(math.pi)) * zeta_star * phi**2 * th**1.5  # noqa: E731
    t = np.linspace(0.0, 5.0 * law.t0, 6)
    sol = solve_ivp(lambda _, y: [-gamma(y[0]) / (1.5 * phi)], (0, t[-1]), [Theta0], t_eval=t, rtol=1e-12, atol=1e-14)
    assert np.allclose(sol.y[0], law.Theta(t), rtol=1e-9)
    assert float(law(law.t0)) == pytest.approx(Theta0 / 4, rel=1e-15)
    # JR form (c* = 0, zeta* = (5/12)(1 - e^2) g0): (8/sqrt pi)(1 - e^2) phi g0 sqrt(Theta)
    e, g0 = 0.9, 1.3
    jr = float(ref.haff_cooling_rate(phi, 5 / 12 * (1 - e * e) * g0, Theta0))
    assert jr == pytest.approx(8 / math.sqrt(math.pi) * (1 - e * e) * phi * g0 * math.sqrt(Theta0), rel=1e-14)
