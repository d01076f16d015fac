"""Jenkins & Richman 1985 near-elastic closure (= Lun et al. 1984 at e -> 1), docs/vibrocell.md §3.4; mu = 0.

Dimensional, with G = phi g0 and rho = rho_p phi:

    eta   = (8J/(5 sqrt(pi))) rho d G Theta^(1/2),   J = 1 + (pi/12)(1 + 5/(8G))^2
    lambda_b = (8/(3 sqrt(pi))) rho d G Theta^(1/2)
    kappa = (4M/sqrt(pi)) rho d G Theta^(1/2),       M = 1 + (9 pi/32)(1 + 5/(12G))^2
    Gamma = (12/sqrt(pi))(1 - e^2) rho G Theta^(3/2) / d

In the seed's units rho -> phi and d -> 1. Only Gamma depends on e; the transport coefficients are
the elastic ones, and they equal Garzo-Dufty's at e = 1 exactly. eta and kappa are coded with J and M
multiplied out, phi G J = phi G + (pi/768)(8G + 5)^2 / g0 (and likewise for M), so that they have no
1/G and tend to the dilute eta0, kappa0 at phi -> 0.
"""

import math

from fem_granular import ufl_ops as ops

from . import rdf
from .common import pressure as _pressure

SQRT_PI = math.sqrt(math.pi)


def J_factor(G):
    """J = 1 + (pi/12)(1 + 5/(8G))^2 of the shear viscosity (G = phi g0)."""
    return 1 + math.pi / 12 * (1 + 5 / (8 * G)) ** 2


def M_factor(G):
    """M = 1 + (9 pi/32)(1 + 5/(12G))^2 of the conductivity (G = phi g0)."""
    return 1 + 9 * math.pi / 32 * (1 + 5 / (12 * G)) ** 2


def pressure(phi, Theta, e):
    """p = phi Theta [1 + 2(1 + e) phi g0] (seed Eq. 4; pure JR would have 4 G)."""
    return _pressure(phi, Theta, e, rdf.g0(phi))


def shear_viscosity(phi, Theta, e):
    """eta = (8/(5 sqrt(pi))) phi G J sqrt(Theta), independent of e."""
    chi = rdf.g0(phi)
    G = phi * chi
    return 8 / (5 * SQRT_PI) * (phi * G + math.pi / 768 * (8 * G + 5) ** 2 / chi) * ops.sqrt(Theta)


def bulk_viscosity(phi, Theta, e):
    """lambda_b = (8/(3 sqrt(pi))) phi G sqrt(Theta), independent of e."""
    return 8 / (3 * SQRT_PI) * phi**2 * rdf.g0(phi) * ops.sqrt(Theta)


def conductivity(phi, Theta, e):
    """kappa = (4/sqrt(pi)) phi G M sqrt(Theta), independent of e."""
    chi = rdf.g0(phi)
    G = phi * chi
    return 4 / SQRT_PI * (phi * G + math.pi / 512 * (12 * G + 5) ** 2 / chi) * ops.sqrt(Theta)


def mu_coefficient(phi, Theta, e):
    """mu_l = 0 (no heat flux down the density gradient); 0 times phi Theta for the shape."""
    return 0 * phi * Theta


def dissipation(phi, Theta, e):
    """Gamma = (12/sqrt(pi))(1 - e^2) phi G Theta^(3/2) = (12/sqrt(pi))(1 - e^2) phi^2 g0 Theta^(3/2)."""
    return 12 / SQRT_PI * (1 - e**2) * phi**2 * rdf.g0(phi) * Theta * ops.sqrt(Theta)


def cooling_rate(phi, Theta, e):
    """zeta = Gamma / ((3/2) phi Theta) = (8/sqrt(pi))(1 - e^2) phi g0 sqrt(Theta)."""
    return 8 / SQRT_PI * (1 - e**2) * phi * rdf.g0(phi) * ops.sqrt(Theta)
