"""Collapse case files: bad values exit 2 with one line naming the key; bare names work in --set."""

import json

import pytest
import yaml
from conftest import CASES, assert_bad_case

A1 = CASES / "collapse" / "a1.yaml"


@pytest.mark.parametrize(
    "physics, mesh, words",
    [
        ({"aspect_ratio": 0.0}, {}, ["physics.aspect_ratio", "greater than 0"]),
        ({"aspect_ratio": -1.0}, {}, ["physics.aspect_ratio", "-1.0"]),
        ({"mu_s": 0.5, "mu_2": 0.5}, {}, ["mu_2 = 0.5 must exceed mu_s = 0.5"]),
        ({"mu_s": 0.7, "mu_2": 0.4}, {}, ["mu_2 = 0.4 must exceed mu_s = 0.7"]),
        ({"I_0": 0.0}, {}, ["physics.I_0", "greater than 0"]),
        ({"I_0": -0.3}, {}, ["physics.I_0", "-0.3"]),
        ({}, {"h_over_d": 3.0}, ["mesh.h_over_d = 3.0", "coarser than allowed"]),
        ({"r0": 0.01}, {"h_over_d": 1.0}, ["coarser than allowed", "r0/10"]),  # d/r0 = 0.2: h = r0/5
        ({}, {"h_over_d": 0.1}, ["finer than d/4", "ill posed", "barker_gray"]),
        ({"d": 0.05}, {}, ["d = 0.05 m must be smaller than r0"]),
        ({"geometry": "spherical"}, {}, ["physics.geometry", "spherical", "axisymmetric"]),
        ({"stop_length": 1.5, "law": "barker_gray"}, {}, ["stop_length = 1.5", "law: jop"]),
        ({"stop_length": -1.0}, {}, ["physics.stop_length", "-1.0"]),
    ],
)
def test_bad_collapse_case_exits_2(cli, write_case, tmp_path, physics, mesh, words):
    assert_bad_case(cli, write_case({"scene": "collapse", "physics": physics, "mesh": mesh}), tmp_path / "out", words)


def test_barker_gray_allows_meshes_below_the_jop_limit(cli):
    result = cli(["validate", A1, "--set", "law=barker_gray", "--set", "h_over_d=0.2"])
    assert result.returncode == 0, result.stderr


def test_bare_names_resolve(cli):
    result = cli(["validate", A1, "--set", "aspect_ratio=2", "--set", "geometry=planar", "--set", "mu_2=0.8",
                  "--set", "I_0=0.35", "--set", "r0=0.02", "--set", "h_over_d=1"])
    assert result.returncode == 0, result.stderr
    physics = yaml.safe_load(result.stdout)["physics"]
    assert physics["aspect_ratio"] == 2 and physics["geometry"] == "planar" and physics["mu_2"] == 0.8
    assert physics["I_0"] == 0.35 and physics["r0"] == 0.02


def test_collapse_schema_documents_every_key(cli):
    schema = json.loads(cli(["schema"]).stdout)
    collapse = next(s for s in schema["oneOf"] if s["properties"]["scene"].get("default") == "collapse")
    defs = collapse["$defs"]
    missing = [(block, k) for block, d in defs.items() for k, v in d["properties"].items() if not v.get("description")]
    assert not missing
    physics = defs["Physics"]["properties"]
    assert physics["mu_s"]["symbol"] == "μ_s" and physics["r0"]["unit"] == "m"
    assert physics["aspect_ratio"]["symbol"] == "a"


def test_a_floor_blend_that_would_overflow_exits_2(cli, write_case, tmp_path):
    case = write_case({"scene": "collapse", "regularisation": {"eta_max": 1e20, "floor_exponent": 16}})
    assert_bad_case(cli, case, tmp_path / "out", ["regularisation", "eta_max = 1e+20", "floor_exponent = 16",
                                                  "overflows"])


def test_a_run_that_ends_before_arrest_says_so(tmp_path):
    """time.max_steps ends the march early: the summary says how it ended, not only that it did not arrest."""
    from conftest import CASES

    from fem_granular.run import load, run

    result = run(load(CASES / "collapse" / "a0p5.yaml", {"time.max_steps": 3, "output.xdmf": False,
                                                        "output.plots": False}), tmp_path / "short")
    assert result.code == 0
    assert result.summary["arrested"] is False and result.summary["finished_by"] == "max_steps"
    assert result.summary["steps"] == 3


def test_bench_paths_is_the_collapses_alone(cli, tmp_path):
    for args in (["bench", "incline", "--paths"], ["bench", "collapse", "--paths", "--gate", "lab"]):
        result = cli([*args, "-o", tmp_path / "out"])
        assert result.returncode == 2 and "--paths" in result.stderr, result.stderr
        assert not (tmp_path / "out").exists()
