"""The incline FEM solution against the exact laminar quadrature, the solve_bvp peer and docs/incline.md §6.2."""

import numpy as np
import pytest
from incline_tables import TABLE2, TABLE2_DT0_ZERO_ORDER, Y5, half_unit

from fem_granular.case import validate_case
from fem_granular.scenes.incline import reference as ref
from fem_granular.scenes.incline.scene import solve_family


def solve(model="first_order", cells=200, degree=2, **physics):
    case = validate_case({"scene": "incline", "physics": {"model": model, **physics},
                          "mesh": {"cells": cells, "degree": degree}})
    return solve_family(case)["results"][0]


@pytest.fixture(scope="module")
def fem():
    return {m: solve(m) for m in ("zero_order", "first_order")}


@pytest.fixture(scope="module")
def peer():
    p = ref.default_parameters()
    return {m: ref.solve_reference(p, m, tol=1e-10) for m in ref.MODELS}


@pytest.mark.parametrize("key", sorted(TABLE2, key=str))
def test_table2(fem, key):
    model, field = key
    sol = fem["zero_order"]["laminar"] if model == "laminar" else fem[model]["solution"]
    n = sol.profiles["n"].at(Y5)
    computed = {"u": sol.profiles["u"].at(Y5), "nu": 0.555 * n}
    if field in ("T", "e"):
        computed[field] = sol.profiles[field].at(Y5)
    for text, value in zip(TABLE2[key], computed[field]):
        assert abs(value - float(text)) <= half_unit(text), (key, text, value)


def test_plane_slope_of_table2(fem):
    assert abs(fem["zero_order"]["solution"].scalars["dT_plane"] - float(TABLE2_DT0_ZERO_ORDER)) <= half_unit(
        TABLE2_DT0_ZERO_ORDER)


@pytest.mark.parametrize("model", ["zero_order", "first_order"])
def test_agrees_with_solve_bvp(fem, peer, model):
    """Default resolution (200 P2 cells) against solve_bvp at tol 1e-10: the target is 1e-8 (docs/incline.md §6.4)."""
    s = fem[model]["solution"].scalars
    f = peer[model].fields(np.array([0.0, 1.0]))
    assert abs(s["u_surface"] - f["u"][1]) < 1e-8
    assert abs(s["dT_plane"] - f["dT"][0]) < 1e-8
    assert abs(s["dissipation_plane"] - f["dissipation"][0]) < 1e-8
    assert abs(s["dissipation_surface"] - f["dissipation"][1]) < 1e-8
    y = fem[model]["solution"].y
    g = peer[model].fields(y)
    for name in ("u", "n", "T"):
        assert np.abs(fem[model]["solution"].fields[name] - g[name]).max() < 1e-7, name


def test_first_integral_of_first_order(fem):
    """e - kappa T = e_0 - kappa T_0 everywhere (the smooth branch of (44))."""
    assert fem["first_order"]["solution"].scalars["first_integral_error"] < 1e-11


def test_laminar_converges_to_quadrature_at_order_four():
    """u and n of the laminar model against the exact quadrature of docs/incline.md §3.7, P2."""
    exact = ref.laminar_quadrature(ref.default_parameters())
    errors = []
    cells = (10, 20, 40, 80)
    for N in cells:
        lam = solve("laminar", cells=N)["solution"]
        f = exact.fields(lam.y)
        errors.append(max(np.abs(lam.fields["u"] - f["u"]).max(), np.abs(lam.fields["n"] - f["n"]).max()))
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[-1] < 1e-7  # measured 6.1e-8 at 80 cells
    assert rates.min() > 3.7, (errors, rates)  # measured 3.9-4.0


@pytest.mark.parametrize("model", ["zero_order", "first_order"])
def test_summary_scalars_converge(model):
    """Mesh convergence of the headline scalars against a 1600-cell solution: nodal order about 4."""
    fine = solve(model, cells=1600)["solution"].scalars
    keys = ("u_surface", "dissipation_plane", "porosity_surface", "k_surface") if model == "zero_order" \
        else ("u_surface", "dissipation_surface", "porosity_surface", "k_surface")
    errors = {k: [] for k in keys}
    cells = (20, 40, 80)
    for N in cells:
        s = solve(model, cells=N)["solution"].scalars
        for k in keys:
            errors[k].append(abs(s[k] - fine[k]))
    for k, e in errors.items():
        rates = np.log2(np.array(e[:-1]) / np.array(e[1:]))
        assert rates.min() > 3.0, (k, e, rates)


def test_setting_theta_brings_sin_and_cos_along():
    """InclineProblem.set(theta_deg=...) changes the weight terms too (it once left sin and cos at the
    old angle): its parameters equal those of a problem built at the new angle."""
    from fem_granular.scenes.incline.problem import InclineProblem, interval_mesh

    case = validate_case({"scene": "incline", "physics": {"model": "zero_order"}, "mesh": {"cells": 8}})
    problem = InclineProblem(interval_mesh(8), "zero_order", case.physics.parameters(), 2, {})
    problem.set(theta_deg=20.0)
    at_20 = validate_case({"scene": "incline", "physics": {"model": "zero_order", "theta_deg": 20.0},
                           "mesh": {"cells": 8}}).physics.parameters()
    assert problem.values() == pytest.approx(vars(at_20), rel=1e-14)


def test_internal_friction_agrees_with_solve_bvp_and_converges():
    """The S_1 F(n) sgn_delta(u') friction of (46), off in every bundled case, against the peer: the FEM
    u converges to solve_bvp's (measured 1.8e-5 at 200 P2 cells, 1.5e-6 at 400, at S_1 = 0.5, delta = 1e-2:
    the regularised sign is steep where u' -> 0 at the surface, so the rate is above 2 but below P2's 3+)."""
    physics = {"model": "first_order", "S_1": 0.5, "delta": 1e-2}
    peer = ref.solve_reference(ref.default_parameters(S_1=0.5, delta=1e-2), "first_order", tol=1e-9)
    errors = []
    for cells in (200, 400):
        sol = solve(cells=cells, **physics)["solution"]
        exact = peer.fields(sol.y)
        errors.append(max(float(np.abs(sol.fields[k] - exact[k]).max()) for k in ("u", "n", "T", "e")))
    assert errors[0] < 3e-5 and errors[1] < 3e-6, errors
    assert errors[0] / errors[1] > 6, errors  # faster than second order
    # friction acts: a smaller surface speed than without it (u_surface -1.928 against -2.018)
    assert sol.scalars["u_surface"] > solve(cells=200, model="first_order")["solution"].scalars["u_surface"]
