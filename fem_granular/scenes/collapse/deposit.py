"""The front rule shared by the 2D diagnostics, the depth-averaged model and the DCM comparison (NumPy only)."""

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
