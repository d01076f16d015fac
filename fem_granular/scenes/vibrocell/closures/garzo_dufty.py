"""Garzo & Dufty 1999 (PRE 59, 5895): dense Enskog gas, first Sonine approximation (docs/vibrocell.md §3.5).

Reduced coefficients, functions of the solid fraction phi and the restitution alpha (= e):

    c_star       c*      fourth cumulant of the homogeneous cooling state (2 a2)
    p_star       p*      p / (n T)
    zeta_star    zeta*   cooling rate over nu0
    nu_eta_star  nu_eta* collision frequency of the kinetic shear stress
    eta_k_star   eta_k*  kinetic shear viscosity over eta0
    gamma_star   gamma*  bulk viscosity over eta0
    eta_star     eta*    shear viscosity over eta0
    nu_kappa_star nu_kappa* (= nu_mu*) collision frequency of the kinetic heat flux
    kappa_k_star kappa_k* kinetic conductivity over kappa0
    kappa_star   kappa*  conductivity over kappa0
    mu_k_star    mu_k*   kinetic "mu" (heat flux driven by grad n) over kappa0
    mu_star      mu*     mu coefficient over kappa0
    zeta_u       zeta_U  first-order cooling rate, zeta = zeta* nu0 + zeta_U div(u) (optional)

``chi`` (= g0) and ``dchi`` (= dg0/dphi) default to ``rdf.g0`` and ``rdf.dg0_dphi`` of phi; pass them
to share one evaluation, or to use another g0. The hydrodynamic coefficients in the seed's units
(``shear_viscosity`` ... ``cooling_rate``, arguments (phi, Theta, e)) follow at the end; see the
package docstring for the units.
"""

import math

from fem_granular import ufl_ops as ops

from . import rdf
from .common import ETA0, KAPPA0, NU0, pressure as _pressure


def _chi(phi, chi):
    return rdf.g0(phi) if chi is None else chi


def c_star(alpha):
    """c* = 32(1 - a)(1 - 2a^2) / (81 - 17a + 30a^2(1 - a)); 0 at a = 1."""
    return 32 * (1 - alpha) * (1 - 2 * alpha**2) / (81 - 17 * alpha + 30 * alpha**2 * (1 - alpha))


def p_star(phi, alpha, chi=None):
    """p* = 1 + 2(1 + a) phi chi."""
    return 1 + 2 * (1 + alpha) * phi * _chi(phi, chi)


def zeta_star(phi, alpha, chi=None):
    """zeta* = (5/12) chi (1 - a^2)(1 + 3c*/32)."""
    return 5 / 12 * _chi(phi, chi) * (1 - alpha**2) * (1 + 3 * c_star(alpha) / 32)


def nu_eta_star(phi, alpha, chi=None):
    """nu_eta* = chi [1 - (1 - a)^2/4][1 - c*/64]."""
    return _chi(phi, chi) * (1 - (1 - alpha) ** 2 / 4) * (1 - c_star(alpha) / 64)


def eta_k_star(phi, alpha, chi=None):
    """eta_k* = [1 - (2/5)(1 + a)(1 - 3a) phi chi] / (nu_eta* - zeta*/2)."""
    chi = _chi(phi, chi)
    return (1 - 2 / 5 * (1 + alpha) * (1 - 3 * alpha) * phi * chi) / (
        nu_eta_star(phi, alpha, chi) - zeta_star(phi, alpha, chi) / 2)


def gamma_star(phi, alpha, chi=None):
    """gamma* = (128/(5 pi)) phi^2 chi (1 + a)(1 - c*/32): bulk viscosity lambda_b = eta0 gamma*."""
    return 128 / (5 * math.pi) * phi**2 * _chi(phi, chi) * (1 + alpha) * (1 - c_star(alpha) / 32)


def eta_star(phi, alpha, chi=None):
    """eta* = eta_k* [1 + (4/5) phi chi (1 + a)] + (3/5) gamma*: shear viscosity eta = eta0 eta*."""
    chi = _chi(phi, chi)
    return (eta_k_star(phi, alpha, chi) * (1 + 4 / 5 * phi * chi * (1 + alpha))
            + 3 / 5 * gamma_star(phi, alpha, chi))


def nu_kappa_star(phi, alpha, chi=None):
    """nu_kappa* = nu_mu* = (chi/3)(1 + a)[1 + (33/16)(1 - a) + (19 - 3a) c*/1024]."""
    return (_chi(phi, chi) / 3 * (1 + alpha)
            * (1 + 33 / 16 * (1 - alpha) + (19 - 3 * alpha) * c_star(alpha) / 1024))


def kappa_k_star(phi, alpha, chi=None):
    """kappa_k* = (2/3)[1 + (1 + p*)c*/2 + (3/5) phi chi (1+a)^2 (2a - 1 + ((1+a)/2 - 5/(3(1+a))) c*)]
    / (nu_kappa* - 2 zeta*)."""
    chi = _chi(phi, chi)
    c = c_star(alpha)
    bracket = (1 + (1 + p_star(phi, alpha, chi)) * c / 2
               + 3 / 5 * phi * chi * (1 + alpha) ** 2
               * (2 * alpha - 1 + ((1 + alpha) / 2 - 5 / (3 * (1 + alpha))) * c))
    return 2 / 3 * bracket / (nu_kappa_star(phi, alpha, chi) - 2 * zeta_star(phi, alpha, chi))


def kappa_star(phi, alpha, chi=None):
    """kappa* = kappa_k* [1 + (6/5) phi chi (1 + a)] + (256/(25 pi)) phi^2 chi (1 + a)(1 + 7c*/32)."""
    chi = _chi(phi, chi)
    return (kappa_k_star(phi, alpha, chi) * (1 + 6 / 5 * phi * chi * (1 + alpha))
            + 256 / (25 * math.pi) * phi**2 * chi * (1 + alpha) * (1 + 7 * c_star(alpha) / 32))


def mu_k_star(phi, alpha, chi=None, dchi=None):
    """mu_k* = 2[(1 + phi dln chi) zeta* kappa_k* + (p*/3)(1 + phi dln p*) c*
    - (4/5) phi chi (1 + (phi/2) dln chi)(1 + a)(a(1 - a) + (4/3 + a(1 - a)) c*/4)] / (2 nu_kappa* - 3 zeta*),
    with d = d/dphi and (p*/3)(1 + phi dln p*) = p*/3 + (2/3) phi (1 + a)(chi + phi dchi)."""
    chi = _chi(phi, chi)
    dchi = rdf.dg0_dphi(phi) if dchi is None else dchi
    c = c_star(alpha)
    zeta = zeta_star(phi, alpha, chi)
    kinetic = (1 + phi * dchi / chi) * zeta * kappa_k_star(phi, alpha, chi)
    pressure_term = (p_star(phi, alpha, chi) / 3 + 2 / 3 * phi * (1 + alpha) * (chi + phi * dchi)) * c
    collisional = (4 / 5 * phi * (chi + phi / 2 * dchi) * (1 + alpha)
                   * (alpha * (1 - alpha) + (4 / 3 + alpha * (1 - alpha)) * c / 4))
    return 2 * (kinetic + pressure_term - collisional) / (2 * nu_kappa_star(phi, alpha, chi) - 3 * zeta)


def mu_star(phi, alpha, chi=None, dchi=None):
    """mu* = mu_k* [1 + (6/5) phi chi (1 + a)]; 0 at a = 1."""
    chi = _chi(phi, chi)
    return mu_k_star(phi, alpha, chi, dchi) * (1 + 6 / 5 * phi * chi * (1 + alpha))


def zeta_u(phi, alpha, chi=None):
    """First-order cooling rate zeta_U (zeta = zeta* nu0 + zeta_U div u), docs/vibrocell.md §3.5; dimensionless.

    nu_gamma* = ((1+a)/48) chi [128 - 96a + 15a^2 - 15a^3 + (c*/64)(15a^3 - 15a^2 + 498a - 434)]
    lambda*   = (3/8)[(1-a)(5a^2 + 4a - 1) + (c*/12)(159a + 3a^2 - 19 - 15a^3)](1+a)
    c_D       = [(4/15) lambda* phi chi + (p* - 1)(2/3 - a)c*]
                / [zeta*/2 + nu_gamma* + (5c*/64)(1 + 3c*/64) chi (1 - a^2)]
    zeta_U    = -(1-a)(p* - 1) + (5/32)(1 - a^2)(1 + 3c*/64) chi c_D

    The "-19" (not MFIX's "-19a") follows docs/vibrocell.md §3.5. Not used by the registry closures; the
    energy equation would gain (3/2) phi Theta zeta_U div(u) in Gamma.
    """
    chi = _chi(phi, chi)
    a = alpha
    c = c_star(a)
    nu_gamma = (1 + a) / 48 * chi * (128 - 96 * a + 15 * a**2 - 15 * a**3
                                     + c / 64 * (15 * a**3 - 15 * a**2 + 498 * a - 434))
    lam = 3 / 8 * ((1 - a) * (5 * a**2 + 4 * a - 1) + c / 12 * (159 * a + 3 * a**2 - 19 - 15 * a**3)) * (1 + a)
    excess = p_star(phi, a, chi) - 1
    c_d = (4 / 15 * lam * phi * chi + excess * (2 / 3 - a) * c) / (
        zeta_star(phi, a, chi) / 2 + nu_gamma + 5 * c / 64 * (1 + 3 * c / 64) * chi * (1 - a**2))
    return -(1 - a) * excess + 5 / 32 * (1 - a**2) * (1 + 3 * c / 64) * chi * c_d


# Hydrodynamic coefficients in the seed's units (rho_p = d = g = 1), arguments (phi, Theta, e).

def pressure(phi, Theta, e):
    """p = phi Theta [1 + 2(1 + e) phi g0] (seed Eq. 4; = phi Theta p*)."""
    return _pressure(phi, Theta, e, rdf.g0(phi))


def shear_viscosity(phi, Theta, e):
    """eta = (5 sqrt(pi)/96) eta* sqrt(Theta)."""
    return ETA0 * eta_star(phi, e) * ops.sqrt(Theta)


def bulk_viscosity(phi, Theta, e):
    """lambda_b = (5 sqrt(pi)/96) gamma* sqrt(Theta)."""
    return ETA0 * gamma_star(phi, e) * ops.sqrt(Theta)


def conductivity(phi, Theta, e):
    """kappa = (25 sqrt(pi)/128) kappa* sqrt(Theta) (heat flux -kappa grad Theta)."""
    return KAPPA0 * kappa_star(phi, e) * ops.sqrt(Theta)


def mu_coefficient(phi, Theta, e):
    """mu_l = (25 sqrt(pi)/128) mu* Theta^(3/2) (heat flux -mu_l grad ln phi)."""
    return KAPPA0 * mu_star(phi, e) * Theta * ops.sqrt(Theta)


def dissipation(phi, Theta, e):
    """Gamma = (3/2) phi Theta zeta* nu0 = (144/(5 sqrt(pi))) zeta* phi^2 Theta^(3/2)."""
    return 1.5 * NU0 * zeta_star(phi, e) * phi**2 * Theta * ops.sqrt(Theta)


def cooling_rate(phi, Theta, e):
    """zeta = zeta* nu0 = (96/(5 sqrt(pi))) zeta* phi sqrt(Theta) = Gamma / ((3/2) phi Theta)."""
    return NU0 * zeta_star(phi, e) * phi * ops.sqrt(Theta)
