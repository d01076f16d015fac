"""Vibrocell closures (docs/vibrocell.md §3, §6.1): tables, cross-limits, g0 and its cap, UFL."""

import math

import numpy as np
import pytest
import ufl
from scipy.integrate import solve_ivp

from fem_granular import ufl_ops
from fem_granular.scenes.vibrocell.closures import CLOSURES, brey, get_closure, rdf
from fem_granular.scenes.vibrocell.closures import garzo_dufty as gd, jenkins_richman as jr

SQRT_PI = math.sqrt(math.pi)
COEFFICIENTS = ("pressure", "shear_viscosity", "bulk_viscosity", "conductivity", "mu_coefficient", "dissipation",
                "cooling_rate")

# The table of docs/vibrocell.md §3.5, as printed: alpha, phi, c*, zeta*, eta*, gamma*, kappa*, mu*, p*.
GD_TABLE = [
    ("1.00", "0.1", "0", "0", "1.248158", "0.212381", "1.407383", "0", "1.52126"),
    ("0.98", "0.0", "-0.009078", "0.016486", "1.008269", "0", "1.009868", "0.020566", "1"),
    ("0.98", "0.1", "-0.009078", "0.021484", "1.246511", "0.210317", "1.397389", "0.025968", "1.51605"),
    ("0.98", "0.3", "-0.009078", "0.040854", "4.057770", "3.599530", "4.455937", "0.055725", "3.94402"),
    ("0.90", "0.0", "-0.029121", "0.078951", "1.043320", "0", "1.068491", "0.115695", "1"),
    ("0.90", "0.3", "-0.029121", "0.195650", "3.831883", "3.456257", "4.022990", "0.288186", "3.82507"),
    ("0.80", "0.0", "-0.025154", "0.149646", "1.092221", "0", "1.186024", "0.271521", "1"),
]


def _half_ulp(printed):
    """Half a unit in the last printed digit (exact zeros: round-off only)."""
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    return 1e-14 if float(printed) == 0 else 0.5 * 10.0**-decimals + 1e-12


@pytest.mark.parametrize("row", GD_TABLE, ids=lambda row: f"alpha={row[0]},phi={row[1]}")
def test_garzo_dufty_table(row):
    alpha, phi = float(row[0]), float(row[1])
    computed = [gd.c_star(alpha), gd.zeta_star(phi, alpha), gd.eta_star(phi, alpha), gd.gamma_star(phi, alpha),
                gd.kappa_star(phi, alpha), gd.mu_star(phi, alpha), gd.p_star(phi, alpha)]
    names = ("c*", "zeta*", "eta*", "gamma*", "kappa*", "mu*", "p*")
    for name, value, printed in zip(names, computed, row[2:]):
        assert abs(float(value) - float(printed)) <= _half_ulp(printed), (name, float(value), printed)


PHIS = np.array([1e-6, 0.01, 0.05, 0.1, 0.2, 0.3, 0.4, 0.48, 0.5, 0.55, 0.6, 0.62])


def test_jenkins_richman_is_garzo_dufty_at_e_one():
    Theta = np.linspace(0.3, 7.0, PHIS.size)
    for name in ("pressure", "shear_viscosity", "bulk_viscosity", "conductivity"):
        np.testing.assert_allclose(getattr(jr, name)(PHIS, Theta, 1.0), getattr(gd, name)(PHIS, Theta, 1.0),
                                   rtol=1e-13, err_msg=name)
    for name in ("mu_coefficient", "dissipation", "cooling_rate"):
        np.testing.assert_array_equal(getattr(jr, name)(PHIS, Theta, 1.0), 0.0)
        np.testing.assert_allclose(getattr(gd, name)(PHIS, Theta, 1.0), 0.0, atol=1e-15)


def test_jenkins_richman_numbers_at_phi_02():
    """docs/vibrocell.md §3.4 quotes units rho_p d sqrt(Theta) with m = d = 1 (rho_p = 6/pi): ours times 6/pi."""
    phi, m_units = 0.2, 6 / math.pi
    assert jr.shear_viscosity(phi, 1.0, 1.0) == pytest.approx(0.191687029, rel=1e-8)
    for name, printed in (("shear_viscosity", 0.366095), ("bulk_viscosity", 0.202036), ("conductivity", 1.581663)):
        assert abs(getattr(jr, name)(phi, 1.0, 0.9) * m_units - printed) <= 5e-7, name
    # The J, M forms as written in docs/vibrocell.md §3.4 (the module multiplies them out).
    G = phi * rdf.g0(phi)
    assert jr.shear_viscosity(phi, 2.0, 1.0) == pytest.approx(8 * jr.J_factor(G) / (5 * SQRT_PI) * phi * G * 2**0.5,
                                                              rel=1e-14)
    assert jr.conductivity(phi, 2.0, 1.0) == pytest.approx(4 * jr.M_factor(G) / SQRT_PI * phi * G * 2**0.5, rel=1e-14)


def test_jenkins_richman_dilute_limit_is_chapman_enskog():
    assert jr.shear_viscosity(0.0, 1.0, 1.0) == pytest.approx(5 * SQRT_PI / 96, rel=1e-15)
    assert jr.conductivity(0.0, 1.0, 1.0) == pytest.approx(75 * SQRT_PI / 384, rel=1e-15)


@pytest.mark.parametrize("alpha", [0.5, 0.7, 0.8, 0.9, 0.98, 1.0])
def test_garzo_dufty_tends_to_brey(alpha):
    phi = 1e-8
    pairs = ((gd.eta_star, brey.eta_star), (gd.kappa_star, brey.kappa_star), (gd.mu_star, brey.mu_star),
             (gd.zeta_star, brey.zeta_star))
    for dense, dilute in pairs:
        assert abs(dense(phi, alpha) - dilute(alpha)) <= 1e-6 * max(1.0, abs(dilute(alpha))), dense.__name__
    assert gd.gamma_star(phi, alpha) < 1e-14  # ~ 8 phi^2


def test_brey_variants():
    phi, Theta, e = np.array([0.01, 0.1, 0.3, 0.55]), np.array([0.5, 2.0, 5.0, 9.0]), 0.9
    b1, b2, gdc, jrc = CLOSURES["brey"], CLOSURES["jenkins_richman_mu"], CLOSURES["garzo_dufty"], \
        CLOSURES["jenkins_richman"]
    np.testing.assert_allclose(b1.shear_viscosity(phi, Theta, e), 5 * SQRT_PI / 96 * brey.eta_star(e) * Theta**0.5)
    np.testing.assert_allclose(b1.conductivity(phi, Theta, e), 25 * SQRT_PI / 128 * brey.kappa_star(e) * Theta**0.5)
    np.testing.assert_array_equal(b1.bulk_viscosity(phi, Theta, e), 0.0)
    for name in ("pressure", "dissipation", "cooling_rate"):  # Eq. 4 pressure and chi-ful dissipation
        np.testing.assert_allclose(getattr(b1, name)(phi, Theta, e), getattr(gdc, name)(phi, Theta, e), rtol=1e-14)
    mu = 25 * SQRT_PI / 128 * brey.mu_star(e) * Theta**1.5
    for closure in (b1, b2):
        np.testing.assert_allclose(closure.mu_coefficient(phi, Theta, e), mu, rtol=1e-14)
    for name in set(COEFFICIENTS) - {"mu_coefficient"}:
        np.testing.assert_array_equal(getattr(b2, name)(phi, Theta, e), getattr(jrc, name)(phi, Theta, e))


def test_rdf_continuity_and_branches():
    below, above = rdf.g0(np.nextafter(rdf.PHI_F, 0)), rdf.g0(rdf.PHI_F)
    assert above == pytest.approx(5.69163, abs=5e-6)
    assert abs(above - below) < 1e-12
    assert rdf.g0(0.3) == pytest.approx((1 - 0.15) / 0.7**3, rel=1e-15)
    assert rdf.g0(0.55, cap=None) == pytest.approx(5.69163 * 0.15 / 0.09, rel=1e-6)


@pytest.mark.parametrize("cap", [rdf.PHI_CAP, None], ids=["capped", "uncapped"])
def test_rdf_derivative_matches_finite_differences(cap):
    phis = [0.0, 0.1, 0.3, 0.45, 0.489, 0.491, 0.52, 0.58, 0.61, 0.62]
    if cap is not None:
        phis += [0.63, 0.634, 0.635, 0.637, 0.64]
        # on the plateau the slope is below what differences of g0 ~ 170 resolve
        assert 0 <= rdf.dg0_dphi(0.66) < 1e-6 and 0 <= rdf.dg0_dphi(0.7) < 1e-20
    h = 1e-5  # fourth-order central differences, not straddling phi_f
    for phi in phis:
        g = [rdf.g0(phi + k * h, cap=cap) for k in (-2, -1, 1, 2)]
        fd = (g[0] - 8 * g[1] + 8 * g[2] - g[3]) / (12 * h)
        assert rdf.dg0_dphi(phi, cap=cap) == pytest.approx(fd, rel=1e-8, abs=1e-7), phi


def test_rdf_cap_is_finite_monotone_and_harmless_below_062():
    phi = np.linspace(0.0, 0.7, 70001)
    g = rdf.g0(phi)
    assert np.all(np.isfinite(g)) and np.all(np.diff(g) >= 0)
    assert np.all(np.diff(g[phi < 0.66]) > 0)
    assert np.all(np.isfinite(rdf.dg0_dphi(phi))) and np.all(rdf.dg0_dphi(phi) >= 0)
    far = np.array([0.64, 0.7, 1.0, 5.0, 1e6])
    assert np.all(rdf.g0(far) <= rdf.g0_torquato(rdf.PHI_CAP)) and np.all(np.isfinite(rdf.g0(far)))
    assert np.all(rdf.capped_fraction(np.linspace(-1, 10, 1001)) <= rdf.PHI_CAP)  # = where softplus underflows
    assert np.all(rdf.capped_fraction(np.linspace(-1, 0.66, 1001)) < rdf.PHI_CAP)
    low = phi[phi <= 0.62]
    np.testing.assert_allclose(rdf.g0(low), rdf.g0(low, cap=None), rtol=1e-7, atol=0)
    np.testing.assert_array_equal(rdf.g0(low[low < rdf.PHI_F]), rdf.g0_carnahan_starling(low[low < rdf.PHI_F]))


@pytest.mark.parametrize("name", list(CLOSURES))
def test_cooling_rate_is_dissipation_over_energy(name):
    closure = CLOSURES[name]
    phi, Theta = np.array([0.02, 0.2, 0.45, 0.6]), np.array([0.4, 3.0, 1.0, 10.0])
    for e in (0.6, 0.9, 0.98, 1.0):
        np.testing.assert_allclose(closure.cooling_rate(phi, Theta, e),
                                   closure.dissipation(phi, Theta, e) / (1.5 * phi * Theta), rtol=1e-14, atol=1e-300)


def test_cooling_rates_of_haffs_law():
    """docs/vibrocell.md §6.1: JR zeta = (8/sqrt pi)(1 - e^2) phi g0 sqrt(Theta); GD zeta = zeta* (96 phi/(5 sqrt pi))
    sqrt(Theta); they differ by GD's (1 + 3c*/32) only, consistent with the Gamma of GD (§3.5) and JR (§3.4)."""
    phi, Theta, e = np.array([0.05, 0.2, 0.4, 0.55]), np.array([1.0, 4.0, 0.25, 9.0]), 0.8
    g0 = rdf.g0(phi)
    np.testing.assert_allclose(jr.cooling_rate(phi, Theta, e), 8 / SQRT_PI * (1 - e**2) * phi * g0 * Theta**0.5,
                               rtol=1e-14)
    np.testing.assert_allclose(gd.cooling_rate(phi, Theta, e),
                               gd.zeta_star(phi, e) * 96 * phi / (5 * SQRT_PI) * Theta**0.5, rtol=1e-14)
    np.testing.assert_allclose(gd.dissipation(phi, Theta, e) / jr.dissipation(phi, Theta, e), 1 + 3 * gd.c_star(e) / 32,
                               rtol=1e-14)
    np.testing.assert_allclose(jr.dissipation(phi, Theta, e), 12 / SQRT_PI * (1 - e**2) * phi**2 * g0 * Theta**1.5,
                               rtol=1e-14)


@pytest.mark.parametrize("name", ["jenkins_richman", "garzo_dufty"])
def test_haff_law(name):
    """(3/2) phi dTheta/dt = -Gamma gives Theta0 / (1 + t/t0)^2 with t0 = 2/zeta(Theta0) (docs/vibrocell.md §6.1)."""
    closure, phi, e, Theta0 = CLOSURES[name], 0.25, 0.8, 4.0
    t0 = 2 / closure.cooling_rate(phi, Theta0, e)
    t = np.linspace(0, 5 * t0, 6)
    solution = solve_ivp(lambda _, y: -closure.dissipation(phi, y, e) / (1.5 * phi), (0, t[-1]), [Theta0],
                         t_eval=t, rtol=1e-11, atol=1e-14)
    np.testing.assert_allclose(solution.y[0], Theta0 / (1 + t / t0) ** 2, rtol=1e-8)


def test_zeta_u_vanishes_when_elastic():
    phi = np.array([0.0, 0.1, 0.3, 0.5])
    np.testing.assert_allclose(gd.zeta_u(phi, 1.0), 0.0, atol=1e-15)
    assert np.all(np.isfinite(gd.zeta_u(phi, 0.8))) and np.all(gd.zeta_u(phi[1:], 0.9) < 0)


def test_ufl_ops_dispatch_and_registry_errors():
    x = np.array([0.5, 2.0])
    np.testing.assert_allclose(ufl_ops.where_lt(x, 1.0, ufl_ops.sqrt(x), ufl_ops.log(x)), [0.5**0.5, math.log(2)])
    np.testing.assert_allclose(ufl_ops.minimum(x, 1.0) + ufl_ops.maximum(x, 1.0), [1.5, 3.0])
    assert not isinstance(ufl_ops.exp(x), ufl.core.expr.Expr)
    with pytest.raises(KeyError, match="known: jenkins_richman"):
        get_closure("lun")


def test_closures_on_ufl_match_numpy():
    """Every coefficient of every closure as a UFL expression (e a fem.Constant), interpolated at the P1 nodes,
    equals its NumPy value; and so does its UFL derivative in phi (what Newton sees) against finite differences."""
    from mpi4py import MPI

    from dolfinx import fem, mesh

    from fem_granular.compat import interpolation_points

    domain = mesh.create_unit_square(MPI.COMM_SELF, 8, 2)
    V = fem.functionspace(domain, ("Lagrange", 1))
    W = fem.functionspace(domain, ("Lagrange", 1, (len(COEFFICIENTS),)))
    phi, Theta = fem.Function(V), fem.Function(V)
    phi.interpolate(lambda x: 0.02 + 0.66 * x[0])  # through phi_f = 0.49 and the cap
    Theta.interpolate(lambda x: 0.5 + 2.0 * x[1])
    e_value = 0.9
    e = fem.Constant(domain, e_value)
    points = interpolation_points(W.element)
    phi_n, Theta_n = phi.x.array.copy(), Theta.x.array.copy()
    for function in (ufl_ops.sqrt, ufl_ops.exp, ufl_ops.log):
        assert isinstance(function(phi), ufl.core.expr.Expr)
    for function in (ufl_ops.minimum, ufl_ops.maximum):
        assert isinstance(function(0.5, phi), ufl.core.expr.Expr) and isinstance(function(phi, e), ufl.core.expr.Expr)
    assert isinstance(ufl_ops.where_lt(0.5, e, 1.0, 2.0), ufl.core.expr.Expr)
    h = 1e-6
    for name, closure in CLOSURES.items():
        phi_v = ufl.variable(phi)
        values = [getattr(closure, c)(phi_v, Theta, e) for c in COEFFICIENTS]
        slopes = [ufl.diff(v, phi_v) for v in values]
        for exprs, expected in (
            (values, [getattr(closure, c)(phi_n, Theta_n, e_value) for c in COEFFICIENTS]),
            (slopes, [(getattr(closure, c)(phi_n + h, Theta_n, e_value)
                       - getattr(closure, c)(phi_n - h, Theta_n, e_value)) / (2 * h) for c in COEFFICIENTS]),
        ):
            out = fem.Function(W)
            out.interpolate(fem.Expression(ufl.as_vector(exprs), points))
            got = out.x.array.reshape(-1, len(COEFFICIENTS))
            tol = 1e-12 if exprs is values else 1e-6
            for k, coefficient in enumerate(COEFFICIENTS):
                want = np.broadcast_to(expected[k], phi_n.shape)
                np.testing.assert_allclose(got[:, k], want, rtol=tol, atol=tol * np.max(np.abs(want)) + 1e-14,
                                           err_msg=f"{name}.{coefficient}")
