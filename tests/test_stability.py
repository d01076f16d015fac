"""Stability maps: two pinned points per map (one converges with a sane answer, one stops with its
diagnosis class), the framework's record and outputs, and `fem-granular stability incline --quick`."""

import csv

import pytest

from fem_granular.solve.snes import SolveError
from fem_granular.stability import (
    CONVERGED,
    FAILED,
    Axis,
    CheckError,
    StabilityMap,
    compute_map,
    run_point,
    write_outputs,
)
from fem_granular.stability import collapse as collapse_maps
from fem_granular.stability import incline as incline_maps


def _rows(path):
    with open(path) as handle:
        return list(csv.DictReader(handle))


def test_framework_records_failures_by_class_and_writes_csv_png_report(tmp_path):
    def point(x, y, variant, comm=None):
        if variant == "b" and x > 1:
            raise SolveError("demo_", -6, [1.0, 0.5, 0.7], {"x": x})
        if y > 1:
            raise CheckError("residual", f"|F| = 1e-3 at x = {x}")
        return {"value": x * y, "newton_iterations": 3}

    m = StabilityMap("demo", "demo", Axis("x", "x", [1, 2]), Axis("y", "y", [1, 2]), ["a", "b"], point, metric="value")
    records = compute_map(m, log=lambda line: None)
    assert len(records) == 8
    by_key = {(r["variant"], r["x"], r["y"]): r for r in records}
    ok = by_key[("a", 2, 1)]
    assert ok["status"] == CONVERGED and ok["metrics"] == {"value": 2.0} and ok["newton_iterations"] == 3
    snes = by_key[("b", 2, 1)]
    assert snes["status"] == FAILED and snes["reason"] == "SNES DIVERGED_LINE_SEARCH"
    assert "residual norms" in snes["message"] and snes["newton_iterations"] == 2
    assert by_key[("a", 1, 2)]["reason"] == "check: residual"
    write_outputs(tmp_path, "demo", [m])
    rows = _rows(tmp_path / "demo.csv")
    assert [r["status"] for r in rows].count(FAILED) == 5 and all(r["reason"] for r in rows if r["status"] == FAILED)
    assert (tmp_path / "demo.png").stat().st_size > 5000
    assert "check: residual" in (tmp_path / "report.md").read_text()


def test_run_point_lets_unexpected_errors_through():
    """A bug (not one of the project's failure types) must not become a 'failed' marker."""
    def broken(x, y, variant):
        raise KeyError("typo")

    with pytest.raises(KeyError):
        run_point(broken, 0, 0, "v")


@pytest.fixture(scope="module")
def incline_map():
    return incline_maps.build_map(quick=True)


def test_incline_continuation_converges_where_straight_newton_diverges(incline_map):
    """sigma = 0.05, varsigma = 0.5: the Xi_2 march reaches an admissible answer; Newton at full Xi_2 from
    the laminar does not converge, and says so with the SNES reason."""
    point = incline_map.point
    good = run_point(point, 0.05, 0.5, incline_maps.WITH_CONTINUATION)
    assert good["status"] == CONVERGED, good["message"]
    m = good["metrics"]
    assert m["residual"] < 1e-8 and m["T_min"] > 0 and m["e_min"] >= 0 and m["G_n_max"] < 0
    assert -5 < m["u_surface"] < -3  # the answer on this grid is -3.96; sigma = 1 gives -1.91
    bad = run_point(point, 0.05, 0.5, incline_maps.WITHOUT_CONTINUATION)
    assert bad["status"] == FAILED and bad["reason"] == "SNES DIVERGED_MAX_IT", bad
    assert "Xi_2=0.001" in bad["message"] and bad["newton_iterations"] == 50


def test_incline_strong_plane_source_is_inadmissible_not_converged(incline_map):
    """varsigma = 2 away from sigma = 1: the march converges to a profile with T < 0 inside the layer,
    which is refused by name; at sigma = 0.9 both paths give the same admissible answer."""
    bad = run_point(incline_map.point, 0.05, 2.0, incline_maps.WITH_CONTINUATION)
    assert bad["status"] == FAILED and bad["reason"] == "inadmissible: T <= 0", bad
    assert "must be > 0" in bad["message"]
    with_, without = (run_point(incline_map.point, 0.9, 2.0, v) for v in incline_map.variants)
    assert with_["status"] == without["status"] == CONVERGED
    assert with_["metrics"]["u_surface"] == pytest.approx(without["metrics"]["u_surface"], abs=1e-9)


def test_collapse_delta_dt_points():
    """delta = 1e-3 with a fixed dt = 0.1 runs to t = 0.5; delta = 1e-9 without the viscosity cap stops with
    Newton's divergence after the step cut; dt = 0.5 breaks the interface CFL limit."""
    m = collapse_maps.delta_dt_map(quick=True)
    good = run_point(m.point, 1e-3, 0.1, collapse_maps.NO_CAP, collapse_maps.reason_of)
    assert good["status"] == CONVERGED, good["message"]
    g = good["metrics"]
    assert g["t"] == pytest.approx(0.5) and g["steps"] == 5 and abs(g["mass_drift"]) < 1e-10
    assert 1.05 < g["front"] < 1.3 and 0.85 < g["height"] < 1.0  # the column has started to slump
    bad = run_point(m.point, 1e-9, 0.1, collapse_maps.NO_CAP, collapse_maps.reason_of)
    assert bad["status"] == FAILED and bad["reason"] == "dt below dt_min (SNES DIVERGED_MAX_IT)", bad
    assert "raise regularisation.delta" in bad["message"]
    large = run_point(m.point, 1e-3, 0.5, collapse_maps.DEFAULT_CAP, collapse_maps.reason_of)
    assert large["status"] == FAILED and large["reason"] == "interface CFL limit exceeded", large


def test_collapse_mesh_grain_points():
    """h = r0/10 with d = 0.4 r0 runs under the Jop law; h = 0.07 r0 (< d/4) is refused for Jop."""
    m = collapse_maps.mesh_grain_map(quick=True)
    good = run_point(m.point, 0.1, 0.4, collapse_maps.JOP, collapse_maps.reason_of)
    assert good["status"] == CONVERGED, good["message"]
    assert good["metrics"]["h_over_r0"] == pytest.approx(0.1) and 1.0 < good["metrics"]["front"] < 1.2
    refused = run_point(m.point, 0.07, 0.4, collapse_maps.JOP, collapse_maps.reason_of)
    assert refused["status"] == FAILED and refused["reason"] == "refused: h < d/4 (Jop ill posed)", refused
    assert "barker_gray" in refused["message"] and refused["wall_s"] < 1


def test_cli_incline_quick_writes_csv_and_png(cli, tmp_path):
    out = tmp_path / "incline"
    result = cli(["stability", "incline", "--quick", "-o", out])
    assert result.returncode == 0, result.stderr
    rows = _rows(out / "sigma_varsigma.csv")
    assert len(rows) == 2 * len(incline_maps.QUICK_SIGMA) * len(incline_maps.QUICK_VARSIGMA)
    statuses = {r["status"] for r in rows}
    assert statuses == {CONVERGED, FAILED}
    assert all(r["reason"] and r["message"] for r in rows if r["status"] == FAILED)
    assert all(float(r["residual"]) < 1e-8 for r in rows if r["status"] == CONVERGED)
    assert (out / "sigma_varsigma.png").stat().st_size > 10000
    assert "![sigma_varsigma](sigma_varsigma.png)" in (out / "report.md").read_text()


@pytest.mark.slow
@pytest.mark.parametrize("scene", ["vibrocell", "collapse"])
def test_cli_quick_maps_of_the_other_scenes(cli, tmp_path, scene):
    """`fem-granular stability SCENE --quick` (the CI form): every map has converged and failed
    points, every failure a reason and a diagnosis, and a PNG and a report entry."""
    out = tmp_path / scene
    result = cli(["stability", scene, "--quick", "-o", out])
    assert result.returncode == 0, result.stderr
    maps = sorted(out.glob("*.csv"))
    assert maps, list(out.iterdir())
    report = (out / "report.md").read_text()
    for path in maps:
        rows = _rows(path)
        assert {r["status"] for r in rows} == {CONVERGED, FAILED}, path.name
        assert all(r["reason"] and r["message"] for r in rows if r["status"] == FAILED)
        assert path.with_suffix(".png").stat().st_size > 10000
        assert f"({path.stem}.png)" in report
