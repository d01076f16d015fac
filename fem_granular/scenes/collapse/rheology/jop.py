"""Jop, Forterre & Pouliquen 2006: mu(I) = mu_s + (mu_2 - mu_s) / (I_0/I + 1) (Lacaze & Kerswell 2009 eq. 3).

Ill posed at low I (Barker et al. 2015): a grid finer than d/4 is refused, since results would then
depend on the grid without converging.
"""

from fem_granular.ufl_ops import sqrt

NAME = "jop"
SUMMARY = "jop mu(I) (the seed's eq. 3)"
WELL_POSED_AT_LOW_I = False
HOLDS_STOP_LENGTH = True  # Pouliquen's h_stop closure replaces its constant mu_s by a field


def numerator(I, mu_s, mu_2, I_0, mu_inf=None):
    """mu_s I_0 + mu_2 I (+ mu_inf I^2): Jop's mu(I) times (I_0 + I), the one place the law is written."""
    value = mu_s * I_0 + mu_2 * I
    return value if mu_inf is None else value + mu_inf * I * I


def mu(I, mu_s, mu_2, I_0):
    """mu(I) = mu_s + (mu_2 - mu_s) / (I_0/I + 1), written as (mu_s I_0 + mu_2 I)/(I_0 + I) (finite at I = 0)."""
    return numerator(I, mu_s, mu_2, I_0) / (I_0 + I)


def friction(I, p):
    """mu(I) with the parameter set ``p``."""
    return mu(I, p.mu_s, p.mu_2, p.I_0)


def viscosity(g_delta, p_plus, p):
    """mu(I_delta) p_+ / g_delta, split so only the yield part needs regularising:
    eta = mu_s p_+ / g_delta + (mu_2 - mu_s) p_+ / (I_0 sqrt(phi p_+)/d* + g_delta)."""
    return p.mu_s * p_plus / g_delta + (p.mu_2 - p.mu_s) * p_plus / (p.I_0 * sqrt(p.phi * p_plus) / p.d_star + g_delta)


def constants(values):
    """Derived constants of the law (none)."""
    return {}
