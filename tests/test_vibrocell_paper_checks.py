"""The seed's qualitative results (docs/vibrocell.md §6.8) in the calibrated dilute regime (§6.7):
40 grains in the 6.6 d cell, 0.15 x the derived base input, e = 0.98."""

import pytest
from mpi4py import MPI

from fem_granular.case import validate_case
from fem_granular.scenes.vibrocell.scene import solve_family


def calibrated(V_star, height, closures, cells_y=240):
    return validate_case({"scene": "vibrocell", "physics": {"closure": closures[0], "restitution": 0.98},
                          "cell": {"height": height, "n_grains": 40}, "base": {"V_star": V_star, "input_factor": 0.15},
                          "mesh": {"cells_y": cells_y}, "figure": {"closures": closures},
                          "output": {"xdmf": False, "plots": False}})


@pytest.fixture(scope="module")
def V6():
    members = solve_family(calibrated(6.0, 80.0, ["garzo_dufty", "jenkins_richman", "brey", "jenkins_richman_mu"]),
                           MPI.COMM_WORLD)
    return {m["closure"]: m["diag"] for m in members}


@pytest.fixture(scope="module")
def V3():
    (member,) = solve_family(calibrated(3.0, 40.0, ["garzo_dufty"], cells_y=160), MPI.COMM_WORLD)
    return member["diag"]


def test_thermal_inversion_with_the_mu_term_only(V6):
    """V* = 6: GD and the Brey variants show a temperature minimum and an upturn above it; JR does not."""
    assert V6["jenkins_richman"]["inversion_height"] is None
    for closure in ("garzo_dufty", "brey", "jenkins_richman_mu"):
        assert V6[closure]["inversion_height"] is not None, closure
        assert 25 < V6[closure]["inversion_height"] < 50, (closure, V6[closure]["inversion_height"])
    # the prototype (docs/vibrocell.md §6.12): the GD minimum near y* = 38.5 with Theta* = 7.24
    assert V6["garzo_dufty"]["inversion_height"] == pytest.approx(38.5, abs=1.5)
    assert V6["garzo_dufty"]["Theta_min"] == pytest.approx(7.24, rel=0.03)


def test_jr_and_gd_agree_in_the_bed(V6):
    """docs/vibrocell.md §6.12: JR within about 1 % of GD below y* = 30 (seed: the Theta profiles agree for y* < 30)."""
    import numpy as np

    y, _, T_gd = V6["garzo_dufty"]["profiles"]["centre"]
    _, _, T_jr = V6["jenkins_richman"]["profiles"]["centre"]
    low = y < 30
    assert np.abs(T_jr[low] / T_gd[low] - 1).max() < 0.02
    _, phi_gd, _ = V6["garzo_dufty"]["profiles"]["centre"]
    _, phi_jr, _ = V6["jenkins_richman"]["profiles"]["centre"]
    assert abs(phi_jr.max() / phi_gd.max() - 1) < 0.02  # the phi profiles agree (seed Figure 3)


def test_stronger_shaking_makes_a_thinner_taller_bed(V3, V6):
    gd6 = V6["garzo_dufty"]
    assert gd6["phi_peak"] < V3["phi_peak"]
    assert gd6["bed_height"] > V3["bed_height"]
    assert gd6["phi_peak_height"] > V3["phi_peak_height"]
    # the prototype's numbers (docs/vibrocell.md §6.12): V* = 3 peak 0.195 at y* = 6.5, 99 % of the mass below 23.6;
    # V* = 6 peak 0.097 at y* = 16 with 99 % below 52.5
    assert V3["phi_peak"] == pytest.approx(0.195, rel=0.03) and V3["bed_height"] == pytest.approx(23.6, rel=0.03)
    assert gd6["phi_peak"] == pytest.approx(0.097, rel=0.03) and gd6["bed_height"] == pytest.approx(52.5, rel=0.03)


def test_seed_loading_packs_and_stops_with_a_diagnosis(cli, tmp_path):
    """The seed's 256 grains with the derived (uncalibrated) base input: a dense, Leidenfrost-like bed
    (docs/vibrocell.md §6.7) that the continuum cannot carry to a steady state; the run must stop loudly."""
    from conftest import CASES

    out = tmp_path / "seed"
    result = cli(["run", CASES / "vibrocell" / "fig2_elastic_V3.yaml", "--set", "n_grains=256", "--set",
                  "input_factor=1", "--set", "cells_y=400", "--set", "figure.closures=[garzo_dufty]",
                  "--set", "closure=garzo_dufty", "-o", out])
    assert result.returncode == 3, result.stderr[-2000:]
    assert "pseudo-time" in result.stderr and ("dt fell below" in result.stderr or "inadmissible" in result.stderr)
    assert not out.exists()


def _stopped_at(stderr):
    """(t, x, y) of a transient's inadmissibility diagnosis."""
    import re

    found = re.search(r"inadmissible state at t = ([\d.]+) .*phi = [\d.]+ at \(x, y\) = \(([-\d.e]+), ([-\d.e]+)\)",
                      stderr)
    assert found, stderr[-2000:]
    return tuple(float(v) for v in found.groups())


def test_brey_b1_in_the_wall_case_packs_against_the_dissipative_wall(cli, tmp_path):
    """B1 in physical time from the elastic-wall state: the gas packs against the e_w = 0.62 wall near
    t = 10.6 (16 x 64 cells: t = 11.1 at y = 5.2), and the run stops there with exit 3 and its history."""
    import csv

    from conftest import CASES

    out = tmp_path / "b1"
    result = cli(["run", CASES / "vibrocell" / "walls_V3_brey.yaml", "-o", out])
    assert result.returncode == 3, result.stderr[-2000:]
    t, x, y = _stopped_at(result.stderr)
    assert 8 < t < 14 and x == 0.0 and 3 < y < 8, (t, x, y)
    assert not out.exists()
    with open(out.with_name("b1.partial") / "history.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert float(rows[-1]["t"]) == pytest.approx(t, rel=1e-5)


def test_brey_b1_conductivity_is_what_packs_the_wall_layer():
    """Swapping one coefficient between B1 and B2 (JR + Brey's mu): B2 with B1's conductivity packs at the
    wall like B1; B1 with B2's (JR's) conductivity does not. Brey's mu term and the dissipation do not
    decide it (docs/vibrocell.md §6.9)."""
    from dataclasses import replace

    from fem_granular.scenes.vibrocell import closures
    from fem_granular.scenes.vibrocell.scene import AdmissibilityError, solve_transient

    def run(closure):
        saved = closures.CLOSURES["brey"]
        closures.CLOSURES["brey"] = closure
        try:
            case = validate_case({"scene": "vibrocell", "mode": "transient", "physics": {"closure": "brey"},
                                  "cell": {"height": 40, "n_grains": 40},
                                  "base": {"V_star": 3.0, "input_factor": 0.15},
                                  "walls": {"e_wall_left": 0.62, "e_wall_right": 0.79},
                                  "initial": {"profile": "column"},
                                  "mesh": {"cells_x": 6, "cells_y": 24},
                                  "transient": {"t_end": 40, "dt": 0.01, "dt_max": 5}})
            solve_transient(case, MPI.COMM_WORLD, None)
            return "admissible"
        except AdmissibilityError:
            return "packed"
        finally:
            closures.CLOSURES["brey"] = saved

    B1, B2, JR = closures.BREY, closures.JENKINS_RICHMAN_MU, closures.JENKINS_RICHMAN
    assert run(B1) == "packed"
    assert run(replace(B2, conductivity=B1.conductivity)) == "packed"
    assert run(replace(B1, conductivity=JR.conductivity)) == "admissible"
    assert run(replace(B1, mu_coefficient=lambda phi, Theta, e: 0 * phi * Theta)) == "packed"


def test_brey_b1_transient_settles_on_the_steady_roll():
    """Where B1 has a state (delta_e = -0.1), physical time from the elastic-wall state settles on the
    steady solver's roll: omega* 6.374e-2, 18 to 32 times GD's (docs/vibrocell.md §6.9)."""
    from fem_granular.scenes.vibrocell.roll import roll_diagnostics, streamfunction
    from fem_granular.scenes.vibrocell.scene import solve_transient

    common = {"scene": "vibrocell", "physics": {"closure": "brey"}, "cell": {"height": 40, "n_grains": 40},
              "base": {"V_star": 3.0, "input_factor": 0.15}, "walls": {"e_wall_left": 0.9, "e_wall_right": 1.0},
              "mesh": {"cells_x": 8, "cells_y": 32}}
    (steady,) = solve_family(validate_case(common), MPI.COMM_WORLD)
    problem, _, rows = solve_transient(validate_case({**common, "mode": "transient", "initial": {"profile": "column"},
                                                      "transient": {"t_end": 400, "dt": 0.01, "dt_max": 5}}),
                                       MPI.COMM_WORLD, None)
    transient = roll_diagnostics(problem, streamfunction(problem))["omega_roll"]
    assert steady["roll"]["omega_roll"] == pytest.approx(6.374e-2, rel=2e-3)
    assert transient == pytest.approx(steady["roll"]["omega_roll"], rel=1e-3)


def test_the_seeds_own_256_grains_pack_in_physical_time(cli, tmp_path):
    """The seed's configuration (256 grains, derived input, uniform start) marched in physical time: a
    layer packs against the left wall above a hot base layer near t = 19: exit 3, no steady gas."""
    from conftest import CASES

    out = tmp_path / "seed"
    result = cli(["run", CASES / "vibrocell" / "seed_256.yaml", "-o", out])
    assert result.returncode == 3, result.stderr[-2000:]
    t, x, y = _stopped_at(result.stderr)
    assert 10 < t < 30 and x == 0.0 and 10 < y < 25, (t, x, y)
