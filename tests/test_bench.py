"""`fem-granular bench SCENE --quick` for every scene: the report folder and sane numbers.

Timings are not asserted (they belong in the reports); errors must be positive, finite, and fall with
resolution where the discretisation converges.
"""

import csv
import math

import pytest

from fem_granular.cli import main as cli


def bench(scene, tmp_path):
    out = tmp_path / scene
    assert cli(["bench", scene, "--quick", "-o", str(out)]) == 0
    for name in ("report.md", "work_precision.csv", "work_precision.png"):
        assert (out / name).stat().st_size > 0, name
    with open(out / "work_precision.csv") as handle:
        rows = list(csv.DictReader(handle))
    return (out / "report.md").read_text(), rows


def curve(rows, method, key, **where):
    return [float(r[key]) for r in rows if r["method"] == method and all(r[k] == v for k, v in where.items())]


def assert_falling(errors):
    assert len(errors) >= 2 and all(e > 0 and math.isfinite(e) for e in errors), errors
    assert all(b < a for a, b in zip(errors, errors[1:])), errors


@pytest.mark.slow
def test_incline_quick(tmp_path):
    report, rows = bench("incline", tmp_path)
    for model, key in (("zero_order", "error_u_surface"), ("first_order", "error_dissipation_surface")):
        for method in ("FEM P1", "FEM P2"):
            assert_falling(curve(rows, method, key, model=model))
    assert "Cheapest adequate model" in report and "Where the time goes" in report
    assert "LU factorisation" in report


@pytest.mark.slow
def test_vibrocell_quick(tmp_path):
    report, rows = bench("vibrocell", tmp_path)
    for method in ("FEM P2/P1", "FEM P3/P2", "FEM 2D cell, elastic walls"):
        assert_falling(curve(rows, method, "error_Theta_profile", part="1D"))
    # the 2D cell with elastic walls is the 1D column: on the same vertical mesh, the same answer
    p2 = dict(zip(curve(rows, "FEM P2/P1", "size", part="1D"), curve(rows, "FEM P2/P1", "error_Theta_profile")))
    cell = curve(rows, "FEM 2D cell, elastic walls", "error_Theta_profile")
    assert cell[0] == pytest.approx(p2[20.0], rel=0.05)
    closures = {r["method"]: float(r["Theta_base"]) for r in rows if r["part"] == "closures"}
    assert len(closures) == 3 and all(5 < t < 20 for t in closures.values())
    assert "Cheapest adequate model" in report and "**FEM" in report


@pytest.mark.slow
def test_collapse_quick(tmp_path):
    report, rows = bench("collapse", tmp_path)
    two_d = [r for r in rows if r["method"].startswith("2D")]
    for r in two_d:
        for key in ("error_runout", "error_final_height"):
            assert 0 < float(r[key]) < 0.5 and int(r["steps"]) > 10, r
    # the depth-averaged runout converges with its cells
    runout = curve(rows, "depth-averaged: cells", "runout")
    assert abs(runout[1] - runout[2]) < abs(runout[0] - runout[2])
    # halving dt_max changes the answer far less than the mesh error
    dt = curve(rows, "2D BDF2: dt_max", "runout")
    assert abs(dt[1] / dt[0] - 1) < 0.1 * float(two_d[0]["error_runout"])
    assert "Cheapest adequate model" in report and "Reference: 2D" in report


@pytest.mark.slow
def test_scaling_quick(tmp_path):
    """Two meshes: each linear-solver path solves the same Jacobian to its tolerance (or says it did not),
    the costs and the fitted exponents are finite, and the chart is written."""
    out = tmp_path / "scaling"
    assert cli(["bench", "scaling", "--quick", "-o", str(out)]) == 0
    for name in ("report.md", "scaling.csv", "scaling.png"):
        assert (out / name).stat().st_size > 0, name
    with open(out / "scaling.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 2 and int(rows[1]["dofs"]) > 1.5 * int(rows[0]["dofs"])
    for r in rows:
        assert r["LU (MUMPS), the default: iterations"] == "1"
        assert 0 < float(r["LU factorisation per iteration [s]"]) < float(r["SNES in all per iteration [s]"])
        exact = r["Schur fieldsplit, exact blocks (LU on u and on S's pre): iterations"]
        assert exact.isdigit() and 5 < int(exact) < 500, exact  # converged, but not in one iteration
    assert "Fitted exponents" in (out / "report.md").read_text()


def test_fitted_exponent_and_its_interval():
    from fem_granular.bench.scaling import fit_exponent

    x = [1e4, 3e4, 1e5, 3e5]
    k, half_width = fit_exponent(x, [2.0 * v ** 1.5 for v in x])
    assert k == pytest.approx(1.5) and half_width == pytest.approx(0.0, abs=1e-9)
    k, half_width = fit_exponent(x, [v * (1.1 if i % 2 else 0.9) for i, v in enumerate(x)])
    assert 0.8 < k < 1.2 and half_width > 0.01
    assert fit_exponent(x[:2], x[:2]) == (pytest.approx(1.0), None)
