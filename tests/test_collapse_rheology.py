"""The mu(I) rheology on numbers (docs/collapse.md §3.1-3.4, §6.1): limits, conventions, tabulated numbers.

The manual's numbers (docs/collapse.md §3.3 well-posed ranges and Barker-Gray A_-, §6.1 I_theta) are
re-derived here from the formulas, so a test fails if either the code or the manual's arithmetic is off.
"""

import numpy as np
import pytest
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI

from fem_granular.scenes.collapse import rheology as rh
from fem_granular.scenes.collapse.problem import constants

JOP = dict(mu_s=np.tan(np.radians(20.9)), mu_2=np.tan(np.radians(32.76)), I_0=0.279)
SEED = dict(mu_s=0.4, mu_2=0.7, I_0=0.3)


def params(law="jop", **over):
    base = dict(law=law, **SEED, d_star=0.05, phi=0.6, delta=1e-9, p_min=1e-12, eta_max=1e30, cap_exponent=1.0,
                floor_exponent=1.0, floor="lagree", eta_min=0.0, alpha=1.9, mu_inf=0.0)
    base.update(over)
    return rh.parameters(**base)


def test_pressure_floor_is_smooth_positive_and_exact_far_above_the_floor():
    p = np.array([-1.0, 0.0, 1e-3, 1.0])
    plus = rh.pressure_floor(p, 1e-3)
    assert np.all(plus > 0)
    assert plus[1] == pytest.approx(0.5e-3)
    assert plus[3] == pytest.approx(1.0, rel=1e-6)
    assert plus[0] == pytest.approx(1e-3 ** 2 / 4, rel=1e-3)  # p -> -inf: p_min^2 / (4|p|)


def test_mu_of_I_limits_and_midpoint():
    mu = lambda I: rh.jop.mu(I, **SEED)
    assert mu(0.0) == pytest.approx(0.4)
    assert mu(SEED["I_0"]) == pytest.approx(0.55)
    assert mu(1e9) == pytest.approx(0.7, rel=1e-8)
    I = np.logspace(-6, 3, 50)
    assert np.all(np.diff(mu(I)) > 0)


def test_unregularised_viscosity_gives_stress_invariant_mu_p():
    """|tau| = eta |gamma_dot| = mu(I) p with I = |gamma_dot| d*/sqrt(phi p) (docs/collapse.md §3.1)."""
    p = params()
    gd = np.array([1e-2, 0.3, 2.0, 50.0])
    pressure = np.array([0.5, 0.1, 1.0, 0.02])
    eta = rh.viscosity(gd ** 2, pressure, p)
    I = gd * p.d_star / np.sqrt(p.phi * pressure)
    np.testing.assert_allclose(eta * gd, rh.jop.mu(I, **SEED) * pressure, rtol=1e-9)


def test_cap_floor_and_regularisation_act_where_they_should():
    p = params(delta=1e-3, eta_max=100.0, eta_min=0.03)
    at_rest = rh.viscosity(0.0, 1.0, p)
    # yield part mu_s p / delta = 400 is capped harmonically with eta_max = 100: 80, plus the floor
    bagnold = (p.mu_2 - p.mu_s) / (p.I_0 * np.sqrt(p.phi) / p.d_star + 1e-3)
    expected = 1.0 / (1.0 / (0.4 / 1e-3 + bagnold) + 1.0 / 100.0) + 0.03
    assert at_rest == pytest.approx(expected, rel=1e-12)
    fast = rh.viscosity(1e4, 1.0, p)  # |gamma_dot| = 100: no cap, floor only
    assert fast == pytest.approx(rh.viscosity(1e4, 1.0, params()) + 0.03, rel=1e-3)


def test_floor_exponent_blends_from_the_sum_to_lagrees_max():
    """m = 1 adds eta_min; m = 16 is max(eta, eta_min) to within 2^(1/16) where they cross, and exact
    far from the crossing (a fast flow keeps its mu(I) viscosity, a thin film gets the floor)."""
    base = params(delta=1e-3, eta_max=100.0)
    eta_min = 0.03
    for gamma_dot, pressure in ((100.0, 1.0), (100.0, 1e-3), (10.0, 0.01)):
        eta = rh.viscosity(gamma_dot ** 2, pressure, base)
        added = rh.viscosity(gamma_dot ** 2, pressure, params(delta=1e-3, eta_max=100.0, eta_min=eta_min))
        blended = rh.viscosity(gamma_dot ** 2, pressure,
                               params(delta=1e-3, eta_max=100.0, eta_min=eta_min, floor_exponent=16.0))
        assert added == pytest.approx(eta + eta_min, rel=1e-12)
        assert max(eta, eta_min) <= blended <= 2 ** (1 / 16) * max(eta, eta_min)
        if max(eta, eta_min) > 3 * min(eta, eta_min):
            assert blended == pytest.approx(max(eta, eta_min), rel=1e-7)


def test_bagnold_floor_is_collisional_and_meets_lagrees_at_the_grain_rate():
    """floor: bagnold adds eta_min |gamma_dot| sqrt(d*) (stress rho d^2 gamma_dot^2), Lagree's eta_min at
    |gamma_dot| = d*^-1/2 (the grain rate sqrt(g/d)), nothing at rest."""
    d_star = 0.05
    eta_min = d_star ** 1.5
    grain_rate = 1.0 / np.sqrt(d_star)
    for gamma_dot in (1e-4, 0.3, grain_rate, 20.0):
        law = lambda **over: rh.viscosity(gamma_dot ** 2, 0.2, params(delta=1e-9, eta_max=100.0, d_star=d_star, **over))
        eta = law(eta_min=0.0)
        assert law(eta_min=eta_min, floor="bagnold") == pytest.approx(eta + eta_min * gamma_dot / grain_rate, rel=1e-12)
        assert law(eta_min=eta_min) == pytest.approx(eta + eta_min, rel=1e-12)
    assert law(eta_min=eta_min, floor="bagnold") > law(eta_min=eta_min)  # above the grain rate: stiffer


def test_stop_friction_inverts_pouliquens_h_stop_law():
    """A layer H thick at tan(theta) = stop_friction(H) sits exactly on Pouliquen's h_stop curve,
    h_stop(theta) = L (mu_2 - tan theta) / (tan theta - mu_s); deep layers keep mu_s, thin ones reach mu_2."""
    L = 1.46 * 0.057
    H = np.logspace(-3, 2, 40)
    tan_theta = rh.stop_friction(H, 0.4, 0.7, L)
    assert np.allclose(L * (0.7 - tan_theta) / (tan_theta - 0.4), H, rtol=1e-10)
    assert np.all(np.diff(tan_theta) < 0)
    assert rh.stop_friction(0.0, 0.4, 0.7, L) == pytest.approx(0.7)
    assert rh.stop_friction(1e6 * L, 0.4, 0.7, L) == pytest.approx(0.4, rel=1e-5)


def test_well_posed_ranges_match_the_manual_table():
    """docs/collapse.md §3.3 table: Jop [1.9e-2, 0.85], seed [2.1e-2, 0.80], Lagree [1.4e-2, 1.8]."""
    for parameters, (lo, hi) in ((JOP, (1.9e-2, 0.85)), (SEED, (2.1e-2, 0.80)),
                                 (dict(mu_s=0.32, mu_2=0.60, I_0=0.4), (1.4e-2, 1.8))):
        lower, upper = rh.well_posed_range(**parameters)
        assert lower == pytest.approx(lo, rel=0.05) and upper == pytest.approx(hi, rel=0.05), parameters
        assert rh.ill_posedness(np.sqrt(lower * upper), **parameters) < 0 < rh.ill_posedness(lower / 3, **parameters)
    # with mu_inf = 0.05 the upper limit moves to about 15
    assert rh.well_posed_range(**JOP, mu_inf=0.05)[1] == pytest.approx(15, rel=0.1)


def test_barker_gray_constants_and_continuity():
    """docs/collapse.md §3.3: Jop parameters, alpha = 1.9 give I_1N = 0.0194 and A_- = 2.98e3.

    Checked here: those numbers hold for mu_inf = 0; with the tutorial's mu_inf = 0.05 they are
    0.01917 and 2.968e3 (not, as they are easily quoted, for mu_inf = 0.05).
    """
    def constants(mu_inf):  # as the case derives them (rheology.derived)
        p = rh.parameters(law="barker_gray", **JOP, alpha=1.9, mu_inf=mu_inf)
        return p.I_1N, p.A_minus

    I1, A = constants(0.0)
    assert I1 == pytest.approx(0.0194, rel=0.005) and A == pytest.approx(2.98e3, rel=0.005)
    I1, A = constants(0.05)
    assert I1 == pytest.approx(0.01917, rel=1e-3) and A == pytest.approx(2.968e3, rel=1e-3)
    mu = lambda I: rh.barker_gray.mu(I, **JOP, alpha=1.9, mu_inf=0.05, I_1N=I1, A_minus=A)
    assert mu(I1 * (1 - 1e-9)) == pytest.approx(mu(I1 * (1 + 1e-9)), rel=1e-6)
    # mu -> 0 as I -> 0 (logarithmically): the regularised material creeps under any stress
    assert mu(1e-12) < 0.65 * JOP["mu_s"] and mu(1e-200) < 0.1
    assert np.all(np.diff(mu(np.logspace(-10, 1, 200))) > 0)


@pytest.mark.parametrize("theta, I_theta", [(22, 0.026), (24, 0.089), (25, 0.133), (28, 0.374)])
def test_bagnold_inertial_number_check_values(theta, I_theta):
    """T1 check values (docs/collapse.md §6.1, Jop parameters); the surface velocity from the formula there."""
    u, p, I = rh.bagnold(np.array([0.0, 1.0]), 1.0, np.radians(theta), **JOP, d_star=0.05, phi=0.6)
    assert I == pytest.approx(I_theta, abs=1.5e-3)
    assert u[0] == 0.0 and p[1] == 0.0
    assert u[1] == pytest.approx(2 / 3 * I / 0.05 * np.sqrt(0.6 * np.cos(np.radians(theta))))


def test_bagnold_profile_satisfies_mu_of_I_balance():
    """tau/p = tan(theta) through the layer: the shear rate of the formula gives mu(I) = tan(theta)."""
    theta = np.radians(24)
    z = np.linspace(1e-3, 0.99, 40)
    eps = 1e-6
    u_plus, p, I = rh.bagnold(z + eps, 1.0, theta, **JOP, d_star=0.05, phi=0.6)
    u_minus, _, _ = rh.bagnold(z - eps, 1.0, theta, **JOP, d_star=0.05, phi=0.6)
    _, p, _ = rh.bagnold(z, 1.0, theta, **JOP, d_star=0.05, phi=0.6)
    shear = (u_plus - u_minus) / (2 * eps)
    I_local = rh.inertial_number(shear, p, 0.05, 0.6)
    np.testing.assert_allclose(rh.jop.mu(I_local, **JOP), np.tan(theta), rtol=2e-3)


@pytest.mark.parametrize("geometry, k", [("axisymmetric", 0.5), ("planar", 1.0)])
def test_vertical_pipe_reaches_the_unregularised_closed_form(geometry, k):
    """Nearly unregularised, the T2 reference is Jop's closed form: a plug for r < r_c = mu_s P/k and
    u_z = -int_r^1 gamma_dot ds with gamma_dot = sqrt(phi P)/d* I_0 (m - mu_s)/(mu_2 - m), m = k r/P."""
    mu_s, mu_2, I_0 = SEED["mu_s"], SEED["mu_2"], SEED["I_0"]
    P, d_star, phi = 0.75 * k / mu_s, 0.05, 0.6  # the plug's edge at r = 0.75
    r = np.linspace(0.0, 1.0, 41)
    u = rh.vertical_pipe(r, geometry, P, params(delta=1e-7, eta_max=1e12))

    def antiderivative(s):  # of gamma_dot in s, beyond the plug
        m = k * s / P
        return np.sqrt(phi * P) / d_star * I_0 * (P / k) * (-m - (mu_2 - mu_s) * np.log(mu_2 - m))

    r_c = mu_s * P / k
    exact = -(antiderivative(1.0) - antiderivative(np.maximum(r, r_c)))
    np.testing.assert_allclose(u, exact, rtol=0, atol=1e-6 * np.abs(exact).max())
    assert np.ptp(u[r < r_c]) < 1e-6 * np.abs(u).max()  # the plug


def test_vertical_pipe_refuses_a_stress_beyond_mu_2_p():
    """A channel whose wall stress exceeds mu_2 P has no steady flow: a clear error, not NaN."""
    with pytest.raises(ValueError, match="more than the law can carry"):
        rh.vertical_pipe(np.linspace(0, 1, 5), "planar", 1.0, params())  # wall stress 1 > 0.7 x 1


def test_ufl_and_numpy_give_the_same_viscosity():
    msh = mesh.create_unit_square(MPI.COMM_SELF, 1, 1)
    for law, floor in (("jop", "lagree"), ("barker_gray", "lagree"), ("jop", "bagnold")):
        p = params(law, delta=1e-3, p_min=1e-3, eta_max=50.0, cap_exponent=2.0, eta_min=0.01, floor=floor)
        c = constants(msh, vars(p))  # the forms' namespace of fem.Constant
        for gd2, pr in ((1e-8, 0.3), (0.04, 0.05), (4.0, 1.2), (1e-3, -0.01)):
            expr = rh.viscosity(ufl.as_ufl(gd2), ufl.as_ufl(pr), c)
            value = fem.assemble_scalar(fem.form(expr * ufl.dx(domain=msh)))
            assert value == pytest.approx(float(rh.viscosity(gd2, pr, p)), rel=1e-12), (law, gd2, pr)


def test_every_registered_law_is_one_module_with_the_whole_interface():
    """The case's allowed laws are the registry's; each law gives mu(I), eta = mu(I_delta) p_+/g_delta and
    its constants, so a new law is one module plus its name in rheology.LAWS."""
    from typing import get_args

    from fem_granular.scenes.collapse.case import Physics

    assert set(get_args(Physics.model_fields["law"].annotation)) == set(rh.LAWS)
    g, P = np.array([1e-4, 0.3, 5.0]), np.array([0.2, 0.5, 1.0])
    for name, law in rh.LAWS.items():
        assert law.NAME == name and isinstance(law.WELL_POSED_AT_LOW_I, bool) and law.SUMMARY.startswith(name)
        p = params(name)
        plus = rh.pressure_floor(P, p.p_min)
        I = rh.inertial_number(g, plus, p.d_star, p.phi)
        np.testing.assert_allclose(law.viscosity(g, plus, p) * g, law.friction(I, p) * plus, rtol=1e-12)
    with pytest.raises(KeyError, match="known: jop, barker_gray"):
        rh.get_law("pouliquen")
