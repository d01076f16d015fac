"""Granular-gas closures of the vibrocell scene, by name (docs/vibrocell.md §2-§3.6).

Units (docs/vibrocell.md §2.1): lengths over the grain diameter d, velocities over sqrt(g d), so the solid density
rho_p = 1, the grain mass m = pi/6, the bulk density rho = phi and the number density n = 6 phi/pi.
Theta is the granular temperature per unit mass, <C^2>/3, over g d (GD's T = m Theta). Then

    pressure p            over rho_p g d              (= p* of the seed's Table 1)
    eta, lambda_b, kappa  over rho_p d sqrt(g d)      (kappa with respect to Theta)
    mu_l                  over rho_p (g d)^(3/2)      (multiplies grad ln phi: q = -kappa grad Theta - mu_l grad ln phi)
    Gamma                 over rho_p g^(3/2) d^(1/2)  (energy dissipated per unit volume and time)
    zeta                  over sqrt(g/d)              (cooling rate, Gamma = (3/2) phi Theta zeta)

Numbers quoted "with m = d = 1" (docs/vibrocell.md §3.4: eta = 0.366095 at phi = 0.2) are these times 6/pi.

Every closure in ``CLOSURES`` exposes the same functions of (phi, Theta, e), each a UFL expression
when any argument is one (``dolfinx.fem.Function``, ``fem.Constant``), else NumPy:

    pressure          p = phi Theta [1 + 2(1 + e) phi g0]                   (seed Eq. 4, all closures)
    shear_viscosity   eta       (GD: (5 sqrt(pi)/96) eta* sqrt(Theta))
    bulk_viscosity    lambda_b  (GD: (5 sqrt(pi)/96) gamma* sqrt(Theta))
    conductivity      kappa     (GD: (25 sqrt(pi)/128) kappa* sqrt(Theta))
    mu_coefficient    mu_l      (GD: (25 sqrt(pi)/128) mu* Theta^(3/2); 0 for JR)
    dissipation       Gamma     (GD: (144/(5 sqrt(pi))) zeta* phi^2 Theta^(3/2);
                                 JR: (12/sqrt(pi))(1 - e^2) phi^2 g0 Theta^(3/2))
    cooling_rate      zeta = Gamma / ((3/2) phi Theta)  (GD: (96/(5 sqrt(pi))) zeta* phi sqrt(Theta);
                                 JR: (8/sqrt(pi))(1 - e^2) phi g0 sqrt(Theta))

Closures (docs/vibrocell.md §3.4-§3.6): ``jenkins_richman`` (near elastic), ``garzo_dufty`` (dense inelastic
Enskog), ``brey`` (B1: dilute eta, kappa, mu; Eq. 4 pressure and dissipation with g0) and
``jenkins_richman_mu`` (B2: JR plus Brey's mu_l). g0 is ``rdf.g0`` with its smooth cap below
phi_c = 0.64 (see ``rdf``). The coefficients are not clipped otherwise: keep Theta > 0 (ln Theta
unknowns) and phi > 0.

Glossary (paper symbol -> name here -> meaning):

    phi (nu, eta in seed Eq. 5)  phi          solid volume fraction
    Theta, T = m Theta           Theta        granular temperature per unit mass, <C^2>/3
    e, alpha                     e, alpha     grain-grain coefficient of restitution
    g0, chi                      g0, chi      radial distribution function at contact (rdf.g0)
    G = phi g0                   G            (seed Eq. 5 and JR)
    p                            pressure     granular pressure, seed Eq. 4
    eta ("zeta" in seed Eq. 1)   shear_viscosity
    lambda_b (K_dv in the seed)  bulk_viscosity
    kappa                        conductivity heat flux -kappa grad Theta
    mu (GD), mu_phi, mu_l        mu_coefficient  heat flux -mu_l grad ln phi = -mu_phi grad phi
    Gamma ("gamma" in the seed)  dissipation  collisional energy loss per unit volume
    zeta (GD)                    cooling_rate Gamma / ((3/2) rho Theta)
    c*, p*, zeta*, eta*, gamma*, kappa*, mu*  ``garzo_dufty`` / ``brey`` module functions
    eta0, kappa0, nu0            common.ETA0, KAPPA0, NU0 (over sqrt(Theta), phi sqrt(Theta))
"""

from dataclasses import dataclass, replace
from typing import Callable

from fem_granular.scenes import lookup

from . import brey, garzo_dufty, jenkins_richman, rdf  # noqa: F401


@dataclass(frozen=True)
class Closure:
    """One closure's hydrodynamic coefficients, each a function (phi, Theta, e) -> UFL or NumPy."""

    name: str
    summary: str
    pressure: Callable
    shear_viscosity: Callable
    bulk_viscosity: Callable
    conductivity: Callable
    mu_coefficient: Callable
    dissipation: Callable
    cooling_rate: Callable


def _from_module(name, summary, module):
    return Closure(name, summary, module.pressure, module.shear_viscosity, module.bulk_viscosity,
                   module.conductivity, module.mu_coefficient, module.dissipation, module.cooling_rate)


JENKINS_RICHMAN = _from_module(
    "jenkins_richman", "Jenkins-Richman 1985 near elastic (docs/vibrocell.md §3.4), no mu term", jenkins_richman)
GARZO_DUFTY = _from_module(
    "garzo_dufty", "Garzo-Dufty 1999 dense Enskog, first Sonine (docs/vibrocell.md §3.5)", garzo_dufty)
BREY = _from_module(
    "brey", "B1: Brey et al. 1998 dilute eta, kappa, mu; Eq. 4 pressure, dissipation with g0 (docs/vibrocell.md §3.6)",
    brey)
JENKINS_RICHMAN_MU = replace(
    JENKINS_RICHMAN, name="jenkins_richman_mu",
    summary="B2: Jenkins-Richman plus Brey's mu term (the seed's 'near elastic with modification'; "
            "docs/vibrocell.md §3.6)",
    mu_coefficient=brey.mu_coefficient)

BOLTZMANN = replace(
    BREY, name="boltzmann",
    summary="Brey et al. 1998 in the strict dilute (Boltzmann) limit: p = phi Theta, no g0 anywhere; the model "
            "of the exact vibrated column (docs/vibrocell.md §6.3)",
    pressure=brey.boltzmann_pressure, dissipation=brey.boltzmann_dissipation, cooling_rate=brey.boltzmann_cooling_rate)

CLOSURES = {closure.name: closure for closure in (JENKINS_RICHMAN, GARZO_DUFTY, BREY, JENKINS_RICHMAN_MU, BOLTZMANN)}
"""The registry: name -> Closure (names as in the case schema's ``physics.closure``)."""


def get_closure(name):
    """CLOSURES[name], with a message listing the names otherwise."""
    return lookup(CLOSURES, name, "closure")
