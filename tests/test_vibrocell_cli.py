"""The vibrocell scene through the command line: bad cases exit 2, runs write complete folders,
`mpirun -n 2` equals serial."""

import json

import pytest
from conftest import CASES, assert_bad_case

VC = CASES / "vibrocell"


@pytest.mark.parametrize(
    "case, words",
    [
        ({"physics": {"restitution": 1.2}}, ["physics.restitution", "1.2", "less than or equal to 1"]),
        ({"cell": {"n_grains": -5}}, ["cell.n_grains", "-5", "greater than 0"]),
        ({"physics": {"closure": "lun_savage"}}, ["physics.closure", "lun_savage", "garzo_dufty"]),
        ({"cell": {"dimension": 1}, "walls": {"e_wall_left": 0.62}}, ["dimension = 1 needs elastic side walls"]),
        ({"figure": {"delta_e": [-0.2, 0.2]}}, ["figure.delta_e", "must contain the case's own walls"]),
        ({"figure": {"closures": ["jenkins_richman"]}}, ["must include physics.closure"]),
        ({"cell": {"n_grains": 5000}}, ["n_grains = 5000", "more than the cell"]),
        ({"base": {"V_star": -1}}, ["base.V_star", "-1"]),
        ({"initial": {"profile": "column"}}, ["initial.profile = column", "start of a transient run"]),
        ({"mode": "transient", "initial": {"profile": "column"}}, ["initial.profile = column", "1D column itself"]),
        ({"initial": {"profile": "sinusoidal"}}, ["initial.profile", "sinusoidal", "uniform"]),
    ],
)
def test_bad_vibrocell_case_exits_2(cli, write_case, tmp_path, case, words):
    assert_bad_case(cli, write_case({"scene": "vibrocell", **case}), tmp_path / "out", words)


def test_bare_keys_of_the_issue_resolve(cli):
    keys = {"closure": "brey", "restitution": 0.9, "e_base": 0.95, "e_wall_left": 0.8, "e_wall_right": 0.9,
            "V_star": 4, "n_grains": 30, "width": 6.6, "height": 50, "dimension": 2}
    args = ["validate", VC / "column_V3_gd.yaml"]
    for k, v in keys.items():
        args += ["--set", f"{k}={v}"]
    result = cli(args)
    assert result.returncode == 0, result.stderr
    import yaml

    resolved = yaml.safe_load(result.stdout)
    assert resolved["physics"]["closure"] == "brey" and resolved["walls"]["e_wall_left"] == 0.8
    assert resolved["base"]["V_star"] == 4 and resolved["cell"]["dimension"] == 2


def _summary(path):
    return json.loads((path / "summary.json").read_text())


def test_column_run_writes_a_complete_folder(cli, tmp_path):
    out = tmp_path / "col"
    result = cli(["run", VC / "column_V3_gd.yaml", "-o", out])
    assert result.returncode == 0, result.stderr
    s = _summary(out)
    for key in ("omega_roll", "roll_centre_x", "roll_centre_y", "inversion_height", "phi_peak", "bed_height",
                "mass_error", "energy_balance_residual", "newton_iterations", "dofs"):
        assert key in s, key
    assert s["dimension"] == 1 and s["omega_roll"] == 0.0 and s["mass_error"] < 1e-8
    assert abs(s["energy_balance_residual"]) < 1e-6
    assert s["calibration"]["input_factor"] == 0.15
    for name in ("profiles.csv", "profiles.png", "fields.xdmf", "fields.h5", "summary.json"):
        assert (out / name).stat().st_size > 0


@pytest.mark.parametrize("case, sets", [
    ("column_V3_gd.yaml", []),
    pytest.param("walls_V3_gd.yaml", ["cells_x=4", "cells_y=32", "plots=false"], marks=pytest.mark.slow),
])
def test_two_ranks_equal_serial(cli, tmp_path, case, sets):
    results = {}
    for ranks in (1, 2):
        out = tmp_path / f"n{ranks}"
        args = ["run", VC / case, "-o", out]
        for s in sets:
            args += ["--set", s]
        result = cli(args, ranks=ranks)
        assert result.returncode == 0, result.stderr[-3000:]
        results[ranks] = _summary(out)
    a, b = results[1], results[2]
    assert b["provenance"]["mpi_ranks"] == 2 and a["dofs"] == b["dofs"]
    for key in ("phi_peak", "bed_height", "Theta_base", "Theta_min", "mass", "base_input", "omega_roll",
                "roll_centre_x", "roll_centre_y"):
        if a.get(key) is None:
            assert b.get(key) is None
            continue
        assert b[key] == pytest.approx(a[key], rel=1e-6, abs=1e-10), key
    assert abs(a["energy_balance_residual"]) < 1e-5 and abs(b["energy_balance_residual"]) < 1e-5
