"""Barker & Gray 2017 partial regularisation: well posed at low I.

mu(I) = sqrt(alpha / ln(A_-/I)) below I_1N (the lower bound of Jop's well-posed range) and
(mu_s I_0 + mu_2 I + mu_inf I^2)/(I_0 + I) above, with A_- chosen so the two branches meet at I_1N.
"""

import numpy as np

from fem_granular.ufl_ops import log, maximum, minimum, sqrt, where_lt

from .common import inertial_number
from .jop import numerator

NAME = "barker_gray"
SUMMARY = "barker_gray (partial regularisation, well posed at low I)"
WELL_POSED_AT_LOW_I = True
HOLDS_STOP_LENGTH = False  # its low-I branch is built on a constant mu_s


def mu(I, mu_s, mu_2, I_0, alpha, mu_inf, I_1N, A_minus):
    """sqrt(alpha / ln(A_-/I)) below I_1N, (mu_s I_0 + mu_2 I + mu_inf I^2)/(I_0 + I) above."""
    high = numerator(I, mu_s, mu_2, I_0, mu_inf) / (I_0 + I)
    low = sqrt(alpha / log(A_minus / minimum(maximum(I, 1e-300), I_1N)))  # (I <= I_1N keeps the log positive)
    return where_lt(I, I_1N, low, high)


def friction(I, p):
    """mu(I) with the parameter set ``p`` (its I_1N and A_minus from ``constants``)."""
    return mu(I, p.mu_s, p.mu_2, p.I_0, p.alpha, p.mu_inf, p.I_1N, p.A_minus)


def viscosity(g_delta, p_plus, p):
    """mu(I_delta) p_+ / g_delta."""
    return friction(inertial_number(g_delta, p_plus, p.d_star, p.phi), p) * p_plus / g_delta


def A_minus(mu_s, mu_2, I_0, alpha, mu_inf, I_1N):
    """A_- = I_1N exp[alpha (I_0 + I_1N)^2 / (mu_s I_0 + mu_2 I_1N + mu_inf I_1N^2)^2] (continuity at I_1N)."""
    return float(I_1N * np.exp(alpha * (I_0 + I_1N) ** 2 / numerator(I_1N, mu_s, mu_2, I_0, mu_inf) ** 2))


def constants(values):
    """A_minus from the parameter values (I_1N among them)."""
    v = values
    return {"A_minus": A_minus(v["mu_s"], v["mu_2"], v["I_0"], v["alpha"], v["mu_inf"], v["I_1N"])}
