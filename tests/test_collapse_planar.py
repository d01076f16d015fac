"""The planar cases of Lagree, Staron & Popinet 2011 (spec T5) through the CLI: their deposits against
the contact-dynamics ones. In a file of their own so a parallel test run can give them a worker."""

import json

import numpy as np
import pytest
from conftest import CASES


@pytest.mark.slow
def test_planar_a142_deposit_matches_contact_dynamics(cli, tmp_path):
    """Spec T5: the planar Lagree et al. 2011 case (a = 1.42, its coarsest allowed mesh L0/20) ends
    within 10 % of the contact-dynamics deposit (int |h - h_DCM| / int h_DCM, about 3 min serial).
    Measured: 8.8 % with the added floor (runout 2.72 against the DCM's 3.33 at the same
    threshold), 5.1 % with Lagree's max (3.60); docs/collapse_study.md."""
    out = tmp_path / "a142"
    result = cli(["run", CASES / "collapse" / "lagree2011_a1p42.yaml", "--set", "output.xdmf=false", "-o", out])
    assert result.returncode == 0, result.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["arrested"]
    assert s["deposit_error_dcm"] < 0.10, s["deposit_error_dcm"]
    assert abs(s["final_height"] / s["final_height_dcm"] - 1) < 0.10
    assert 0.7 < s["runout"] / s["runout_dcm"] < 1.3


def test_planar_small_a_rim_matches_contact_dynamics(cli, tmp_path):
    """The planar Lagree a = 0.5 case: its rim rests where the DCM's does (13.8 deg, below arctan 0.32 =
    17.7 deg, so the spec's +- 3 deg about mu_s does not hold for the DCM itself). Measured 14.0 deg; 35 s."""
    out = tmp_path / "l0p5"
    result = cli(["run", CASES / "collapse" / "lagree2011_a0p5.yaml", "--set", "output.xdmf=false", "-o", out])
    assert result.returncode == 0, result.stderr
    s = json.loads((out / "summary.json").read_text())
    dcm_angle = np.degrees(np.arctan(s["rim_slope_dcm"]))
    assert s["arrested"] and abs(s["rim_angle_deg"] - dcm_angle) < 1.5, (s["rim_angle_deg"], dcm_angle)
