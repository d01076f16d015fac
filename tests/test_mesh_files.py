"""Meshes a user brings (mesh.file): a gmsh .msh whose named physical groups mark the scene's boundaries.
A bundled case run on the mesh its own generator wrote gives the built-in result (the collapse: bit for
bit; the vibrocell cell, numbered otherwise by dolfinx: to round-off), and a file that lacks a group,
names one the scene does not know or does not span the case's box is refused before anything runs."""

import json
from pathlib import Path

import pytest
from conftest import CASES

from fem_granular.case import load_case
from fem_granular.mesh_files import read_file, write

COLLAPSE = CASES / "collapse" / "a1.yaml"
COARSE = ["h_over_d=1.75", "t_end=0.2", "plots=false"]
WALLS = CASES / "vibrocell" / "walls_V3_gd.yaml"
SMALL_CELL = ["cells_x=6", "cells_y=24", "steady.tol=1e-6", "plots=false", "xdmf=false"]  # (4 s a run)
TIMINGS = ("wall_s", "setup_s", "solve_s", "solve_wall_s")


def _sets(values):
    return [part for value in values for part in ("--set", value)]


def _floats(summary):
    return {k: v for k, v in summary.items() if isinstance(v, float) and not k.endswith(TIMINGS)}


def test_the_collapse_on_its_own_written_mesh_is_the_built_in_run(tmp_path, cli):
    from fem_granular.scenes.collapse.mesh import BOUNDARIES, write_case_mesh

    case, _ = load_case(COLLAPSE, COARSE)
    path = tmp_path / "a1.msh"
    cells = write_case_mesh(case, path)
    groups, _, counted = read_file(path)
    assert counted == cells and set(BOUNDARIES) <= set(groups)
    built, read = tmp_path / "built", tmp_path / "read"
    assert cli(["run", COLLAPSE, *_sets(COARSE), "-o", built]).returncode == 0
    result = cli(["run", COLLAPSE, *_sets(COARSE), "--set", f"mesh.file={path}", "-o", read])
    assert result.returncode == 0, result.stderr
    assert (built / "diagnostics.csv").read_text() == (read / "diagnostics.csv").read_text()
    a, b = (json.loads((folder / "summary.json").read_text()) for folder in (built, read))
    assert _floats(a) == _floats(b)


def test_the_vibrocell_cell_on_its_own_written_mesh_is_the_built_in_solve(tmp_path, cli):
    from fem_granular.scenes.vibrocell.problem import write_case_mesh

    case, _ = load_case(WALLS, SMALL_CELL)
    path = tmp_path / "cell.msh"
    assert write_case_mesh(case, path) == 6 * 24
    built, read = tmp_path / "built", tmp_path / "read"
    assert cli(["run", WALLS, *_sets(SMALL_CELL), "-o", built]).returncode == 0
    result = cli(["run", WALLS, *_sets(SMALL_CELL), "--set", f"mesh.file={path}", "-o", read])
    assert result.returncode == 0, result.stderr
    a, b = (json.loads((folder / "summary.json").read_text()) for folder in (built, read))
    for key in ("omega_roll", "phi_peak", "bed_height", "Theta_base", "kinetic_energy", "wall_loss_left",
                "collisional_dissipation", "base_input"):
        assert b[key] == pytest.approx(a[key], rel=1e-10), key


def _box(gmsh, width, height, names):
    """A triangulated box with the 1D groups ``names`` on its bottom, left, right and top sides."""
    occ = gmsh.model.occ
    occ.addRectangle(0.0, 0.0, 0.0, width, height)
    occ.synchronize()
    for dim, curve in gmsh.model.getEntities(1):
        x, y, _ = occ.getCenterOfMass(dim, curve)
        side = "bottom" if abs(y) < 1e-9 else "left" if abs(x) < 1e-9 else "right" if abs(x - width) < 1e-9 else "top"
        if names.get(side):
            gmsh.model.addPhysicalGroup(1, [curve], -1, name=names[side])
    gmsh.model.addPhysicalGroup(2, [gmsh.model.getEntities(2)[0][1]], -1, name="domain")
    gmsh.option.setNumber("Mesh.MeshSizeMax", 0.5)
    gmsh.model.mesh.generate(2)


@pytest.mark.parametrize("names, box, words", [
    ({"bottom": "Bottom", "left": "axis", "right": "wall", "top": "top"}, None,
     ["no 1D physical group named 'bed'", "'Bottom' the collapse does not know"]),
    ({"bottom": "bed", "left": "axis", "right": "wall"}, None, ["no 1D physical group named 'top'"]),
    ({"bottom": "bed", "left": "axis", "right": "wall", "top": "top"}, (2.0, 1.0), ["the case's box is"]),
])
def test_a_mesh_file_that_does_not_fit_is_refused_naming_each_problem(tmp_path, cli, names, box, words):
    case, _ = load_case(COLLAPSE, COARSE)
    width, height, _ = case.box()
    path = tmp_path / "mine.msh"
    write(path, lambda gmsh: _box(gmsh, *(box or (width, height)), names))
    result = cli(["run", COLLAPSE, *_sets(COARSE), "--set", f"mesh.file={path}", "-o", tmp_path / "out"])
    assert result.returncode == 2, result.stderr
    line = result.stderr.strip().splitlines()[-1]
    assert line.startswith("fem-granular: error:") and all(word in line for word in words), line
    assert not (tmp_path / "out").exists() and not (tmp_path / "out.partial").exists()


@pytest.mark.parametrize("content, words", [(None, "no such file"), (b"not a mesh\n", "gmsh cannot read it")])
def test_a_missing_or_unreadable_mesh_file_is_refused(tmp_path, cli, content, words):
    path = tmp_path / "mine.msh"
    if content is not None:
        path.write_bytes(content)
    result = cli(["validate", COLLAPSE, "--set", f"mesh.file={path}"])
    assert result.returncode == 2 and words in result.stderr, result.stderr


def test_a_1d_column_takes_no_mesh_file(cli):
    result = cli(["validate", CASES / "vibrocell" / "column_V3_gd.yaml", "--set", "mesh.file=cell.msh"])
    assert result.returncode == 2 and "1D column" in result.stderr, result.stderr


def test_the_generators_write_named_groups(tmp_path):
    import subprocess
    import sys

    from conftest import ROOT

    for script, case, names in (("collapse_domain.py", COLLAPSE, {"axis", "bed", "wall", "top"}),
                                ("vibrocell_domain.py", WALLS, {"base", "left", "right", "top"})):
        out = tmp_path / f"{script}.msh"
        done = subprocess.run([sys.executable, str(ROOT / "meshes" / script), str(case), str(out)], cwd=ROOT,
                              capture_output=True, text=True, timeout=300,
                              env={**__import__("os").environ, "PYTHONPATH": str(ROOT)})
        assert done.returncode == 0, done.stderr
        groups, _, cells = read_file(out)
        assert names <= {name for name, (dim, _) in groups.items() if dim == 1} and cells > 0
    assert Path(out).stat().st_size > 0
