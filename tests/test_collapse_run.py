"""Collapse runs through the CLI: a coarse a = 1 collapse to arrest inside the runout gate, what a run
writes, two ranks equal to one, and the failure modes that must stop with a diagnosis (docs/collapse.md §4.5)."""

import csv

import h5py
import numpy as np
import pytest
from conftest import CASES, run_summary

A1 = CASES / "collapse" / "a1.yaml"
COARSE = ["--set", "h_over_d=1.75"]  # h = r0/10 with the seed's d/r0 = 0.057: the coarsest mesh allowed
SUMMARY_KEYS = ("runout", "final_height", "t_stop", "mass_drift", "steps", "newton_iterations", "dofs", "wall_s")


def _rows(path):
    with open(path) as handle:
        return list(csv.DictReader(handle))


@pytest.fixture(scope="module")
def coarse_a1(cli, tmp_path_factory):
    """One coarse a = 1 run to arrest, shared by the checks below (about 40 s serial)."""
    out = tmp_path_factory.mktemp("collapse") / "a1"
    return out, run_summary(cli, [A1, *COARSE], out)


def test_coarse_a1_runout_is_inside_the_gate(coarse_a1):
    """The first gate's band: within [0.6, 1.6] of Lube et al. 2004 (1.24 a at a = 1); volume drift < 0.5 %."""
    _, s = coarse_a1
    assert s["arrested"] and 0 < s["t_stop"] < 2 * (3 + 1)
    assert 0.6 * 1.24 <= s["runout"] <= 1.6 * 1.24, s["runout"]
    assert s["mass_drift"] < 1e-10  # markers carry the volume: drift is round-off (bound 0.5 %)
    assert 0.3 < s["final_height"] < 1.0
    # the front definition is not reading stray material: little volume beyond it, thresholds agree
    assert s["fog_fraction"] < 0.05
    assert abs(s["runout_half_d"] - s["runout"]) < 0.15 and abs(s["runout_two_d"] - s["runout"]) < 0.2
    # the fixed threshold 0.01 r0 is below d/2 here (d = 0.057 r0): the walk goes at least as far
    assert s["runout_r0_100"] >= s["runout_half_d"] >= s["runout"]
    assert abs(s["runout_volume_99"] - s["runout"]) < 0.3


def test_low_column_has_no_free_fall(coarse_a1):
    """Seed Fig. 3 inset: at a = 1 there is no free-fall regime. The top sinks while the base spreads, at
    under 0.9 of g t^2/2 from its first grain of drop on (measured: at most 0.44)."""
    _, s = coarse_a1
    assert s["free_fall_drop"] == 0.0
    assert s["t_Ek_z_max"] < s["t_Ek_r_max"]


def test_lagged_linearisation_is_one_linear_solve_per_step_near_newtons_deposit(coarse_a1, cli, tmp_path):
    """time.linearisation lagged (viscosity, convection at the extrapolated state u*): one LU solve per step.
    It is a different time discretisation, not a converged one: measured here runout +2.7 %, h_inf -2.1 %
    against Newton (at the lab scale h_inf -4 % at a = 1, -11 % at a = 5, still -2.8 % at dt = 0.005)."""
    _, newton = coarse_a1
    s = run_summary(cli, [A1, *COARSE, "--set", "time.linearisation=lagged", "--set", "output.xdmf=false"],
                    tmp_path / "lagged")
    assert s["arrested"] and s["newton_iterations"] == s["steps"] and s["rejected_steps"] == 0
    assert s["mass_drift"] < 1e-10
    assert s["runout"] == pytest.approx(newton["runout"], rel=0.05)
    assert s["final_height"] == pytest.approx(newton["final_height"], rel=0.05)
    assert s["runout"] != pytest.approx(newton["runout"], rel=1e-6)  # the scheme did change


@pytest.mark.slow
def test_tall_column_falls_then_spreads(cli, tmp_path):
    """Seed Figs. 2-3 at a = 5 (coarse, to t = 3.2 sqrt(r0/g), past the peak of E_k^r): (i) the top falls
    freely over more than 2 r0 while E_k^z grows, (ii) E_k^z peaks first and turns into E_k^r, (iii) the
    radial energy then dominates and decays. Measured: free fall over 3.6 r0 to t = 2.84, E_k^z peaks
    at 0.31 E_p(0) (t = 1.96), E_k^r at 0.146 (t = 2.86)."""
    out = tmp_path / "a5"
    s = run_summary(cli, [CASES / "collapse" / "a5.yaml", *COARSE, "--set", "output.xdmf=false",
                          "--set", "t_end=3.2"], out)
    assert s["free_fall_drop"] > 2.0
    assert s["t_Ek_z_max"] < s["t_free_fall"] and s["t_Ek_z_max"] < s["t_Ek_r_max"]
    assert s["Ek_z_max"] > s["Ek_r_max"] > 0.05
    last = _rows(out / "diagnostics.csv")[-1]
    assert float(last["Ek_z"]) < float(last["Ek_r"]) < 0.95 * s["Ek_r_max"]


def test_coarse_a1_writes_its_outputs(coarse_a1):
    out, s = coarse_a1
    for key in SUMMARY_KEYS:
        assert s[key] is not None, key
    # the column's volume over the deposit's footprint, and what Lube's 1.24 a implies at a = 1
    assert s["mean_thickness"] == pytest.approx(1.0 / (1.0 + s["runout"]) ** 2, rel=1e-12)
    assert s["mean_thickness_lube"] == pytest.approx(1.0 / 2.24 ** 2, rel=1e-12)
    rows = _rows(out / "diagnostics.csv")
    assert len(rows) == s["steps"] + 1  # one row per step, plus the initial state
    for column in ("volume", "mass_drift", "Ek_r", "Ek_z", "front", "height", "static_fraction"):
        assert column in rows[0]
    energy = np.array([[float(r["Ek_r"]), float(r["Ek_z"]), float(r["Ek_core"])] for r in rows])
    assert energy[0].max() == 0 and np.all(energy[:, :2].max(axis=0) > 1e-2)  # from rest, both components move
    assert energy[-1, 2] < 1e-4  # and the grains have stopped (the arrest criterion)
    with h5py.File(out / "fields.h5") as h5:
        for name in ("velocity", "pressure", "psi", "I", "mu_I"):
            assert len(h5["Function"][name]) >= 3, name
    for png in ("deposit.png", "energy.png", "runout_law.png"):
        assert (out / png).stat().st_size > 1000


@pytest.mark.slow
def test_planar_a142_deposit_matches_contact_dynamics(cli, tmp_path):
    """T5 (docs/collapse.md §6.6): the planar Lagree et al. 2011 case (a = 1.42, its coarsest allowed mesh L0/20) ends
    within 10 % of the contact-dynamics deposit (int |h - h_DCM| / int h_DCM, about 3 min serial).
    Measured: 8.8 % with the added floor (runout 2.72 against the DCM's 3.33 at the same
    threshold), 5.1 % with Lagree's max (3.60); docs/collapse_study.md."""
    out = tmp_path / "a142"
    s = run_summary(cli, [CASES / "collapse" / "lagree2011_a1p42.yaml", "--set", "output.xdmf=false"], out)
    assert s["arrested"]
    assert s["deposit_error_dcm"] < 0.10, s["deposit_error_dcm"]
    assert abs(s["final_height"] / s["final_height_dcm"] - 1) < 0.10
    assert 0.7 < s["runout"] / s["runout_dcm"] < 1.3


def test_small_a_deposit_is_a_truncated_cone_at_the_repose_slope(cli, tmp_path):
    """Small-a deposit (docs/collapse.md §3.12, Lajeunesse 2004): at a = 0.5 the top is (nearly) not reached and the
    sheared rim rests at arctan mu_s +- 3 deg. Measured: h_inf/h0 0.956, rim 20.9 deg against 21.8 at
    h = r0/10 (0.964, 20.6 deg at h = d); about 12 s."""
    out = tmp_path / "a0p5"
    s = run_summary(cli, [CASES / "collapse" / "a0p5.yaml", *COARSE, "--set", "output.xdmf=false"], out)
    assert s["arrested"] and s["final_height"] / s["aspect_ratio"] > 0.9
    assert abs(s["rim_angle_deg"] - s["repose_angle_deg"]) < 3.0, (s["rim_angle_deg"], s["repose_angle_deg"])


@pytest.mark.slow
def test_planar_small_a_rim_matches_contact_dynamics(cli, tmp_path):
    """The planar Lagree a = 0.5 case: its rim rests where the DCM's does (13.8 deg, below arctan 0.32 =
    17.7 deg, so the +- 3 deg about mu_s of docs/collapse.md §3.12 does not hold for the DCM itself).
    Measured 14.0 deg; 35 s."""
    out = tmp_path / "l0p5"
    s = run_summary(cli, [CASES / "collapse" / "lagree2011_a0p5.yaml", "--set", "output.xdmf=false"], out)
    dcm_angle = np.degrees(np.arctan(s["rim_slope_dcm"]))
    assert s["arrested"] and abs(s["rim_angle_deg"] - dcm_angle) < 1.5, (s["rim_angle_deg"], dcm_angle)


def test_two_ranks_equal_serial(cli, tmp_path):
    outputs = {ranks: tmp_path / f"n{ranks}" for ranks in (1, 2)}
    s1, s2 = (run_summary(cli, [A1, *COARSE, "--set", "t_end=0.3"], outputs[r], ranks=r) for r in (1, 2))
    assert s2["provenance"]["mpi_ranks"] == 2 and s1["dofs"] == s2["dofs"] and s1["steps"] == s2["steps"]
    r1, r2 = _rows(outputs[1] / "diagnostics.csv"), _rows(outputs[2] / "diagnostics.csv")
    for column in ("volume", "Ek_r", "Ek_z", "front", "height", "u_max"):
        a = np.array([float(r[column]) for r in r1])
        b = np.array([float(r[column]) for r in r2])
        assert np.allclose(a, b, rtol=1e-6, atol=1e-9), column


def test_regularisation_too_small_stops_with_a_diagnosis(cli, tmp_path):
    """delta -> 0 with no cap: Newton cannot converge in the static zone; exit 3 naming the cause, no folder."""
    out = tmp_path / "out"
    result = cli(["run", A1, *COARSE, "--set", "t_end=0.3", "--set", "delta=1e-12", "--set", "eta_max=1e15",
                  "--set", "dt_min=1e-4", "-o", out])
    assert result.returncode == 3, result.stderr
    failed = (tmp_path / "out.partial" / "FAILED.txt").read_text()
    assert "time step collapsed" in failed and "DIVERGED" in failed and "raise regularisation.delta" in failed
    assert not out.exists()


def test_time_step_too_large_stops_with_a_diagnosis(cli, tmp_path):
    out = tmp_path / "out"
    result = cli(["run", A1, *COARSE, "--set", "t_end=2", "--set", "dt=0.5", "--set", "dt_max=0.5",
                  "--set", "cfl=0", "--set", "adaptive=false", "-o", out])
    assert result.returncode == 3, result.stderr
    failed = (tmp_path / "out.partial" / "FAILED.txt").read_text()
    assert "time.cfl_limit" in failed and "too large" in failed
    assert not out.exists()


def test_grains_in_the_coarse_far_light_phase_stop_the_run(cli, tmp_path):
    """A mesh whose far light phase (mesh.far_factor) starts just above a thin band: the spreading
    grains reach its cells (0.2 % of the volume by t = 2.5), beyond diagnostics.far_bound = 1e-3."""
    out = tmp_path / "out"
    far = ["--set", "band=0.1", "--set", "coarse_factor=1", "--set", "far_factor=8", "--set", "far_distance=0.2"]
    result = cli(["run", A1, *COARSE, *far, "--set", "t_end=2.5", "--set", "far_bound=1e-3", "-o", out])
    assert result.returncode == 3, result.stderr
    failed = (tmp_path / "out.partial" / "FAILED.txt").read_text()
    assert "coarse far light phase" in failed and "diagnostics.far_bound" in failed
    assert not out.exists()


def test_depth_averaged_case_runs_in_seconds(cli, tmp_path):
    out = tmp_path / "da"
    s = run_summary(cli, [A1, "--set", "model=depth_averaged"], out)
    assert s["model"] == "depth_averaged" and s["arrested"] and s["mass_drift"] < 1e-12
    assert 0.6 * 1.24 <= s["runout"] <= 1.6 * 1.24


def test_levelset_option_conserves_the_granular_volume(cli, tmp_path):
    """The conservative level set: int psi r dx is exact up to round-off (stated bound 1e-10; the case
    fails beyond diagnostics.mass_bound = 0.5 %), also through re-sharpening."""
    out = tmp_path / "ls"
    s = run_summary(cli, [A1, *COARSE, "--set", "method=levelset", "--set", "t_end=0.5"], out)
    assert s["interface"] == "levelset" and s["mass_drift"] < 1e-10
    rows = _rows(out / "diagnostics.csv")
    assert float(rows[-1]["front"]) > float(rows[0]["front"]) + 0.02  # the front has moved out
