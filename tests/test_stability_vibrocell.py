"""The vibrocell stability map (V* x e, ln phi or phi): two pinned points through the map's own
point runner, the linear density's failure mode, the map's extra diagnoses, and the agreement of
the log and linear density unknowns where both converge."""

import numpy as np
import pytest
from mpi4py import MPI

from fem_granular.scenes.vibrocell.scene import diagnostics, solve_steady
from fem_granular.solve.snes import SolveError
from fem_granular.solve.stepping import SteppingError
from fem_granular.stability import CONVERGED, FAILED, run_point
from fem_granular.stability import vibrocell as stab

CELLS = 80  # the quick map's mesh


def record(V_star, restitution, variant):
    def point(x, y, v):
        return stab.solve_point(x, y, stab.DENSITY_UNKNOWN[v], CELLS, stab.QUICK_MAX_STEPS)

    return run_point(point, V_star, restitution, variant, reason_of=stab.reason_of)


def test_calibrated_point_converges_to_the_calibrated_column():
    """V* = 3, e = 0.98 with ln phi: the calibration of docs/vibrocell.md §6.12 (peak 0.195 at y 6.5, 99 % of the
    mass below 23.6), the grain count kept, the energy balanced."""
    r = record(3.0, 0.98, stab.LOG_DENSITY)
    assert r["status"] == CONVERGED, r["message"]
    m = r["metrics"]
    assert m["mass_error"] < 1e-8
    assert abs(m["energy_balance_residual"]) < stab.ENERGY_BOUND
    assert 0.19 < m["phi_peak"] < 0.205, m
    assert 22.5 < m["bed_height"] < 24.5, m
    assert 0 < m["phi_top"] < 1e-4, m  # positive, and the lid sits in the dilute top
    assert 7 < m["Theta_base"] < 11, m
    assert r["newton_iterations"] > 0


def test_dense_point_stops_with_the_packing_diagnosis():
    """V* = 0.5, e = 0.5: the bed packs; pseudo-time runs past the packing limit to phi = 1.2, and stops: reported
    as the diverged iterate it is (not as a packed bed), with the packing limit it passed."""
    r = record(0.5, 0.5, stab.LOG_DENSITY)
    assert r["status"] == FAILED
    assert r["reason"] == "inadmissible: phi > 1 (diverged past packing)", r
    assert "packing limit 0.635" in r["message"] and "no steady state" in r["message"], r["message"]
    assert r["metrics"] == {}  # nothing of the failed state is reported as a result


def test_linear_density_undershoot_is_a_failure_where_ln_phi_converges():
    """V* = 1, e = 0.98: the linear phi goes negative in the top on the way; ln phi converges."""
    linear = record(1.0, 0.98, stab.LINEAR_DENSITY)
    assert linear["status"] == FAILED
    assert linear["reason"] == "inadmissible: phi <= 0 (linear unknown)", linear
    assert "numerics.density_unknown = linear" in linear["message"], linear["message"]
    assert linear["metrics"] == {}
    assert record(1.0, 0.98, stab.LOG_DENSITY)["status"] == CONVERGED


def test_map_diagnoses_of_the_dilute_extreme():
    """e = e_b = 1: no steady state; a stall at dt_max: the residual floor; other stalls are left to the framework."""
    stall = "pseudo-time (1D column): steady residual 8.3e-07 still above 3.2e-08 after 400 steps (dt = {}, 503 Newton"
    elastic = stab.column_case(3.0, 1.0, "log", CELLS)
    assert isinstance(stab._classified(SteppingError(stall.format(257)), elastic), stab.NoSteadyStateError)
    hot = stab.column_case(30.0, 0.9999, "log", CELLS)
    floor = stab._classified(SteppingError(stall.format("1e+08")), hot)
    assert stab.reason_of(floor) == "pseudo-time: residual floor at dt_max"
    assert stab._classified(SteppingError(stall.format("7.4e-07")), hot) is None
    newton = SolveError("vibrocell_", -5, [3.7e-3] * 51, {"steady residual": "3.692e-03"})
    collapse = SteppingError(f"pseudo-time (1D column): dt fell below 5e-08 after 34 steps; last failure: {newton}")
    collapse.__cause__ = newton
    assert stab.reason_of(collapse) == "pseudo-time: dt collapsed (SNES DIVERGED_MAX_IT)"


@pytest.fixture(scope="module")
def log_and_linear_columns():
    """The V* = 3, e = 0.98 column with either density unknown, at 40 and 80 cells: {cells: {unknown: profiles}}."""
    out = {}
    for cells in (40, 80):
        for unknown in ("log", "linear"):
            problem, _ = solve_steady(stab.column_case(3.0, 0.98, unknown, cells), MPI.COMM_WORLD)
            out.setdefault(cells, {})[unknown] = diagnostics(problem)["profiles"]["centre"]
    return out


def test_log_and_linear_density_agree_to_discretisation_order(log_and_linear_columns):
    """Two discretisations of the same equations: their difference is small and falls at second order."""
    differences = {}
    for cells, runs in log_and_linear_columns.items():
        (y, phi_log, T_log), (y_lin, phi_lin, T_lin) = runs["log"], runs["linear"]
        assert np.allclose(y, y_lin)
        assert phi_lin.min() > 0
        bulk = phi_log > 1e-3  # above it the stopping tolerance, not the mesh, sets the dilute top
        differences[cells] = (np.abs(phi_lin - phi_log).max() / phi_log.max(),
                              (np.abs(T_lin - T_log) / T_log)[bulk].max())
    d40, d80 = differences[40], differences[80]
    assert d80[0] < 2e-3 and d80[1] < 1e-3, differences
    assert d40[0] / d80[0] > 3 and d40[1] / d80[1] > 2.5, differences


def test_linear_temperature_unknown_agrees_with_ln_theta(log_and_linear_columns):
    """numerics.temperature_unknown = linear: the same column to discretisation accuracy, Theta positive."""
    case = stab.column_case(3.0, 0.98, "log", 80)
    case = case.model_copy(update={"numerics": case.numerics.model_copy(update={"temperature_unknown": "linear"})})
    problem, _ = solve_steady(case, MPI.COMM_WORLD)
    y, phi, T = diagnostics(problem)["profiles"]["centre"]
    _, phi_log, T_log = log_and_linear_columns[80]["log"]
    bulk = phi_log > 1e-3
    assert T.min() > 0
    assert np.abs(phi - phi_log).max() / phi_log.max() < 5e-4  # measured 5.8e-5
    assert (np.abs(T - T_log) / T_log)[bulk].max() < 5e-4  # measured 1.8e-4
