"""Pieces every friction law shares: the pressure floor and the inertial number (UFL or NumPy)."""

from fem_granular.ufl_ops import sqrt


def pressure_floor(p, p_min):
    """p_+ = 1/2 (p + sqrt(p^2 + p_min^2)): smooth, positive, = p for p >> p_min."""
    return 0.5 * (p + sqrt(p * p + p_min * p_min))


def inertial_number(gamma_dot, p_plus, d_star, phi):
    """I = |gamma_dot| d* / sqrt(phi p*) (grain density in I, bulk density in the pressure scale)."""
    return gamma_dot * d_star / sqrt(phi * p_plus)
