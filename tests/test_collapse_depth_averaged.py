"""The 1D depth-averaged model (docs/collapse.md §6.1, T6): Ritter's frictionless dam break, conservation, arrest."""

import numpy as np
import pytest

from fem_granular.scenes.collapse.depth_averaged import DepthAveraged, ritter
from fem_granular.scenes.collapse.rheology import parameters

SEED = parameters(mu_s=0.4, mu_2=0.7, I_0=0.3, d_star=0.057, phi=0.6)


def dam_break_error(cells, t=0.5):
    """Planar column [0, 1] x [0, 1], frictionless: before the rarefaction reaches the symmetry plane
    (t < 1), h is Ritter's solution about the dam at x = 1."""
    model = DepthAveraged(1.0, SEED, geometry="planar", width=3.0, cells=cells, friction=False)
    while model.t < t * (1 - 1e-12):
        model.step(t - model.t)
    return np.sum(np.abs(model.h - ritter(model.r - 1.0, t))) * model.dr


def test_frictionless_dam_break_converges_to_ritter():
    errors = np.array([dam_break_error(n) for n in (150, 300, 600)])
    rates = np.log2(errors[:-1] / errors[1:])
    assert errors[-1] < 5e-3 and np.all(rates > 0.6), (errors, rates)


@pytest.mark.parametrize("geometry", ["axisymmetric", "planar"])
def test_volume_is_conserved_and_the_pile_stops(geometry):
    model = DepthAveraged(1.0, SEED, geometry=geometry, resolution=100)
    out = model.run()
    assert abs(out["mass_drift"]) < 1e-12
    assert out["t_stop"] is not None and out["t_stop"] < 8
    assert 0 < out["runout"] < 3 and 0 < out["final_height"] < 1


def test_radial_spreading_is_shorter_than_planar():
    """Volume spreads over 2 pi r: the same column runs out less in the radial model (Lube 2004 vs 2005)."""
    radial = DepthAveraged(1.0, SEED, resolution=100).run()["runout"]
    planar = DepthAveraged(1.0, SEED, geometry="planar", resolution=100).run()["runout"]
    assert radial < planar


def _case(*overrides):
    from conftest import CASES

    from fem_granular.case import load_case

    return load_case(CASES / "collapse" / "a1.yaml", ["model=depth_averaged", *overrides])[0]


def test_the_case_friction_law_reaches_the_model():
    """Barker-Gray's law, named in the case, is the depth-averaged model's basal friction (it was Jop's
    whatever the case said): below I_1N its mu falls under Jop's, so the pile runs further."""
    from fem_granular.scenes.collapse.depth_averaged import from_case
    from fem_granular.scenes.collapse.rheology import jop as jop_law

    jop, bg = from_case(_case(), 100), from_case(_case("physics.law=barker_gray"), 100)
    I = np.array([1e-6, 1e-4, 0.1])
    ph = _case().physics
    assert np.allclose(jop.mu_of_I(I), jop_law.mu(I, ph.mu_s, ph.mu_2, ph.I_0))
    assert np.all(bg.mu_of_I(I[:2]) < jop.mu_of_I(I[:2]) - 0.01)
    assert bg.run(t_end=8.0)["runout"] > jop.run(t_end=8.0)["runout"]


@pytest.mark.parametrize("override, named", [("physics.stop_length=2", "physics.stop_length = 2"),
                                             ("base.condition=coulomb", "base.condition = coulomb")])
def test_physics_the_model_lacks_is_refused_not_ignored(override, named):
    from fem_granular.case import CaseError

    with pytest.raises(CaseError, match=f"model = depth_averaged does not hold {named}"):
        _case(override)


def test_a_pile_at_its_wall_is_refused_and_the_case_box_widened():
    """Grains in the last cells of the box end the run (the runout would be the box's); the case's
    cross-check widens its box until the pile stops short of the wall (lab a = 8 reached it)."""
    from fem_granular.scenes.collapse.depth_averaged import BoxTooSmall
    from fem_granular.scenes.collapse.report import run_depth_averaged

    from fem_granular.errors import FemGranularError

    with pytest.raises(BoxTooSmall, match="far wall") as error:
        DepthAveraged(2.0, parameters(mu_s=0.4, mu_2=0.7, I_0=0.3, d_star=0.05, phi=0.6), width=2.0).run(t_end=8.0)
    assert isinstance(error.value, FemGranularError)  # a failed run (exit 3), not an internal error
    out = run_depth_averaged(_case("physics.aspect_ratio=8"))
    assert out["r"][-1] > 1.0 + 2.5 * 4.53 + 1.0  # widened at least once
    assert np.all(out["h"][-10:] == 0.0) and out["runout"] > 0
