"""What every closure shares: the seed's pressure (Eq. 4) and the kinetic-theory reference scales.

Units (docs/vibrocell.md §2.1): d = g = rho_p = 1, so the grain mass is m = pi/6, the number density n = 6 phi/pi,
the bulk density rho = phi and T = m Theta. In these units Garzo-Dufty's reference scales are

    eta0   = (5/(16 d^2)) sqrt(m T/pi)          = ETA0 sqrt(Theta),    ETA0   = 5 sqrt(pi)/96
    kappa0 = m (75/(64 d^2)) sqrt(T/(pi m))     = KAPPA0 sqrt(Theta),  KAPPA0 = 75 sqrt(pi)/384
                                                                              = 25 sqrt(pi)/128
    nu0    = n T / eta0 = phi Theta / eta0      = NU0 phi sqrt(Theta),  NU0   = 96/(5 sqrt(pi))

(kappa0 here is the conductivity with respect to Theta, i.e. m times GD's kappa0 with respect to T.)
"""

import math

ETA0 = 5 * math.sqrt(math.pi) / 96
"""Dilute (Chapman-Enskog) shear viscosity over sqrt(Theta)."""
KAPPA0 = 25 * math.sqrt(math.pi) / 128
"""Dilute conductivity with respect to Theta over sqrt(Theta)."""
NU0 = 96 / (5 * math.sqrt(math.pi))
"""Collision-frequency scale nu0 over phi sqrt(Theta)."""


def pressure(phi, Theta, e, g0):
    """p = phi Theta [1 + 2(1 + e) phi g0] (seed Eq. 4, every closure); ``g0`` the value chi(phi)."""
    return phi * Theta * (1 + 2 * (1 + e) * phi * g0)
