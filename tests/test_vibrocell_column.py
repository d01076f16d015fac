"""The vibrocell equations on the 1D column against exact solutions: the dilute vibrated column
with the mu term (docs/vibrocell.md §6.3), the isothermal atmosphere (§6.2) and Haff's law (§6.1)."""

import math

import numpy as np
import pytest
from mpi4py import MPI

from fem_granular.case import validate_case
from fem_granular.output.profiles import LineProfile, gather_nodal
from fem_granular.scenes.vibrocell import reference as ref
from fem_granular.scenes.vibrocell.closures import CLOSURES
from fem_granular.scenes.vibrocell.scene import solve_steady, solve_transient


def column(**blocks):
    raw = {"scene": "vibrocell", "cell": {"dimension": 1, "width": 1.0}}
    for block, values in blocks.items():
        if isinstance(values, dict):
            raw.setdefault(block, {}).update(values)
        else:
            raw[block] = values
    return validate_case(raw)


def temperature_profile(problem):
    y, th = gather_nodal(problem.field(2))
    return LineProfile(y, np.exp(th), problem.case.mesh.velocity_degree - 1)


@pytest.fixture(scope="module")
def dilute_runs():
    """alpha = 0.9, N_A = 2 grains per d^2, V* = 3, e_b = 1, Boltzmann closure, H = 300 (the lid costs 5e-6)."""
    exact = ref.dilute_column(0.9, 2.0, 3.0)
    runs = {}
    for cells in (50, 100, 200):
        case = column(physics={"closure": "boltzmann", "restitution": 0.9},
                      cell={"height": 300.0, "n_grains": 2.0},  # N_A = 2 grains per d^2 of base: Phi = pi/3
                      base={"V_star": 3.0, "contact_density": "dilute"},
                      mesh={"cells_y": cells, "grading": 2.0}, steady={"tol": 1e-11})
        problem, stats = solve_steady(case, MPI.COMM_WORLD)
        runs[cells] = (problem, stats)
    return exact, runs


def test_dilute_column_base_temperature_converges_to_exact(dilute_runs):
    exact, runs = dilute_runs
    errors = []
    for cells, (problem, _) in runs.items():
        T = temperature_profile(problem)
        errors.append(abs(T.at([0.0])[0] - exact.T0) / exact.T0)
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[-1] < 3e-4, errors
    assert rates.min() > 1.7, (errors, rates)  # second order (P1 temperature)


def test_dilute_column_profile_and_thermal_inversion(dilute_runs):
    exact, runs = dilute_runs
    problem, _ = runs[200]
    T = temperature_profile(problem)
    z = np.linspace(0.0, 120.0, 61)
    assert np.abs(T.at(z) / exact.T(z) - 1).max() < 2e-3
    # the temperature minimum (thermal inversion) where the exact solution has it
    zz = np.linspace(5, 60, 2201)
    assert zz[np.argmin(T.at(zz))] == pytest.approx(exact.z_min, abs=0.5)
    assert T.at(zz).min() == pytest.approx(exact.T_min, rel=2e-3)


def test_dilute_column_keeps_the_grain_count(dilute_runs):
    _, runs = dilute_runs
    for problem, _ in runs.values():
        assert abs(problem.mass() / problem.target_mass() - 1) < 1e-9


@pytest.mark.parametrize("Phi", [0.5, 3.0])
def test_isothermal_atmosphere(Phi):
    """e = 1 and a thermal base at Theta0: no dissipation, so Theta = Theta0 and p' = -phi (dense CS)."""
    Theta0, H = 2.0, 30.0
    exact = ref.isothermal_atmosphere(Theta0, Phi, H, dense=True)
    errors = []
    for cells in (60, 120):
        case = column(physics={"closure": "jenkins_richman", "restitution": 1.0},
                      cell={"height": H, "n_grains": Phi * 6 / math.pi},
                      base={"type": "thermal", "Theta_base": Theta0}, initial={"Theta": Theta0},
                      mesh={"cells_y": cells, "grading": 1.0}, steady={"tol": 1e-12})
        problem, _ = solve_steady(case, MPI.COMM_WORLD)
        y, l = gather_nodal(problem.field(0))
        _, th = gather_nodal(problem.field(2))
        assert np.abs(np.exp(th) - Theta0).max() < 1e-7 * Theta0  # to the pseudo-time stopping tolerance
        phi, phi_exact = np.exp(l), exact.phi(y)
        # relative error below 2/3 of the height; at the lid (phi ~ 1e-5..1e-7) the last cell's
        # balance is only weakly enforced, so the check there is absolute
        present = y <= 20.0
        errors.append(np.abs(phi[present] / phi_exact[present] - 1).max())
        assert np.abs(phi - phi_exact).max() < 1e-3 * phi_exact.max()
    assert errors[-1] < 3e-3 and errors[0] / errors[1] > 3.0, errors  # second order


@pytest.mark.parametrize("closure", ["jenkins_richman", "garzo_dufty", "brey", "boltzmann"])
def test_haff_law_each_closure(closure):
    """g = 0, adiabatic base, elastic walls: a uniform gas cools as Theta0/(1 + t/t0)^2."""
    phi, Theta0, e, t_end = 0.1, 10.0, 0.9, 2.0
    case = column(physics={"closure": closure, "restitution": e, "gravity": 0.0},
                  cell={"height": 4.0, "n_grains": 4.0 * phi * 6 / math.pi},
                  base={"type": "adiabatic"}, initial={"Theta": Theta0}, mode="transient",
                  transient={"t_end": t_end, "dt": 0.02, "adaptive": False, "scheme": "bdf2"},
                  mesh={"cells_y": 4, "grading": 1.0})
    problem, stats, rows = solve_transient(case, MPI.COMM_WORLD, None)
    zeta0 = float(CLOSURES[closure].cooling_rate(phi, Theta0, e))
    law = ref.haff(Theta0, zeta0)
    assert rows[-1]["t"] == pytest.approx(t_end)
    assert rows[-1]["Theta_mean"] == pytest.approx(law.Theta(t_end), rel=2e-4)
    assert rows[-1]["mass"] == pytest.approx(rows[0]["mass"], rel=1e-12)


def test_a_failed_transient_keeps_the_history_of_its_steps(tmp_path, monkeypatch):
    """A transient run that fails (here every solve after the fifth) leaves history.csv, one row per accepted
    step, in its .partial folder beside the error, for the diagnosis."""
    import csv

    from fem_granular.output.run_dir import RunDirectory
    from fem_granular.solve import snes
    from fem_granular.solve.stepping import SteppingError

    case = column(physics={"closure": "garzo_dufty", "restitution": 0.9, "gravity": 0.0},
                  cell={"height": 2.0, "n_grains": 0.4}, base={"type": "adiabatic"}, initial={"Theta": 10.0},
                  mode="transient", transient={"t_end": 1.0, "dt": 0.02, "adaptive": False},
                  mesh={"cells_y": 4, "grading": 1.0})
    solve, calls = snes.NonlinearSolver.solve, []

    def failing_after_five(self, context=None):
        calls.append(context)
        if len(calls) > 5:
            raise snes.SolveError(self.prefix, -5, [1.0, 0.5], context)
        return solve(self, context)

    monkeypatch.setattr(snes.NonlinearSolver, "solve", failing_after_five)
    run_dir = RunDirectory(tmp_path / "run")
    with pytest.raises(SteppingError):
        solve_transient(case, MPI.COMM_WORLD, run_dir)
    with open(run_dir.staging / "history.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert [int(r["step"]) for r in rows] == [1, 2, 3, 4, 5]
    assert float(rows[-1]["t"]) == pytest.approx(0.1)


@pytest.mark.parametrize("scheme, order", [("backward_euler", 1), ("bdf2", 2)])
def test_haff_law_shows_the_time_order(scheme, order):
    phi, Theta0, e, t_end = 0.2, 10.0, 0.8, 1.0
    errors = []
    for dt in (0.05, 0.025, 0.0125):
        case = column(physics={"closure": "garzo_dufty", "restitution": e, "gravity": 0.0},
                      cell={"height": 2.0, "n_grains": 2.0 * phi * 6 / math.pi},
                      base={"type": "adiabatic"}, initial={"Theta": Theta0}, mode="transient",
                      transient={"t_end": t_end, "dt": dt, "adaptive": False, "scheme": scheme},
                      mesh={"cells_y": 4, "grading": 1.0})
        _, _, rows = solve_transient(case, MPI.COMM_WORLD, None)
        law = ref.haff(Theta0, float(CLOSURES["garzo_dufty"].cooling_rate(phi, Theta0, e)))
        errors.append(abs(rows[-1]["Theta_mean"] - law.Theta(t_end)))
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(rates - order) < 0.2), (errors, rates)
