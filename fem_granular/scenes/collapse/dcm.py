"""The contact-dynamics deposits of Lagree, Staron & Popinet 2011 (docs/collapse.md §6.6, T5), for the planar cases.

Staron's 2D contact-dynamics (DCM) collapses at a = 0.5, 1.42, 6.26 are the runs Lagree et al. fitted
their mu(I) continuum to; their deposits (Basilisk sandbox `ShapeTime.A-0*.dat`, surface profiles in
grain diameters) are stored folded about the axis and scaled by the column's half-width L0
(data/lagree2011_dcm_deposits.json, with the source). The DCM surface is rough at the grain scale, so
it is averaged over +-1 of its grains before it is compared.
"""

import json
from functools import cache
from pathlib import Path

import numpy as np

# the run's own front and rim rules, read the same way on the DCM deposit
from fem_granular.scenes.collapse.deposit import front_radius, rim_slope

DATA = Path(__file__).resolve().parent / "data" / "lagree2011_dcm_deposits.json"


@cache
def _deposits():
    return json.loads(DATA.read_text())["deposits"]


def dcm_deposit(a, geometry, tolerance=0.02):
    """The stored DCM deposit for a planar collapse at aspect ratio ``a`` (within ``tolerance``), else None."""
    if geometry != "planar":
        return None
    for deposit in _deposits():
        if abs(a - deposit["aspect_ratio"]) <= tolerance * deposit["aspect_ratio"]:
            return deposit
    return None


def dcm_surface(deposit, x):
    """The DCM deposit's surface h(x) (units L0) at ``x`` >= 0 (uniform, ascending), averaged over +-1 grain."""
    x = np.asarray(x, dtype=float)
    h = np.interp(x, deposit["x"], deposit["h"], right=0.0)
    half = max(1, int(round(1.0 / deposit["grains_per_L0"] / (x[1] - x[0]))))
    padded = np.concatenate([h[half:0:-1], h, np.zeros(half)])  # mirror at the axis, nothing beyond
    return np.convolve(padded, np.ones(2 * half + 1) / (2 * half + 1), mode="valid")


def compare(r, thickness, deposit, threshold, samples=4000):
    """A run's final thickness h(r) against the DCM deposit. Returns the scalars (the DCM's runout, height
    and outer-flank slope read like the run's, the front where h falls below ``threshold``, in L0; the
    profile difference int |h - h_DCM| dx / int h_DCM dx) and the DCM surface (x, h_DCM) it used."""
    r, thickness = np.asarray(r, dtype=float), np.asarray(thickness, dtype=float)
    x = np.linspace(0.0, max(deposit["x"][-1], r[-1]), samples)
    reference = dcm_surface(deposit, x)
    run = np.interp(x, r, thickness, right=0.0)
    scalars = {"runout_dcm": front_radius(x, reference, threshold) - 1.0, "final_height_dcm": float(reference.max()),
               "rim_slope_dcm": rim_slope(x, reference),
               "deposit_error_dcm": float(np.trapezoid(np.abs(run - reference), x) / np.trapezoid(reference, x))}
    return scalars, (x, reference)
