"""The h_stop closure (physics.stop_length) wired into a collapse: mu_s becomes a cell field of the
local grain thickness, mu_s inside a deep column and mu_2 where there are no grains."""


import numpy as np
import pytest
from conftest import CASES, run_summary

from fem_granular.case.loader import load_case
from fem_granular.scenes.collapse.problem import CollapseProblem
from fem_granular.scenes.collapse.rheology import stop_friction


def test_static_friction_follows_the_seeded_column():
    case = load_case(CASES / "collapse" / "a1.yaml", ["h_over_d=1.75", "physics.stop_length=1.46"])[0]
    pb = CollapseProblem(case)
    pb.initial_state()
    ph = case.physics
    L = 1.46 * ph.d_star
    r = pb.mu_static_r
    values = pb.mu_static.x.array
    assert pb.p.mu_s is pb.mu_static  # what the forms read
    inside, outside = r < 0.9, r > 1.1
    # the column is a = 1 thick: mu_stop(1) = 0.4 + 0.3 / (1 + 1/L) = 0.423 for the seed's grains
    assert np.allclose(values[inside], stop_friction(1.0, ph.mu_s, ph.mu_2, L), atol=2e-3)
    assert np.allclose(values[outside], ph.mu_2)
    # a layer half as thick (the markers carry half the volume) holds more friction
    pb.interface.volume *= 0.5
    pb.update_static_friction()
    assert pb.mu_static.x.array[inside].mean() == pytest.approx(stop_friction(0.5, ph.mu_s, ph.mu_2, L), abs=2e-3)


def test_the_local_law_has_no_thickness_field():
    case = load_case(CASES / "collapse" / "a1.yaml", ["h_over_d=1.75"])[0]
    pb = CollapseProblem(case)
    assert pb.mu_static is None and float(pb.p.mu_s.value) == case.physics.mu_s


@pytest.mark.slow
def test_h_stop_arrests_the_planar_film_of_the_bagnold_floor(cli, tmp_path):
    """The planar Lagree a = 0.5 case with the Bagnold floor alone runs its film to the far wall (front
    2.12 L0 at t = 3.4, the DCM's at 1.95); with h_stop it arrests near the DCM deposit. Measured: t_stop 5.5,
    runout 1.056 against 0.952, deposit error 5.0 %, in a box 2.5 x Lube's; about 40 s."""
    out = tmp_path / "l0p5"
    s = run_summary(cli, [CASES / "collapse" / "lagree2011_a0p5.yaml", "--set", "regularisation.floor=bagnold",
                          "--set", "physics.stop_length=1.46", "--set", "mesh.width_factor=2.5",
                          "--set", "output.xdmf=false"], out)
    assert s["arrested"] and s["deposit_error_dcm"] < 0.10, s["deposit_error_dcm"]
    assert 0.9 < s["runout"] / s["runout_dcm"] < 1.2, (s["runout"], s["runout_dcm"])
