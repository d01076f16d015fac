"""The explicit finite-volume peer (scenes/vibrocell/fd_peer.py) against the FEM 1D column.

Calibrated column (cases/vibrocell/column_V3_gd.yaml: GD, e = 0.98, N = 40, W = 6.6, H = 40,
V* = 3, J_in x 0.15). The marcher starts from the FEM solution (the steady state does not depend
on the start; marching from the atmosphere takes minutes, see the benchmark) with the capacity
floor (local pseudo-time in the near-vacuum, which leaves the steady state unchanged), so the
test stays fast. Measured (FEM 160 cells as the reference): base temperature error 3.0e-2,
8.5e-3, 2.2e-3 and profile error 9e-2, 2.1e-2, 5.0e-3 at 10, 20, 40 cells, i.e. second order.
"""

import numpy as np
import pytest
from mpi4py import MPI  # noqa: F401  (before dolfinx)

from fem_granular.case import validate_case
from fem_granular.scenes.vibrocell import fd_peer

COLUMN = {"scene": "vibrocell", "title": "calibrated column",
          "physics": {"closure": "garzo_dufty", "restitution": 0.98},
          "cell": {"height": 40.0, "n_grains": 40.0, "width": 6.6},
          "base": {"V_star": 3.0, "input_factor": 0.15}, "mesh": {"cells_y": 160}}


@pytest.fixture(scope="module")
def fem_reference():
    from fem_granular.bench.vibrocell import fem_column

    case = validate_case(COLUMN)
    profile, _, info = fem_column(case)
    return case, profile


@pytest.fixture(scope="module")
def fd_runs(fem_reference):
    from fem_granular.bench.vibrocell import _column_state

    case, ref = fem_reference
    runs = {}
    for ny in (10, 20, 40):
        peer = fd_peer.FDPeer(case, 1, ny, capacity_floor=0.05)
        runs[ny] = peer.march(state=_column_state(ref)(peer), tol=1e-5, t_max=2000.0)
    return runs


def test_column_converges_to_the_fem_column(fem_reference, fd_runs):
    from fem_granular.bench.vibrocell import _evaluation_heights, fd_profile, profile_errors

    _, ref = fem_reference
    heights = _evaluation_heights(ref)
    base, peak, profile = [], [], []
    for ny, res in fd_runs.items():
        assert res.converged, (ny, res.reason)
        base.append(abs(res.Theta_base / ref.Theta_base - 1))
        peak.append(abs(res.phi_peak / ref.phi.max() - 1))
        profile.append(profile_errors(fd_profile(res), ref, heights)["error_Theta_profile"])
    base, profile = np.array(base), np.array(profile)
    # error bounds that shrink with h (first order would do; the scheme is second order)
    h = 40.0 / np.array(list(fd_runs))
    assert np.all(base < 0.03 * h / h[0] + 2e-3), base
    assert np.all(profile < 0.1 * h / h[0] + 2e-3), profile
    assert np.all(np.log2(base[:-1] / base[1:]) > 1.5), base
    assert np.all(np.log2(profile[:-1] / profile[1:]) > 1.5), profile
    assert max(peak[1:]) < 1e-2 and peak[-1] < peak[0], peak


def test_grain_count_exact(fd_runs):
    for res in fd_runs.values():
        assert res.mass_error < 1e-13
        assert abs(res.mass / res.target_mass - 1) < 1e-12
        assert res.theta_floor_hits == 0


def test_march_from_the_atmosphere_keeps_mass_and_settles():
    """Physical time from the isothermal atmosphere: mass exact to round-off, the gas falls and
    cools, the step is set by thermal diffusion in the dilute top (the bound the report names)."""
    case = validate_case(COLUMN)
    peer = fd_peer.FDPeer(case, 1, 20)
    res = peer.march(max_steps=3000, check_every=500)
    assert res.mass_error < 1e-13
    assert np.all(res.phi > 0) and np.all(res.Theta > 0)
    assert res.dt_limit.startswith("thermal diffusion")
    assert res.Theta_base < 33.0  # cooled from the initial 33.76


def test_2d_mirror_symmetry_and_mass():
    """Swapping the wall restitutions mirrors the 2D fields (a short march from the atmosphere)."""
    def march(left, right):
        raw = dict(COLUMN, walls={"e_wall_left": left, "e_wall_right": right})
        peer = fd_peer.FDPeer(validate_case(raw), 6, 12, capacity_floor=0.05)
        return peer.march(max_steps=300, check_every=100)

    a, b = march(0.62, 0.79), march(0.79, 0.62)
    assert np.abs(a.Theta - b.Theta[:, ::-1]).max() < 1e-12 * a.Theta.max()
    assert np.abs(a.phi - b.phi[:, ::-1]).max() < 1e-12 * a.phi.max()
    assert np.abs(a.U + b.U[:, ::-1]).max() < 1e-12 * np.abs(a.U).max()
    assert np.abs(a.U).max() > 1e-6  # the dissipative walls do drive a flow
    assert a.mass_error < 1e-13 and b.mass_error < 1e-13
    assert a.roll["omega_roll"] == pytest.approx(-b.roll["omega_roll"], rel=1e-9, abs=1e-14)
