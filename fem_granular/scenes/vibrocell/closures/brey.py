"""Brey, Dufty, Kim & Santos 1998 (PRE 58, 4638): dilute inelastic Boltzmann gas, docs/vibrocell.md §3.6.

The reduced coefficients are Garzo-Dufty's at phi -> 0 (chi = 1, p* = 1), functions of alpha only:

    zeta*  = (5/12)(1 - a^2)(1 + 3c*/32)
    eta*   = 1 / (nu_eta* - zeta*/2),        nu_eta*   = [1 - (1 - a)^2/4](1 - c*/64)
    kappa* = (2/3)(1 + c*) / (nu_kappa* - 2 zeta*),
                                             nu_kappa* = ((1 + a)/3)[1 + (33/16)(1 - a) + (19 - 3a)c*/1024]
    mu*    = 2 (zeta* kappa* + c*/3) / (2 nu_kappa* - 3 zeta*)

with c* = ``garzo_dufty.c_star``. The seed's third closure, both variants (docs/vibrocell.md §3.6):

* B1, "brey" (the functions below): eta, kappa, mu_l dilute (no chi, no collisional transfer), so
  eta = eta0 eta*(e) sqrt(Theta) does not depend on phi, and lambda_b = 0 (it is purely
  collisional); the pressure of seed Eq. 4 and the dissipation with chi kept, Gamma = (144/(5 sqrt pi))
  chi zeta*(e) phi^2 Theta^(3/2) (= Garzo-Dufty's), so that the dense base region stays bounded.
* B2, "jenkins_richman_mu": Jenkins-Richman with ``mu_coefficient`` below added to the heat flux
  (assembled in the package ``__init__``).
"""

from fem_granular import ufl_ops as ops

from . import rdf
from .common import ETA0, KAPPA0, NU0, pressure as _pressure
from .garzo_dufty import c_star


def zeta_star(alpha):
    """Dilute cooling rate over nu0, (5/12)(1 - a^2)(1 + 3c*/32)."""
    return 5 / 12 * (1 - alpha**2) * (1 + 3 * c_star(alpha) / 32)


def nu_eta_star(alpha):
    """[1 - (1 - a)^2/4](1 - c*/64)."""
    return (1 - (1 - alpha) ** 2 / 4) * (1 - c_star(alpha) / 64)


def eta_star(alpha):
    """Dilute shear viscosity over eta0, 1/(nu_eta* - zeta*/2)."""
    return 1 / (nu_eta_star(alpha) - zeta_star(alpha) / 2)


def nu_kappa_star(alpha):
    """((1 + a)/3)[1 + (33/16)(1 - a) + (19 - 3a)c*/1024] (= nu_mu*)."""
    return (1 + alpha) / 3 * (1 + 33 / 16 * (1 - alpha) + (19 - 3 * alpha) * c_star(alpha) / 1024)


def kappa_star(alpha):
    """Dilute conductivity over kappa0, (2/3)(1 + c*)/(nu_kappa* - 2 zeta*)."""
    return 2 / 3 * (1 + c_star(alpha)) / (nu_kappa_star(alpha) - 2 * zeta_star(alpha))


def mu_star(alpha):
    """Dilute mu over kappa0, 2(zeta* kappa* + c*/3)/(2 nu_kappa* - 3 zeta*)."""
    zeta = zeta_star(alpha)
    return 2 * (zeta * kappa_star(alpha) + c_star(alpha) / 3) / (2 * nu_kappa_star(alpha) - 3 * zeta)


# B1 in the seed's units (rho_p = d = g = 1), arguments (phi, Theta, e).

def pressure(phi, Theta, e):
    """p = phi Theta [1 + 2(1 + e) phi g0] (seed Eq. 4)."""
    return _pressure(phi, Theta, e, rdf.g0(phi))


def shear_viscosity(phi, Theta, e):
    """eta = (5 sqrt(pi)/96) eta*(e) sqrt(Theta) (dilute: no phi)."""
    return ETA0 * eta_star(e) * ops.sqrt(Theta) + 0 * phi


def bulk_viscosity(phi, Theta, e):
    """lambda_b = 0 (the dilute gas has no bulk viscosity); 0 times phi Theta for the shape."""
    return 0 * phi * Theta


def conductivity(phi, Theta, e):
    """kappa = (25 sqrt(pi)/128) kappa*(e) sqrt(Theta) (dilute: no phi)."""
    return KAPPA0 * kappa_star(e) * ops.sqrt(Theta) + 0 * phi


def mu_coefficient(phi, Theta, e):
    """mu_l = (25 sqrt(pi)/128) mu*(e) Theta^(3/2) (heat flux -mu_l grad ln phi); B1 and B2."""
    return KAPPA0 * mu_star(e) * Theta * ops.sqrt(Theta) + 0 * phi


def dissipation(phi, Theta, e):
    """Gamma = (144/(5 sqrt(pi))) g0 zeta*(e) phi^2 Theta^(3/2) (chi kept; = Garzo-Dufty's)."""
    return 1.5 * NU0 * rdf.g0(phi) * zeta_star(e) * phi**2 * Theta * ops.sqrt(Theta)


def cooling_rate(phi, Theta, e):
    """zeta = (96/(5 sqrt(pi))) g0 zeta*(e) phi sqrt(Theta) = Gamma / ((3/2) phi Theta)."""
    return NU0 * rdf.g0(phi) * zeta_star(e) * phi * ops.sqrt(Theta)


def boltzmann_pressure(phi, Theta, e):
    """Strictly dilute: p = phi Theta (no collisional transfer)."""
    return phi * Theta + 0 * e


def boltzmann_dissipation(phi, Theta, e):
    """Strictly dilute: the dissipation without g0."""
    return 1.5 * NU0 * zeta_star(e) * phi**2 * Theta * ops.sqrt(Theta)


def boltzmann_cooling_rate(phi, Theta, e):
    return NU0 * zeta_star(e) * phi * ops.sqrt(Theta)
