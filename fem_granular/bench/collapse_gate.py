"""The collapse's gate at the experiments' grain scale (r0/d = 100): power-law fits with their 95 % intervals,
and each point against the laboratory laws (NumPy only; the runs come from bench/collapse.py).

Glossary: a = h0/r0 the column's aspect ratio; runout = (r_inf - r0)/r0, the excess of the deposit's radius;
r_inf/r0 = 1 + runout; h_inf/r0 the deposit's height; t_stop the time to arrest in sqrt(r0/g).
"""

import math
from dataclasses import dataclass

import numpy as np

from fem_granular.scenes.collapse.case import lube_stop_time

# Student's t at 97.5 % for 1-10 degrees of freedom (two-sided 95 %), to 3 decimals
T975 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228)

SMALL_A = (0.5, 0.75, 1.0, 1.25)
LARGE_A = (3.0, 5.0, 8.0, 12.0, 20.0)
SMALL_EXPONENT = (0.85, 1.15)
LARGE_EXPONENT, LARGE_HALF_WIDTH = (0.45, 0.70), 0.08
LUBE_RATIO = (0.75, 1.33)
FLAT_TOP_A, FLAT_TOP_TOLERANCE = 0.7, 0.02  # h_inf = h0 for a <= 0.7 (the top is not reached)
TALL_A, TALL_HEIGHT = 2.0, (0.57, 1.35)    # h_inf/r0 for a >= 2
DURATION = (0.5, 1.5)                       # t_stop / (3 sqrt(h0/g)), reported: the law is remembered, not read
VOLUME_DRIFT = 1e-10


@dataclass(frozen=True)
class PowerFit:
    """y = prefactor x^exponent fitted in log-log by least squares; half_width of the exponent's 95 % interval
    (nan with two points: no residual to estimate the scatter from)."""

    exponent: float
    prefactor: float
    half_width: float
    n: int

    def __str__(self):
        spread = "" if math.isnan(self.half_width) else f" +- {self.half_width:.3f}"
        return f"{self.exponent:.3f}{spread} (95 %, {self.n} points; prefactor {self.prefactor:.3f})"


def power_fit(x, y):
    """Least-squares line through (log x, log y): exponent, prefactor and the exponent's 95 % half-width
    t_{0.975, n-2} s / sqrt(Sxx), with s^2 the residual variance."""
    lx, ly = np.log(np.asarray(x, dtype=float)), np.log(np.asarray(y, dtype=float))
    n = lx.size
    if n < 2 or np.ptp(lx) == 0.0:
        raise ValueError(f"a power-law fit needs two or more distinct x, got {list(x)}")
    slope, intercept = np.polyfit(lx, ly, 1)
    if n == 2:
        return PowerFit(float(slope), float(math.exp(intercept)), math.nan, n)
    residual = ly - (slope * lx + intercept)
    s2 = float(residual @ residual) / (n - 2)
    sxx = float(((lx - lx.mean()) ** 2).sum())
    t = T975[min(n - 2, len(T975)) - 1] if n - 2 <= len(T975) else 1.96
    return PowerFit(float(slope), float(math.exp(intercept)), t * math.sqrt(s2 / sxx), n)


def _verdict(ok):
    return "pass" if ok else "FAIL"


def lab_gate(rows):
    """The gate at the lab grain scale over ``rows`` (dicts with a, runout, runout_lube, final_height,
    t_stop or t_front_stop, mass_drift). Returns (passed, lines); a check without its points fails, saying so."""
    by_a = {float(r["a"]): r for r in rows}
    lines, ok = [], True

    def check(passed, text):
        nonlocal ok
        ok &= bool(passed)
        lines.append(f"- {text}: {_verdict(passed)}")

    small = [by_a[a] for a in SMALL_A if a in by_a]
    if len(small) == len(SMALL_A):
        fit = power_fit([r["a"] for r in small], [r["runout"] for r in small])
        check(SMALL_EXPONENT[0] <= fit.exponent <= SMALL_EXPONENT[1],
              f"runout excess ~ a^n for a <= 1.25: n = {fit} (allowed {SMALL_EXPONENT[0]}-{SMALL_EXPONENT[1]})")
    else:
        check(False, f"a <= 1.25 needs the points {SMALL_A}, has {[r['a'] for r in small]}")
    large = [by_a[a] for a in LARGE_A if a in by_a]
    if len(large) == len(LARGE_A):
        xs = [r["a"] for r in large]
        fit = power_fit(xs, [r["runout"] for r in large])
        check(LARGE_EXPONENT[0] <= fit.exponent <= LARGE_EXPONENT[1] and fit.half_width <= LARGE_HALF_WIDTH,
              f"runout excess ~ a^n for a >= 3: n = {fit} (allowed {LARGE_EXPONENT[0]}-{LARGE_EXPONENT[1]}, "
              f"half-width <= {LARGE_HALF_WIDTH})")
        lines.append(f"- not gated: the front radius r_inf/r0 ~ a^n for a >= 3: n = "
                     f"{power_fit(xs, [1.0 + r['runout'] for r in large])}")
    else:
        check(False, f"a >= 3 needs the points {LARGE_A}, has {[r['a'] for r in large]}")
        if len(large) >= 3:  # what the points at hand say, for the record
            xs = [r["a"] for r in large]
            lines.append(f"- not gated: the points at hand, a = {', '.join(f'{a:g}' for a in xs)}: runout excess "
                         f"~ a^n, n = {power_fit(xs, [r['runout'] for r in large])}; front radius ~ a^n, "
                         f"n = {power_fit(xs, [1.0 + r['runout'] for r in large])}")
    for r in sorted(rows, key=lambda r: r["a"]):
        a, ratio = r["a"], r["runout"] / r["runout_lube"]
        parts = [f"runout/Lube {ratio:.3f}"]
        passed = LUBE_RATIO[0] <= ratio <= LUBE_RATIO[1] and r["mass_drift"] < VOLUME_DRIFT
        parts.append(f"volume drift {r['mass_drift']:.1e}")
        if a <= FLAT_TOP_A:
            change = r["final_height"] / a - 1.0
            passed &= abs(change) <= FLAT_TOP_TOLERANCE
            parts.append(f"h_inf/h0 - 1 = {change:+.3f} (within {FLAT_TOP_TOLERANCE:g})")
        elif a >= TALL_A:
            passed &= TALL_HEIGHT[0] <= r["final_height"] <= TALL_HEIGHT[1]
            parts.append(f"h_inf/r0 {r['final_height']:.3f} (in {TALL_HEIGHT[0]}-{TALL_HEIGHT[1]})")
        check(passed, f"a = {a:g}: " + ", ".join(parts) + f" (runout in {LUBE_RATIO[0]}-{LUBE_RATIO[1]} x Lube, "
              f"drift < {VOLUME_DRIFT:g})")
        stop = r.get("t_front_stop") or r.get("t_stop")
        if stop is not None:
            duration = stop / lube_stop_time(a)
            inside = DURATION[0] <= duration <= DURATION[1]
            lines.append(f"- not gated: a = {a:g}: the front stops at t = {stop:.2f}, {duration:.2f} x 3 sqrt(h0/g) "
                         f"({'inside' if inside else 'outside'} {DURATION[0]}-{DURATION[1]}; the duration law is "
                         "remembered [M], not verified in print)")
    return ok, lines
