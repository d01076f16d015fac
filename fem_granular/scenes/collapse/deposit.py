"""Shape measures of a deposit profile h(r), shared by the 2D diagnostics, the depth-averaged model and the
DCM comparison (NumPy only): the front rule, the radius holding a fraction of the volume, the slope of the
outer flank and the mean thickness."""

import numpy as np


def front_radius(r, thickness, threshold, beyond=None):
    """Outer edge of the pile: walk out from the axis until the thickness drops below ``threshold``.

    Only material connected to the pile counts, so detached specks beyond a gap are ignored. The crossing
    is interpolated linearly between the two samples around it; with no crossing the pile reaches
    ``beyond`` (default: the last sample).
    """
    below = np.flatnonzero(thickness < threshold)
    if below.size == 0:
        return float(r[-1] if beyond is None else beyond)
    i = int(below[0])
    if i == 0:
        return 0.0
    t0, t1 = thickness[i - 1], thickness[i]
    return float(r[i - 1] + (r[i] - r[i - 1]) * (t0 - threshold) / (t0 - t1))


def _volume_density(r, thickness, geometry):
    """The deposit's volume per unit r: h r (axisymmetric) or h (planar)."""
    return thickness * r if geometry == "axisymmetric" else thickness


def tail_fraction(r, thickness, threshold, geometry="planar"):
    """The fraction of the deposit's volume beyond its front at ``threshold`` (front_radius): how much of the
    pile is the thin tail that a thicker threshold leaves out. Volume as int h dr (planar) or int h r dr."""
    r, thickness = np.asarray(r, dtype=float), np.asarray(thickness, dtype=float)
    density = _volume_density(r, thickness, geometry)
    outside = r > front_radius(r, thickness, threshold)
    return float(np.trapezoid(np.where(outside, density, 0.0), r) / np.trapezoid(density, r))


def volume_radius(r, thickness, fraction=0.99, geometry="axisymmetric"):
    """The radius within which ``fraction`` of the deposit's volume lies (int h r dr, or int h dr planar, from
    the axis, trapezoidal, interpolated linearly between samples): a front that no thickness threshold sets,
    so it does not move with the grain size."""
    r, thickness = np.asarray(r, dtype=float), np.clip(np.asarray(thickness, dtype=float), 0.0, None)
    density = _volume_density(r, thickness, geometry)
    cumulative = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(r))])
    if cumulative[-1] <= 0.0:
        return 0.0
    return float(np.interp(fraction * cumulative[-1], cumulative, r))


def rim_slope(r, thickness, lower=0.2, upper=0.6):
    """Surface slope -dh/dr of the deposit's outer flank: the least-squares line through the samples met
    walking in from the edge, from the last one thicker than ``lower`` times the maximum to the first
    thicker than ``upper`` times it (docs/collapse.md §3.12, small-a deposit: the sheared rim of a truncated cone rests
    at about arctan mu_s). None if fewer than three samples lie there."""
    r, thickness = np.asarray(r, dtype=float), np.asarray(thickness, dtype=float)
    top = thickness.max()
    above = np.flatnonzero(thickness > lower * top)
    if above.size == 0:  # no deposit
        return None
    outer = int(above[-1])
    inner = outer
    while inner > 0 and thickness[inner - 1] < upper * top:
        inner -= 1
    if outer - inner < 2:
        return None
    return float(-np.polyfit(r[inner:outer + 1], thickness[inner:outer + 1], 1)[0])


def mean_thickness(a, runout, geometry="axisymmetric"):
    """Mean thickness of the deposit in r0: the column's volume over the deposit's footprint, with the
    front at r_inf = (1 + runout) r0. Axisymmetric pi r0^2 h0 / (pi r_inf^2) = a / (1 + runout)^2; planar
    (a half-column) a / (1 + runout). A deposit of the same mean thickness at every a has r_inf ~ a^1/2."""
    spread = 1.0 + runout
    return a / (spread * spread) if geometry == "axisymmetric" else a / spread


def front_stop_time(t, front, tolerance=0.01):
    """When the front stopped: the first time after which the runout (front - 1, in r0) stays within
    ``tolerance`` of its final value (the energy-based arrest waits for the last creeping film too)."""
    t, excess = np.asarray(t, dtype=float), np.asarray(front, dtype=float) - 1.0
    outside = np.flatnonzero(np.abs(excess - excess[-1]) > tolerance * abs(excess[-1]))
    if outside.size == 0:
        return float(t[0])
    return float(t[min(outside[-1] + 1, t.size - 1)])
