"""T5's reference (docs/collapse.md §6.6): Lagree et al. 2011's contact-dynamics deposits, and how a run is compared."""

import numpy as np
import pytest

from fem_granular.scenes.collapse.dcm import compare, dcm_deposit, dcm_surface
from fem_granular.scenes.collapse.deposit import front_radius


@pytest.mark.parametrize("a", [0.5, 1.42, 6.26])
def test_the_stored_deposits_hold_their_columns(a):
    """Each folded deposit carries its column's area a L0 (per side) to 6 %: the DCM surfaces are rough at
    the grain scale (the initial columns' own profiles integrate to 0.95-0.97 of a L0)."""
    deposit = dcm_deposit(a, "planar")
    x = np.linspace(0.0, deposit["x"][-1], 4000)
    area = np.trapezoid(dcm_surface(deposit, x), x)
    assert area == pytest.approx(deposit["aspect_ratio_measured"], rel=0.06)
    assert deposit["aspect_ratio_measured"] == pytest.approx(a, rel=0.05)


def test_runouts_grow_with_a_and_only_planar_cases_match():
    runouts = [compare([0.0, 1.0], [0.0, 0.0], dcm_deposit(a, "planar"), 0.02)[0]["runout_dcm"]
               for a in (0.5, 1.42, 6.26)]
    assert 0.5 < runouts[0] < runouts[1] < runouts[2]
    assert dcm_deposit(1.42, "axisymmetric") is None and dcm_deposit(1.0, "planar") is None


def test_a_run_equal_to_the_deposit_has_no_error_and_a_stretched_one_has():
    deposit = dcm_deposit(1.42, "planar")
    x = np.linspace(0.0, deposit["x"][-1], 4000)
    same, _ = compare(x, dcm_surface(deposit, x), deposit, 0.02)
    assert same["deposit_error_dcm"] < 1e-3
    assert front_radius(x, dcm_surface(deposit, x), 0.02) - 1.0 == pytest.approx(same["runout_dcm"], rel=1e-3)
    stretched, _ = compare(1.2 * x, dcm_surface(deposit, x) / 1.2, deposit, 0.02)  # the same area, 20 % longer
    assert 0.1 < stretched["deposit_error_dcm"] < 0.5
