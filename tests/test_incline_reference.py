"""Checks of the solve_bvp peer solver of the incline BVP (docs/incline.md §3.7, §6.2-6.4); no dolfinx."""

import math

import numpy as np
import pytest
from incline_tables import TABLE2, TABLE2_DT0_ZERO_ORDER, Y5, half_unit

from fem_granular.scenes.incline import closures as cl
from fem_granular.scenes.incline import reference as ref

TOL = 1e-8  # solve_bvp residual tolerance for the tests: u, n errors ~1e-11 (measured vs tol 1e-11)

@pytest.fixture(scope="module")
def p():
    return ref.default_parameters()


@pytest.fixture(scope="module")
def solutions(p):
    return {m: ref.solve_reference(p, m, tol=TOL) for m in ref.MODELS}


# --- parameters and building blocks ----------------------------------------------------------------


def test_default_parameters():
    p = ref.default_parameters()
    assert p.sin_theta == pytest.approx(math.sin(math.radians(15.6)), rel=1e-15)
    assert p.cos_theta == pytest.approx(math.cos(math.radians(15.6)), rel=1e-15)
    assert (p.sigma, p.varsigma, p.varsigma_prime, p.G_x, p.G_y, p.S_1) == (0.9, 0.5, 0.5, 200.0, 0.004, 0.0)
    q = ref.default_parameters(theta_deg=30.0, sigma=0.8)
    assert q.sin_theta == pytest.approx(0.5, rel=1e-15) and q.sigma == 0.8
    with pytest.raises(TypeError):
        ref.default_parameters(sin_theta=0.3)
    r = ref.with_parameter(p, "theta_deg", 30.0)
    assert r.sin_theta == pytest.approx(0.5, rel=1e-15) and p.theta_deg == 15.6


def test_normal_stress_T_slope_matches_closure(p):
    n = np.linspace(0.6, 0.95, 7)
    T = np.linspace(0.0, 0.2, 7)
    exact = cl.normal_stress(n, T + 1.0, p) - cl.normal_stress(n, T, p)  # normal_stress is affine in T
    assert np.allclose(cl.normal_stress_T_slope(n, p), exact, rtol=1e-12, atol=1e-17)


@pytest.mark.parametrize("S_1", [0.0, 0.008])
def test_shear_rate_inverts_shear_stress(p, S_1):
    q = ref.with_parameter(p, "S_1", S_1)
    n = np.linspace(0.7, 0.95, 41)
    T = np.linspace(0.0, 0.1, 41)
    du = np.concatenate([-np.logspace(-7, 1, 20), [0.0], np.logspace(-7, 1, 20)])
    tau = cl.shear_stress(n, T, du, q)
    back = ref.shear_rate(n, T, tau, q)
    assert np.allclose(back, du, rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize("model", ref.MODELS)
@pytest.mark.parametrize("S_1", [0.0, 0.008])
def test_complex_step_jacobian_matches_finite_differences(p, model, S_1):
    q = ref.with_parameter(p, "S_1", S_1)
    rng = np.random.default_rng(1)
    m = len(ref.STATE[model])
    base = np.array([0.0, -20.0, 0.85, 0.05, -0.2, 0.1])[:m, None]
    Y = base + 0.01 * rng.standard_normal((m, 6)) * np.abs(base + 0.1)
    J = ref._rhs_jacobian(Y, q, model)
    for k in range(m):
        h = 1e-6 * max(1.0, abs(Y[k]).max())
        Yp, Ym = Y.copy(), Y.copy()
        Yp[k] += h
        Ym[k] -= h
        fd = (ref.rhs(Yp, q, model) - ref.rhs(Ym, q, model)) / (2 * h)
        assert np.allclose(J[:, k, :], fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())


# --- laminar limit -----------------------------------------------------------------------------------


def test_laminar_bvp_matches_quadrature(p, solutions):
    quad = ref.laminar_quadrature(p).fields(Y5)
    bvp = solutions["laminar"].fields(Y5)
    assert np.abs(bvp["n"] - quad["n"]).max() < 1e-9
    assert np.abs(bvp["u"] - quad["u"]).max() < 1e-8
    assert np.abs(bvp["tau"] - quad["tau"]).max() < 1e-8
    # the quadrature's own accuracy: a looser run agrees with the default to ~1e-11
    loose = ref.laminar_quadrature(p, rtol=1e-10).fields(Y5)
    assert np.abs(loose["u"] - quad["u"]).max() < 1e-10


def test_laminar_quadrature_requires_no_friction(p):
    with pytest.raises(ValueError):
        ref.laminar_quadrature(ref.with_parameter(p, "S_1", 0.008))


# --- Table 2 of docs/incline.md §6.2 ---------------------------------------------------------------


def test_table2(solutions):
    misses = []
    for (model, name), printed in TABLE2.items():
        got = solutions[model].fields(Y5)[name]
        for y, text, value in zip(Y5, printed, got):
            if abs(value - float(text)) > half_unit(text):
                misses.append(f"{model} {name}({y}) = {value:.7g}, table {text} (off by {value - float(text):.2g})")
    dT0 = float(solutions["zero_order"].fields(0.0)["dT"])
    if abs(dT0 - float(TABLE2_DT0_ZERO_ORDER)) > half_unit(TABLE2_DT0_ZERO_ORDER):
        misses.append(f"zero_order T'(0) = {dT0:.7g}, table {TABLE2_DT0_ZERO_ORDER}")
    assert not misses, "Table 2 entries not reproduced:\n" + "\n".join(misses)


# --- exact first integrals (docs/incline.md §3.6) --------------------------------------------------


def test_first_order_branch_integral(p, solutions):
    f = solutions["first_order"].fields(np.linspace(0.0, 1.0, 2001))
    const = cl.plane_dissipation(p) - p.kappa * cl.plane_coldness(p)
    assert np.abs(f["e"] - p.kappa * f["T"] - const).max() < 1e-12


@pytest.mark.parametrize("model", ref.MODELS)
def test_momentum_first_integrals(p, solutions, model):
    y = np.linspace(0.0, 1.0, 4001)
    f = solutions[model].fields(y)

    def cumulative(g):  # cumulative trapezoid from y = 0
        return np.concatenate([[0.0], np.cumsum(0.5 * (g[1:] + g[:-1]) * np.diff(y))])

    q47 = cl.normal_stress(f["n"], f["T"], p) - cumulative(cl.gravity_y(f["n"], p))
    assert np.abs(q47 - q47[0]).max() < 1e-9
    gx = cl.gravity_x(f["n"], p)
    tau_exact = -(cumulative(gx)[-1] - cumulative(gx))
    assert np.abs(cl.shear_stress(f["n"], f["T"], f["du"], p) - tau_exact).max() < 1e-4  # trapezoid O(h^2)


# --- acceptance checks of docs/incline.md §6.3 -----------------------------------------------------


def _at(sols, y, name):
    return np.array([float(s.fields(y)[name]) for s in sols])


def test_A1_A4(solutions):
    y = np.linspace(0.0, 1.0, 201)
    for model, s in solutions.items():
        f = s.fields(y)
        assert np.all(np.diff(f["porosity"]) > 0), model
        assert np.all(f["n"] < 1)
        if model != "laminar":
            assert np.all(f["T"] > 0), model
    assert float(solutions["zero_order"].fields(1.0)["dissipation"]) == pytest.approx(0.0, abs=1e-15)
    assert float(solutions["first_order"].fields(1.0)["dissipation"]) == pytest.approx(0.038, abs=5e-4)
    assert float(solutions["laminar"].fields(0.5)["dissipation"]) == 0.0


def test_A2_A5_sigma_sweep(p):
    zero = ref.solve_sweep(p, "zero_order", "sigma", [1.0, 0.9, 0.8], tol=TOL)
    first = ref.solve_sweep(p, "first_order", "sigma", [1.0, 0.9, 0.8], tol=TOL)
    assert np.allclose(_at(zero, 1.0, "u"), [-1.915, -2.025, -2.156], atol=5e-4, rtol=0)
    assert np.allclose(_at(zero, 0.0, "dissipation"), [0.140, 0.153, 0.197], atol=5e-4, rtol=0)
    assert np.allclose(_at(first, 0.0, "dissipation"), [0.138, 0.142, 0.156], atol=5e-4, rtol=0)
    assert np.all(np.diff(_at(first, 1.0, "u")) < 0)


def test_A7_varsigma_sweep(p):
    zero = ref.solve_sweep(p, "zero_order", "varsigma", [0.1, 0.5, 0.9], tol=TOL)
    assert np.allclose(_at(zero, 0.0, "dissipation"), [0.142, 0.153, 0.164], atol=5e-4, rtol=0)


def test_A8_varsigma_prime_sweep(p):
    first = ref.solve_sweep(p, "first_order", "varsigma_prime", [0.1, 0.5, 0.9], tol=TOL)
    assert np.allclose(_at(first, 0.0, "dissipation"), [0.139, 0.142, 0.146], atol=5e-4, rtol=0)
    y = np.linspace(0.0, 1.0, 51)
    for name in ("tke", "nu", "u"):
        values = np.array([s.fields(y)[name] for s in first])
        assert np.abs(values - values[1]).max() < 1e-3, name


# --- solver behaviour --------------------------------------------------------------------------------


def test_continuation_and_fields_shape(p, solutions):
    lam = ref.laminar_quadrature(p)
    a = ref.solve_reference(p, "zero_order", tol=TOL, guess=lam)
    b = ref.solve_reference(p, "first_order", tol=TOL, guess=solutions["laminar"])
    assert float(a.fields(1.0)["u"]) == pytest.approx(float(solutions["zero_order"].fields(1.0)["u"]), abs=1e-9)
    assert float(b.fields(1.0)["u"]) == pytest.approx(float(solutions["first_order"].fields(1.0)["u"]), abs=1e-9)
    f = a.fields(np.zeros((2, 3)))
    assert all(v.shape == (2, 3) for v in f.values())
    assert np.isnan(f["e"]).all()


def test_friction_solves_and_delta_insensitive(p):
    sols = [ref.solve_reference(ref.default_parameters(S_1=0.008, delta=d), "zero_order", tol=1e-6) for d in (1e-3, 1e-4)]
    u = [s.fields(Y5)["u"] for s in sols]
    assert np.abs(u[0] - u[1]).max() < 1e-5


def test_errors(p):
    with pytest.raises(ValueError):
        ref.solve_reference(p, "second_order")
    with pytest.raises(RuntimeError, match="maximum number of mesh nodes"):
        ref.solve_reference(p, "zero_order", tol=1e-10, max_nodes=50)
