"""The command line: bad case files exit 2 with one clear message and write nothing; run, sweep, schema."""

import json

import h5py
import pytest
import yaml
from conftest import CASES, assert_bad_case


@pytest.mark.parametrize(
    "case, words",
    [
        ({"scene": "incline", "physics": {"sgima": 0.9}}, ["physics.sgima", "unknown key", "sigma, varsigma"]),
        ({"scene": "incline", "physics": {"sigma": -0.5}}, ["physics.sigma", "-0.5", "greater than 0"]),
        ({"scene": "incline", "physics": {"sigma": "fast"}}, ["physics.sigma", "'fast'", "valid number"]),
        ({"scene": "incline", "physics": {"model": "second_order"}}, ["physics.model", "second_order", "first_order"]),
        ({"scene": "incline", "mesh": {"cells": 2}}, ["mesh.cells", "2", "greater than or equal to 4"]),
        ({"scene": "incline", "mesh": {"cells": 10.5}}, ["mesh.cells", "10.5", "integer"]),
        ({"scene": "incline", "physics": {"nu_b": 0.7}}, ["nu_b = 0.7", "nu_inf"]),
        ({"scene": "incline", "figure": {"vary": "sigma", "values": [0.7, 0.8]}}, ["figure.values", "sigma = 0.9"]),
        ({"scene": "avalanche"}, ["scene", "avalanche", "incline"]),
        ({"physics": {}}, ["scene", "required"]),
        ("scene: incline\nphysics: [1, 2\n", ["not valid YAML"]),
    ],
)
def test_bad_case_exits_2_and_writes_nothing(cli, write_case, tmp_path, case, words):
    path = write_case(case)
    assert_bad_case(cli, path, tmp_path / "out", words)
    assert cli(["validate", path]).returncode == 2


@pytest.mark.parametrize(
    "assignment, words",
    [("sgima=1", ["sgima", "no such key"]), ("sigma=-1", ["physics.sigma", "-1"]),
     ("physics.sigma", ["expected KEY=VALUE"])],
)
def test_bad_override_exits_2(cli, tmp_path, assignment, words):
    result = cli(["run", CASES / "incline" / "single_first_order.yaml", "--set", assignment, "-o", tmp_path / "o"])
    assert result.returncode == 2
    for word in words:
        assert word in result.stderr
    assert not (tmp_path / "o").exists()


def test_existing_results_survive_a_bad_case(cli, write_case, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text("{}")
    result = cli(["run", write_case({"scene": "incline", "physics": {"xi": -1}}), "-o", out])
    assert result.returncode == 2
    assert (out / "summary.json").read_text() == "{}"


def test_validate_resolves_bare_and_dotted_overrides(cli):
    result = cli(["validate", CASES / "incline" / "single_first_order.yaml", "--set", "sigma=0.8",
                  "--set", "physics.varsigma=0.9", "--set", "solver.petsc_options.snes_max_it=20"])
    assert result.returncode == 0, result.stderr
    resolved = yaml.safe_load(result.stdout)
    assert resolved["physics"]["sigma"] == 0.8 and resolved["physics"]["varsigma"] == 0.9
    assert resolved["solver"]["petsc_options"]["snes_max_it"] == 20


def test_schema_documents_every_key(cli):
    result = cli(["schema"])
    assert result.returncode == 0
    schema = json.loads(result.stdout)
    incline = schema["oneOf"][0]
    physics = incline["$defs"]["Physics"]["properties"]
    assert physics["sigma"]["symbol"] == "σ = V_s/V0" and physics["theta_deg"]["unit"] == "degree"
    undocumented = [(block, k) for block, d in incline["$defs"].items() for k, v in d["properties"].items()
                    if not v.get("description")]
    assert not undocumented


def test_run_writes_a_complete_folder(cli, tmp_path):
    out = tmp_path / "fig4"
    result = cli(["run", CASES / "incline" / "fig4_first_order.yaml", "-o", out])
    assert result.returncode == 0, result.stderr
    summary = json.loads((out / "summary.json").read_text())
    for key in ("u_plane", "u_surface", "porosity_plane", "porosity_surface", "dissipation_plane",
                "dissipation_surface", "k_surface", "newton_iterations", "dofs"):
        assert isinstance(summary[key], (int, float)), key
    assert summary["provenance"]["dolfinx"] and summary["provenance"]["git_revision"]
    assert summary["case"]["physics"]["model"] == "first_order"
    assert [p["varsigma_prime"] for p in summary["figure"]["points"]] == [0.1, 0.5, 0.9]
    for name in ("profiles.csv", "profiles.png", "fields.xdmf", "fields.h5", "case.yaml", "run.log"):
        assert (out / name).stat().st_size > 0, name
    with h5py.File(out / "fields.h5") as h5:
        steps = list(h5["Function/u"])
        assert len(steps) == 3 and h5["Mesh/mesh/geometry"].shape[0] == 201
    # meshio 5.3 knows XDMF "Polyline" but dolfinx (and ParaView) write "PolyLine": read the XML itself.
    import xml.etree.ElementTree as ET

    grids = ET.parse(out / "fields.xdmf").getroot().find("Domain").findall("Grid")
    series = {g.get("Name"): [float(s.find("Time").get("Value")) for s in g.findall("Grid")]
              for g in grids if g.get("GridType") == "Collection"}
    assert {"u", "porosity", "T", "e", "tke", "dissipation"} <= set(series)
    assert series["u"] == [0.1, 0.5, 0.9]
    assert not (tmp_path / "fig4.partial").exists()


def test_inadmissible_solution_fails_loudly(cli, tmp_path):
    """kappa = 10 breaks admissibility (T and e go negative): exit 3, the reason, no summary."""
    out = tmp_path / "bad"
    result = cli(["run", CASES / "incline" / "single_first_order.yaml", "--set", "kappa=10", "-o", out])
    assert result.returncode == 3
    assert "inadmissible solution: T = -" in result.stderr and "(must be > 0)" in result.stderr
    assert not out.exists()
    assert "inadmissible" in (tmp_path / "bad.partial" / "FAILED.txt").read_text()
    assert not (tmp_path / "bad.partial" / "summary.json").exists()


def test_diverged_solve_reports_reason_and_history(cli, tmp_path):
    out = tmp_path / "div"
    result = cli(["run", CASES / "incline" / "single_first_order.yaml", "--set", "solver.petsc_options.snes_max_it=1",
                  "-o", out])
    assert result.returncode == 3
    assert "SNES reason DIVERGED_MAX_IT" in result.stderr and "residual norms [" in result.stderr
    assert "at model=laminar" in result.stderr
    assert not out.exists()


def test_sweep_writes_points_and_combined_table(cli, tmp_path):
    out = tmp_path / "sweep"
    result = cli(["sweep", CASES / "incline" / "single_first_order.yaml", "--grid", "sigma=0.9,0.8",
                  "--grid", "model=zero_order,first_order", "-o", out])
    assert result.returncode == 0, result.stderr
    lines = (out / "sweep.csv").read_text().splitlines()
    assert len(lines) == 5 and lines[0].startswith("sigma,model,status")
    for point in ("sigma=0.9_model=zero_order", "sigma=0.8_model=first_order"):
        assert (out / point / "summary.json").exists()
    assert (out / "sweep.png").exists() and (out / "summary.json").exists()


def test_python_m_and_console_script_agree(cli):
    """The console script (where installed) and the pyproject entry point are the same program."""
    import importlib
    import shutil
    import subprocess
    import sys
    import tomllib
    from pathlib import Path

    from conftest import ROOT

    entry = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]["fem-granular"]
    module, function = entry.split(":")
    assert getattr(importlib.import_module(module), function) is importlib.import_module("fem_granular.cli").main
    script = Path(sys.executable).parent / "fem-granular"
    exe = str(script) if script.exists() else shutil.which("fem-granular")
    if exe is not None:  # the trixie check runs the package in place, where no script is installed
        a = subprocess.run([exe, "schema"], capture_output=True, text=True)
        assert a.returncode == 0 and a.stdout == cli(["schema"]).stdout


# ---- what a new user meets ------------------------------------------------------------------------

@pytest.mark.parametrize("scene", ["incline", "vibrocell", "collapse"])
def test_schema_lists_a_scenes_keys_readably(cli, scene):
    from fem_granular.case import scene_models
    from fem_granular.case.listing import key_rows

    result = cli(["schema", scene])
    assert result.returncode == 0, result.stderr
    rows = key_rows(scene_models()[scene])
    assert len(rows) > 20 and all(row["key"] in result.stdout for row in rows)
    assert "default" in result.stdout and not result.stdout.lstrip().startswith("{")
    titles = [alt["title"] for alt in json.loads(cli(["schema"]).stdout)["oneOf"]]
    assert titles == ["incline case", "vibrocell case", "collapse case"]


def test_the_manuals_key_tables_are_the_schemas():
    """docs/<scene>.md's key tables are generated (scripts/key_tables.py): they hold every key, as the schema has it."""
    from pathlib import Path

    from fem_granular.case import scene_models
    from fem_granular.case.listing import markdown_table, refresh

    models = scene_models()
    docs = Path(__file__).resolve().parents[1] / "docs"
    for scene, model in models.items():
        text = (docs / f"{scene}.md").read_text()
        assert f"<!-- keys: {scene} " in text and markdown_table(model) in text, scene
        assert refresh(text, models) == text, f"docs/{scene}.md: run python scripts/key_tables.py"


def test_version_names_what_it_runs_on(cli):
    result = cli(["--version"])
    assert result.returncode == 0 and result.stdout.startswith("fem-granular ")
    assert "dolfinx" in result.stdout and "PETSc" in result.stdout and "Python" in result.stdout


def test_a_collapse_run_shows_its_progress_and_ends_with_its_headline(cli, tmp_path):
    result = cli(["run", CASES / "collapse" / "a1.yaml", "--set", "h_over_d=1.75", "--set", "t_end=0.3", "--set",
                  "plots=false", "-o", tmp_path / "r"])
    assert result.returncode == 0, result.stderr
    progress = [line for line in result.stderr.splitlines() if "collapse step" in line]
    assert progress and all("t=" in line and "/0.3" in line and "%" in line for line in progress)
    assert any("left~" in line for line in progress)
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert f"runout {summary['runout']:.4g} r0" in result.stderr and "final height" in result.stderr
    assert "(1 rank)" in result.stderr


def test_the_python_api_keeps_the_case_file_and_its_overrides(tmp_path):
    from fem_granular.run import load, run

    case = load(CASES / "incline" / "single_first_order.yaml", {"sigma": 0.85})
    result = run(case, tmp_path / "r")
    assert result.code == 0
    summary = result.summary
    assert summary["case_file"].endswith("single_first_order.yaml")
    given = yaml.safe_load((CASES / "incline" / "single_first_order.yaml").read_text())
    given["physics"]["sigma"] = 0.85
    assert summary["case_as_given"] == given  # (the file with the override, not the resolved case)
