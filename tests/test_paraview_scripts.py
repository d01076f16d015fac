"""The ParaView scripts without ParaView: they compile, and each scene has its view script wired to
fg_views. The real check is scripts/check-paraview (pvpython in a Debian root; docs/paraview_check.md)."""

import ast
import subprocess

import pytest
from conftest import ROOT

from fem_granular.scenes import SCENES

PARAVIEW = ROOT / "paraview"


@pytest.mark.parametrize("path", sorted(PARAVIEW.glob("*.py")), ids=lambda p: p.name)
def test_compiles(path):
    compile(path.read_text(), str(path), "exec")


def test_every_scene_has_a_view():
    """Every registered scene (the registry is the one list of scenes) has its ParaView view."""
    views = ast.parse((PARAVIEW / "fg_views.py").read_text())
    functions = {node.name for node in views.body if isinstance(node, ast.FunctionDef)}
    for scene in SCENES:
        assert f"{scene}_view" in functions
        assert f'fg_views.main("{scene}")' in (PARAVIEW / f"{scene}_view.py").read_text()


def test_check_script_parses():
    result = subprocess.run(["bash", "-n", str(ROOT / "scripts" / "check-paraview")], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
