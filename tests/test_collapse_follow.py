"""A mesh that follows the grains (mesh.follow_grains): the zone holds the grains with its margin and
reaches ahead of the front, the meshes are fine only there, the grains' volume crosses every new mesh to
round-off, the run stays with the fixed mesh's, one XDMF file per mesh, and a restart equals the run."""

import json
import shutil

import numpy as np
import pytest
from conftest import CASES, csv_columns, h5_datasets
from dolfinx import mesh as dmesh
from mpi4py import MPI

from fem_granular.scenes.collapse.follow import CLEARANCE, SHRINK, GrainZone, column_points
from fem_granular.scenes.collapse.mesh import collapse_mesh

SIZES = {"width": 4.0, "height": 2.5, "h_fine": 0.05, "h_coarse": 0.15, "h_column": 0.15, "column_height": 2.0,
         "band": 1.1, "h_far": 0.4, "far_distance": 1.0}
MARGIN = 4 * SIZES["h_fine"]


def _deposit(runout=2.5, height=0.6, h=0.05):
    """Points filling a deposit z < height (1 - r/runout) over r < runout."""
    R, Z = np.meshgrid(np.arange(0.0, runout, h / 2), np.arange(0.0, height, h / 2))
    keep = Z.ravel() < height * (1 - R.ravel() / runout)
    return np.column_stack([R.ravel()[keep], Z.ravel()[keep]])


def test_the_zone_holds_the_grains_with_its_margin_and_reaches_ahead():
    x = _deposit()
    zone = GrainZone.around(x, SIZES, SIZES["width"], SIZES["height"], MARGIN, ahead=0.5)
    assert zone.holds(x, MARGIN - 1e-9)
    assert not zone.holds(x + [0.0, MARGIN + 2 * SIZES["h_fine"]], CLEARANCE * SIZES["h_fine"])
    assert not zone.holds(x + [MARGIN + 0.5 + 3 * zone.bin, 0.0], 0.0)  # past the look-ahead
    assert zone.edges[np.flatnonzero(np.isfinite(zone.top)).max() + 1] >= x[:, 0].max() + MARGIN + 0.5
    # every grain sits in a box of the fine size (below the bed band)
    boxes = zone.boxes()
    inside = np.zeros(len(x), dtype=bool)
    for x0, x1, y0, y1, size, _, _ in boxes:
        if size == SIZES["h_fine"]:
            inside |= (x[:, 0] >= x0) & (x[:, 0] <= x1) & (x[:, 1] >= y0) & (x[:, 1] <= y1)
    assert inside.all()
    # the fixed mesh is fine over the whole band: the deposit's zone needs under half of it
    assert zone.fine_area() < 0.5 * SIZES["width"] * SIZES["band"] / SIZES["h_fine"] ** 2
    # a column that has fallen to a lower deposit of the same reach needs a fifth fewer: a new mesh is due
    lower = GrainZone.around(_deposit(height=0.3), SIZES, SIZES["width"], SIZES["height"], MARGIN, ahead=0.5)
    assert lower.fine_area() < SHRINK * zone.fine_area()
    assert GrainZone.around(column_points(2.0, SIZES["h_fine"]), SIZES, SIZES["width"], SIZES["height"],
                            MARGIN).holds(column_points(2.0, SIZES["h_fine"]), CLEARANCE * SIZES["h_fine"])
    again = GrainZone(zone.top, SIZES, SIZES["width"])  # (a restart's zone, from its stored tops)
    assert again.boxes() == boxes


def _edges_and_midpoints(msh):
    tdim = msh.topology.dim
    cells = np.arange(msh.topology.index_map(tdim).size_local, dtype=np.int32)
    pts = msh.geometry.x[dmesh.entities_to_geometry(msh, tdim, cells, False)][:, :, :2]
    return np.linalg.norm(pts - np.roll(pts, 1, axis=1), axis=2).mean(axis=1), pts.mean(axis=1)


def test_the_mesh_of_a_zone_is_fine_only_there():
    x = _deposit()
    zone = GrainZone.around(x, SIZES, SIZES["width"], SIZES["height"], MARGIN)
    msh, _ = collapse_mesh(**SIZES, boxes=zone.boxes())
    edges, mid = _edges_and_midpoints(msh)
    comm = MPI.COMM_WORLD
    in_grains = mid[:, 1] < 0.6 * (1 - mid[:, 0] / 2.5) - 0.05
    above = (mid[:, 1] > 1.2) & (mid[:, 0] > 1.5)
    fine = np.concatenate(comm.allgather(edges[in_grains]))
    far = np.concatenate(comm.allgather(edges[above]))
    assert np.median(fine) == pytest.approx(SIZES["h_fine"], rel=0.15)
    assert np.median(far) > 3 * SIZES["h_fine"]
    static, _ = collapse_mesh(**SIZES)
    cells = comm.allreduce(msh.topology.index_map(2).size_local)
    assert cells < 0.7 * comm.allreduce(static.topology.index_map(2).size_local)


A1 = CASES / "collapse" / "a1.yaml"
# a = 2 on the coarse mesh to t = 1.2: a tight margin and a check every 4 steps make new meshes come early
# and often (near steps 20 and 64)
FOLLOW = ["--set", "aspect_ratio=2", "--set", "h_over_d=1.75", "--set", "t_end=1.2", "--set", "fields_every=0.25",
          "--set", "every_steps=5",
          "--set", "plots=false", "--set", "time.control=error", "--set", "mesh.follow_grains=true",
          "--set", "mesh.follow_margin=2", "--set", "mesh.follow_every=4"]
STOP_AT = 40


@pytest.fixture(scope="module")
def followed(tmp_path_factory, cli):
    """A run that follows the grains, the same on the fixed mesh, and the first stopped and restarted, in
    serial and on 2 ranks."""
    root = tmp_path_factory.mktemp("follow")
    for name, extra in (("full", []), ("fixed", ["--set", "mesh.follow_grains=false"]),
                        ("cut", ["--set", f"stop_after_steps={STOP_AT}"])):
        result = cli(["run", A1, *FOLLOW, *extra, "-o", root / name])
        assert result.returncode == (4 if name == "cut" else 0), result.stderr
    shutil.copytree(root / "cut.partial", root / "serial_checkpoint.partial")
    result = cli(["run", A1, *FOLLOW, "--restart", root / "cut.partial"])
    assert result.returncode == 0, result.stderr
    result = cli(["run", A1, *FOLLOW, "--restart", root / "serial_checkpoint.partial", "-o", root / "two_ranks"],
                 ranks=2)
    assert result.returncode == 0, result.stderr
    return root


def test_the_grains_cross_every_new_mesh_and_each_mesh_has_its_file(followed):
    summary = json.loads((followed / "full" / "summary.json").read_text())
    meshes = csv_columns(followed / "full" / "meshes.csv")
    assert summary["follow_grains"] and summary["meshes"] == len(meshes["step"]) >= 3
    assert 0 < meshes["step"][1] < STOP_AT < meshes["step"][-1]  # the restart resumes on a re-made mesh
    assert np.abs(csv_columns(followed / "full" / "diagnostics.csv")["mass_drift"]).max() < 1e-12
    later = [f"fields_mesh{i:03d}.xdmf" for i in range(1, len(meshes["step"]))]
    assert summary["field_files"] == ["fields.xdmf", *later]
    for name, cells in zip(summary["field_files"], meshes["cells"]):
        data = h5_datasets((followed / "full" / name).with_suffix(".h5"))
        assert data["Mesh/mesh/topology"].shape[0] == cells
        assert any(k.startswith("Function/psi/") for k in data)
    fixed = json.loads((followed / "fixed" / "summary.json").read_text())
    assert summary["dofs_mean"] < 0.95 * fixed["dofs"]
    # the same flow: the fronts and height of the fixed mesh, to a few per cent at this coarse h
    for key, rel in (("runout", 0.02), ("runout_volume_99", 0.02), ("final_height", 0.005), ("Ek_final", 0.03)):
        assert summary[key] == pytest.approx(fixed[key], rel=rel), key


def test_a_restart_on_a_re_made_mesh_equals_the_run(followed):
    full, restarted = followed / "full", followed / "cut"
    a, b = (json.loads((folder / "summary.json").read_text()) for folder in (full, restarted))
    assert b["restart"]["step"] == STOP_AT
    for key in ("runout", "final_height", "runout_volume_99", "Ek_final", "energy_residual", "dofs_mean"):
        assert b[key] == pytest.approx(a[key], rel=1e-12), key
    assert a["steps"] == b["steps"] and a["meshes"] == b["meshes"] and a["field_files"] == b["field_files"]
    ma, mb = csv_columns(full / "meshes.csv"), csv_columns(restarted / "meshes.csv")
    for key in ("step", "t", "cells", "dofs"):
        assert np.array_equal(ma[key], mb[key]), key
    da, db = csv_columns(full / "diagnostics.csv"), csv_columns(restarted / "diagnostics.csv")
    for key in da:
        assert np.allclose(db[key], da[key], rtol=1e-12, atol=1e-15), key
    for name in a["field_files"]:
        fa, fb = h5_datasets((full / name).with_suffix(".h5")), h5_datasets((restarted / name).with_suffix(".h5"))
        assert sorted(fa) == sorted(fb), name
        for key in fa:
            assert np.allclose(fb[key], fa[key], rtol=1e-12, atol=1e-14), (name, key)


def test_two_ranks_restarted_from_a_serial_checkpoint_make_the_same_meshes_and_flow(followed):
    """The meshes are made on rank 0 and distributed: the same cells on 2 ranks, the same steps, the flow to
    solver tolerance (a plain 2-rank run differs from the serial one by 1e-11 here)."""
    a = json.loads((followed / "full" / "summary.json").read_text())
    b = json.loads((followed / "two_ranks" / "summary.json").read_text())
    assert b["provenance"]["mpi_ranks"] == 2 and b["steps"] == a["steps"] and b["meshes"] == a["meshes"]
    assert np.array_equal(csv_columns(followed / "two_ranks" / "meshes.csv")["cells"],
                          csv_columns(followed / "full" / "meshes.csv")["cells"])
    for key in ("runout", "final_height", "runout_volume_99", "Ek_final"):
        assert b[key] == pytest.approx(a[key], rel=1e-6), key


@pytest.mark.parametrize("setting, named", [("interface.method=levelset", "interface.method = levelset"),
                                             ("mesh.file=anything.msh", "mesh.file = anything.msh")])
def test_following_the_grains_needs_the_markers_and_the_built_in_mesh(tmp_path, cli, setting, named):
    result = cli(["run", A1, "--set", "mesh.follow_grains=true", "--set", setting, "-o", tmp_path / "out"])
    assert result.returncode == 2
    assert "mesh.follow_grains" in result.stderr and named in result.stderr
    assert not list(tmp_path.iterdir())

