"""The scene registry and the Python API: a new scene is one sub-package and one register() line
(tests/minimal_scene), and a case runs from Python as from the command line."""

import json

import pytest
from dolfinx import fem
from mpi4py import MPI

from fem_granular import scenes
from fem_granular.case import CaseError
from fem_granular.run import load, run


@pytest.fixture
def minimal():
    scenes.register(scenes.Scene("minimal", "Poisson on the unit interval (a test scene)", "minimal_scene"))
    yield
    scenes.unregister("minimal")


def test_a_new_scene_is_one_package_and_one_registry_line(minimal, tmp_path):
    case = load({"scene": "minimal"}, {"mesh.cells": 32})
    result = run(case, tmp_path / "poisson")
    assert result.code == 0 and result.folder == tmp_path / "poisson"
    assert result.summary["u_half"] == pytest.approx(1.0, abs=2e-3) and result.summary["newton_iterations"] == 1
    written = json.loads((result.folder / "summary.json").read_text())
    assert written["u_half"] == result.summary["u_half"] and written["case"]["mesh"]["cells"] == 32
    with pytest.raises(CaseError, match="mesh.cells"):
        load({"scene": "minimal", "mesh": {"cells": 1}})
    with pytest.raises(CaseError, match="minimal"):  # the refusal of an unknown scene lists the registered ones
        load({"scene": "nonesuch"})


def test_the_registry_refuses_a_name_twice_and_names_the_known_ones():
    with pytest.raises(ValueError, match="registered already"):
        scenes.register(scenes.Scene("incline", "again", "fem_granular.scenes.incline"))
    with pytest.raises(KeyError, match="incline, vibrocell, collapse"):
        scenes.get("nonesuch")
    assert list(scenes.SCENES) == ["incline", "vibrocell", "collapse"]


def test_python_api_runs_a_scene_case_with_overrides(tmp_path):
    from conftest import CASES

    result = run(load(CASES / "vibrocell" / "column_V3_gd.yaml", {"base.V_star": 3.5, "output.plots": False}),
                 tmp_path / "column")
    assert result.code == 0 and result.summary["scene"] == "vibrocell"
    assert json.loads((result.folder / "summary.json").read_text())["case"]["base"]["V_star"] == 3.5
    # a hotter base (V* = 3.5 against the case's 3) lifts the bed: the calibrated V* = 3 column peaks at 6.6
    assert result.summary["phi_peak_height"] > 6.6 and 0 < result.summary["phi_peak"] < 0.3
    # the end state comes back as dolfinx Functions, the XDMF file's fields
    phi = result.fields["phi"]
    assert isinstance(phi, fem.Function) and set(result.fields) >= {"phi", "Theta"}
    peak = phi.function_space.mesh.comm.allreduce(phi.x.array.max(), op=MPI.MAX)
    assert peak == pytest.approx(result.summary["phi_peak"], rel=1e-2)


def test_python_api_reports_a_failed_run_as_the_command_line_does(tmp_path):
    """B1 in the seed's wall case packs (docs/vibrocell.md §6.9): code 3, the folder left .partial, no summary."""
    from conftest import CASES

    result = run(CASES / "vibrocell" / "walls_V3_brey.yaml", tmp_path / "b1")
    assert result.code == 3 and result.summary is None
    assert result.folder == tmp_path / "b1.partial" and (result.folder / "FAILED.txt").exists()
    assert not (tmp_path / "b1").exists() and result.fields == {}
