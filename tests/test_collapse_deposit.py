"""The deposit's shape measures (collapse/deposit.py), on profiles whose answer is known."""

import numpy as np
import pytest

from fem_granular.scenes.collapse.deposit import front_radius, mean_thickness, rim_slope


def truncated_cone(r, top, r_top, slope):
    return np.clip(top - slope * np.maximum(r - r_top, 0.0), 0.0, None)


def test_rim_slope_of_a_truncated_cone_is_its_flank():
    r = np.linspace(0.0, 3.0, 301)
    h = truncated_cone(r, 0.5, 1.0, 0.4)
    np.testing.assert_allclose(rim_slope(r, h), 0.4, rtol=1e-12)
    # a thin tail beyond 20 % of the top and a rounded summit above 60 % do not enter the fit
    tail = np.where(h < 0.05, 0.05 * np.exp(-(r - r[np.argmax(h < 0.05)]) * 3.0), h)
    rounded = np.where(h > 0.3, 0.3 + 0.2 * np.tanh((h - 0.3) / 0.2), tail)
    np.testing.assert_allclose(rim_slope(r, rounded), 0.4, rtol=1e-12)
    # a steeper flank reads steeper
    np.testing.assert_allclose(rim_slope(r, truncated_cone(r, 0.5, 1.0, 0.6)), 0.6, rtol=1e-12)


def test_rim_slope_needs_a_flank():
    r = np.linspace(0.0, 1.0, 11)
    assert rim_slope(r, np.where(r < 0.5, 1.0, 0.0)) is None  # a step: no sample between 20 and 60 %
    assert rim_slope(r, np.zeros_like(r)) is None  # no deposit at all


def test_front_of_the_truncated_cone_is_where_it_crosses_the_threshold():
    r = np.linspace(0.0, 3.0, 301)
    h = truncated_cone(r, 0.5, 1.0, 0.4)
    np.testing.assert_allclose(front_radius(r, h, 0.1), 1.0 + 0.4 / 0.4, rtol=1e-12)
    assert front_radius(np.array([0.0, 1.0, 2.0]), np.array([1.0, 0.5, 0.0]), 0.25) == 1.5  # between samples
    assert front_radius(r, np.zeros_like(r), 0.1) == 0.0  # nothing at the axis: no pile
    assert front_radius(r, np.ones_like(r), 0.1) == r[-1]  # no crossing: the last sample
    assert front_radius(r, np.ones_like(r), 0.1, beyond=3.5) == 3.5


def test_mean_thickness_is_the_volume_over_the_footprint():
    # a cylinder of a = 1 spread to r_inf = 2 r0 (axisymmetric), or a half-column to x_inf = 2 L0 (planar)
    assert mean_thickness(1.0, 1.0) == 0.25 and mean_thickness(1.0, 1.0, "planar") == 0.5
    # a truncated cone's volume over its footprint, integrated numerically
    r = np.linspace(0.0, 2.0, 200001)
    h = truncated_cone(r, 0.5, 1.0, 0.5)
    volume = np.trapezoid(h * r, r) * 2.0  # pi r0^2 h0 = pi a r0^3, so a = 2 int h r dr
    np.testing.assert_allclose(mean_thickness(volume, 1.0), volume / 4.0, rtol=1e-12)
    # deposits of one mean thickness m at every a obey the radius law r_inf = sqrt(a/m) r0
    for a in (3.0, 5.0, 8.0, 20.0):
        np.testing.assert_allclose(mean_thickness(a, np.sqrt(a / 0.28) - 1.0), 0.28, rtol=1e-12)


def test_volume_radius_of_a_uniform_disc_and_strip():
    """H = 1 up to R: 99 % of a disc's volume lies within R sqrt(0.99), of a strip's within 0.99 R; a thin
    tail beyond R moves it by the tail's share of the volume, not by the tail's length."""
    from fem_granular.scenes.collapse.deposit import volume_radius

    r = np.linspace(0.0, 3.0, 30001)
    H = np.where(r <= 2.0, 1.0, 0.0)
    assert volume_radius(r, H, 0.99, "axisymmetric") == pytest.approx(2.0 * np.sqrt(0.99), abs=1e-3)
    assert volume_radius(r, H, 0.99, "planar") == pytest.approx(1.98, abs=1e-3)
    tail = np.where(r <= 2.0, 1.0, np.where(r <= 3.0, 1e-4, 0.0))  # a film 0.01 % as thick, as long again
    assert volume_radius(r, tail, 0.99, "planar") == pytest.approx(1.98, abs=1e-3)
    assert volume_radius(r, np.zeros_like(r)) == 0.0
