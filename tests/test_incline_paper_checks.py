"""The paper's qualitative results, as the acceptance checks A1-A9 of docs/incline.md §6.3,
on the bundled figure cases themselves."""

import numpy as np
import pytest
from conftest import CASES

from fem_granular.case import load_case
from fem_granular.scenes.incline.scene import solve_family


@pytest.fixture(scope="module")
def fig():
    out = {}
    for name in ("fig2_zero_order", "fig2_first_order", "fig3_zero_order", "fig3_first_order", "fig4_first_order"):
        case, _ = load_case(CASES / "incline" / f"{name}.yaml")
        out[name] = solve_family(case)["results"]
    return out


def scalar(results, key):
    return np.array([r["solution"].scalars[key] for r in results])


def test_A1_porosity_and_k_grow_toward_the_surface(fig):
    for results in fig.values():
        for r in results:
            for sol in (r["solution"], r["laminar"]):
                assert np.all(np.diff(sol.fields["porosity"]) > 0)
                assert np.argmax(sol.fields["tke"]) == len(sol.y) - 1


def test_A2_reverse_flow_grows_as_sigma_falls(fig):
    results = fig["fig2_zero_order"]  # sigma = 1.0, 0.9, 0.8
    assert [r["value"] for r in results] == [1.0, 0.9, 0.8]
    u1 = scalar(results, "u_surface")
    assert np.all(scalar(results, "u_plane") == [1.0, 0.9, 0.8]) and np.all(u1 < 0)
    assert np.all(np.diff(u1) < 0)
    assert u1 == pytest.approx([-1.915, -2.025, -2.156], abs=5e-4)


def test_A3_dissipation_peaks_at_the_plane_and_is_confined(fig):
    for r in fig["fig2_zero_order"]:
        d = r["solution"].fields["dissipation"]
        assert np.all(np.diff(d) <= 1e-14)  # monotone decay upward
        mid = np.argmin(np.abs(r["solution"].y - 0.5))
        if r["value"] == 0.9:
            assert d[mid] / r["solution"].scalars["dissipation_plane"] == pytest.approx(1.4e-3, rel=0.15)
    for r in fig["fig2_first_order"]:
        d = r["solution"].fields["dissipation"]
        assert np.argmax(d) == 0


def test_A4_surface_dissipation_zero_order_vanishes_first_order_finite(fig):
    assert np.all(np.abs(scalar(fig["fig2_zero_order"], "dissipation_surface")) < 1e-12)
    first = fig["fig2_first_order"][1]["solution"].scalars["dissipation_surface"]
    assert first == pytest.approx(0.038, abs=5e-4)


def test_A5_less_slip_velocity_more_plane_dissipation(fig):
    zero = scalar(fig["fig2_zero_order"], "dissipation_plane")
    first = scalar(fig["fig2_first_order"], "dissipation_plane")
    assert np.all(np.diff(zero) > 0) and np.all(np.diff(first) > 0)
    assert zero == pytest.approx([0.140, 0.153, 0.197], abs=5e-4)
    assert first == pytest.approx([0.138, 0.142, 0.156], abs=5e-4)


def test_A6_less_slip_more_surface_porosity_and_k(fig):
    for name in ("fig2_zero_order", "fig2_first_order"):
        assert np.all(np.diff(scalar(fig[name], "porosity_surface")) > 0)
        assert np.all(np.diff(scalar(fig[name], "k_surface")) > 0)


def test_A7_zero_order_plane_dissipation_grows_with_varsigma(fig):
    d = scalar(fig["fig3_zero_order"], "dissipation_plane")
    assert d == pytest.approx([0.142, 0.153, 0.164], abs=5e-4) and np.all(np.diff(d) > 0)


def test_A8_first_order_plane_dissipation_grows_with_varsigma_prime_mean_flow_unchanged(fig):
    results = fig["fig4_first_order"]
    d = scalar(results, "dissipation_plane")
    assert d == pytest.approx([0.139, 0.142, 0.146], abs=5e-4) and np.all(np.diff(d) > 0)
    # between neighbouring curves (the whole 0.1 -> 0.9 range moves u by 1.14e-3)
    for field in ("tke", "nu", "u"):
        step = np.abs(np.diff([r["solution"].fields[field] for r in results], axis=0)).max()
        assert step < 1e-3, field


def test_A9_models_differ_and_depart_from_laminar(fig):
    zero = fig["fig2_zero_order"][1]
    first = fig["fig2_first_order"][1]
    u0, u1, ul = zero["solution"].fields["u"], first["solution"].fields["u"], zero["laminar"].fields["u"]
    lower = zero["solution"].y < 0.6
    assert np.abs(u0 - u1)[lower].max() > 1e-3
    assert np.abs(u0 - ul).max() > 0.1 and np.abs(u1 - ul).max() > 0.1
    assert abs(u1[-1]) < abs(u0[-1])  # weaker reverse flow in the first-order model
