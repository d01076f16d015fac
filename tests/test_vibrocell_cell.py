"""The 2D vibrated cell: elastic walls reproduce the 1D column (with a spurious velocity that falls
with the mesh), swapping the wall restitutions mirrors the roll, the grain count and the global
energy balance hold, and the roll turns the way the physics says (docs/vibrocell.md §3.10, §4.4, §6.5, §6.12)."""

import numpy as np
import pytest
from mpi4py import MPI

from fem_granular.case import validate_case
from fem_granular.scenes.vibrocell.scene import solve_family, solve_steady
from fem_granular.output.profiles import LineProfile, gather_nodal

CALIBRATED = {"physics": {"closure": "garzo_dufty", "restitution": 0.98}, "cell": {"height": 40, "n_grains": 40},
              "base": {"V_star": 3.0, "input_factor": 0.15}}


def cell_case(cells_x, cells_y, e_left=1.0, e_right=1.0, dimension=2, closure="garzo_dufty"):
    raw = {"scene": "vibrocell", **{k: dict(v) for k, v in CALIBRATED.items()}}
    raw["physics"]["closure"] = closure
    raw["cell"]["dimension"] = dimension
    raw["walls"] = {"e_wall_left": e_left, "e_wall_right": e_right}
    raw["mesh"] = {"cells_x": cells_x, "cells_y": cells_y}
    raw["output"] = {"xdmf": False, "plots": False}
    return validate_case(raw)


def test_elastic_walls_2d_matches_the_column_and_spurious_flow_falls():
    """With elastic walls the 2D solution is the 1D column up to a discretisation error: the
    hydrostatic balance is not exact with P2/P1 (docs/vibrocell.md §4.4), so a spurious flow remains, and both it
    and the 2D-1D difference must fall with the vertical spacing (measured: second order for the
    difference, about fourth order for the speed)."""
    differences, speeds, omegas = [], [], []
    for cells_y in (16, 32, 64):
        column, _ = solve_steady(cell_case(2, cells_y, dimension=1), MPI.COMM_WORLD)
        (member,) = solve_family(cell_case(3, cells_y), MPI.COMM_WORLD)
        y, th = gather_nodal(column.field(2))
        Theta_column = LineProfile(y, np.exp(th), 1)
        y2, _, Theta_centre = member["diag"]["profiles"]["centre"]
        _, _, Theta_left = member["diag"]["profiles"]["left"]
        differences.append(np.abs(Theta_centre / Theta_column.at(y2) - 1).max())
        assert np.abs(Theta_left / Theta_centre - 1).max() < 2 * differences[-1] + 1e-9
        speeds.append(member["diag"]["max_speed"])
        omegas.append(abs(member["roll"]["omega_roll"]))
    assert differences[0] / differences[1] > 3.5 and differences[1] / differences[2] > 3.5, differences
    assert speeds[0] / speeds[1] > 8 and speeds[1] / speeds[2] > 8, speeds
    assert differences[-1] < 5e-4 and speeds[-1] < 5e-5
    assert omegas[-1] < 1e-6 * 4.8  # a millionth of the calibrated wall case's roll (4.8e-3)


@pytest.fixture(scope="module")
def mirrored():
    """The seed's walls e_wL = 0.62, e_wR = 0.79 (Figures 5-7) and their mirror image."""
    out = {}
    for name, walls in (("left", (0.62, 0.79)), ("right", (0.79, 0.62))):
        (member,) = solve_family(cell_case(6, 24, *walls), MPI.COMM_WORLD)
        out[name] = member
    return out


def test_mirror_symmetry_flips_the_roll(mirrored):
    a, b = mirrored["left"], mirrored["right"]
    assert a["roll"]["omega_roll"] == pytest.approx(-b["roll"]["omega_roll"], rel=1e-6)
    assert a["roll"]["roll_centre_x"] == pytest.approx(6.6 - b["roll"]["roll_centre_x"], abs=1e-6)
    assert a["roll"]["roll_centre_y"] == pytest.approx(b["roll"]["roll_centre_y"], abs=1e-6)
    for wall, mirror in (("left", "right"), ("right", "left"), ("centre", "centre")):
        _, pa, Ta = a["diag"]["profiles"][wall]
        _, pb, Tb = b["diag"]["profiles"][mirror]
        assert np.abs(Ta / Tb - 1).max() < 1e-6 and np.abs(pa / pb - 1).max() < 1e-6


def test_dissipative_left_wall_turns_the_roll_anticlockwise_and_pulls_it_left(mirrored):
    roll = mirrored["left"]["roll"]
    assert roll["omega_roll"] > 0  # down at the cold left wall, up in the interior (docs/vibrocell.md §3.10, §6.5)
    assert roll["roll_centre_x"] < 6.6 / 2 - 0.2  # docs/vibrocell.md §6.8: 2.68 on 16 x 64 (prototype: 2.69)
    diag = mirrored["left"]["diag"]
    _, _, T_left = diag["profiles"]["left"]
    _, _, T_right = diag["profiles"]["right"]
    assert T_left[5:].mean() < T_right[5:].mean()  # the dissipative wall is colder


def test_grain_count_and_energy_balance(mirrored):
    for member in mirrored.values():
        diag = member["diag"]
        assert diag["mass_error"] < 1e-8
        assert abs(diag["energy_balance_residual"]) < 1e-5
        losses = diag["collisional_dissipation"] + diag["wall_loss_left"] + diag["wall_loss_right"]
        assert losses == pytest.approx(diag["base_input"], rel=1e-5)


def test_jr_roll_is_weaker_than_gd(mirrored):
    """Seed Figure 8, docs/vibrocell.md §6.5: JR (no mu term, smaller inelastic corrections) drives a weaker roll."""
    (jr,) = solve_family(cell_case(6, 24, 0.62, 0.79, closure="jenkins_richman"), MPI.COMM_WORLD)
    gd = mirrored["left"]["roll"]["omega_roll"]
    assert 0 < jr["roll"]["omega_roll"] < gd
    assert jr["roll"]["omega_roll"] / gd == pytest.approx(0.96, abs=0.03)  # docs/vibrocell.md §6.12: 4 % weaker
    assert jr["roll"]["roll_centre_x"] < 6.6 / 2 - 0.2  # shifted left in every closure
