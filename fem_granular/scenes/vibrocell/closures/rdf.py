"""Radial distribution function at contact, g0(phi) (chi in Garzo-Dufty), docs/vibrocell.md §3.2.

    g0 = (1 - phi/2) / (1 - phi)^3                        phi < phi_f = 0.49   (Carnahan-Starling)
    g0 = g0_CS(phi_f) (phi_c - phi_f) / (phi_c - phi)     phi >= phi_f         (Torquato 1995)

with phi_c = 0.64 (random close packing). g0 is continuous at phi_f by construction; dg0/dphi jumps
there (29.71 on the CS side, 37.94 on Torquato's); the kink is accepted (docs/vibrocell.md §3.2).

Cap. Torquato's branch is singular at phi_c, and Newton iterates (and the dense reference of docs/vibrocell.md §6.7,
phi ~ 0.637) get there. So the branch is evaluated at a smoothly capped fraction

    phi_eff = phi_cap - w softplus((phi_cap - phi) / w),     softplus(z) = ln(1 + e^z),

a smooth min(phi, phi_cap): phi_eff < phi_cap < phi_c for every phi (= phi_cap in floating point
once the softplus underflows, phi > phi_cap + 0.037), it increases strictly with phi, and g0 rises
monotonically to the finite plateau g0_T(phi_cap) = 170.7 for phi >> phi_cap. Defaults
phi_cap = 0.635 (the clip value of docs/vibrocell.md §3.2) and w = 1e-3: phi - phi_eff =
w ln(1 + exp(-(phi_cap - phi)/w)) changes g0 by (phi - phi_eff)/(phi_c - phi) relative: 8e-11 at
phi = 0.615, 1.5e-8 at 0.62, 3e-6 at 0.625, 7e-4 at 0.63; at phi_f it is zero in double precision
(e^-145), so g0 stays continuous there. Above ~0.63 the cap is a modelling choice: at phi = 0.637
g0 is 166 instead of 285. Pass ``cap=None`` for the plain (singular) Torquato branch.

All functions take UFL expressions or NumPy arrays (``fem_granular.ufl_ops``).
"""

from fem_granular import ufl_ops as ops

PHI_F = 0.49
"""Freezing fraction: Carnahan-Starling below, Torquato above."""
PHI_C = 0.64
"""Random close packing, where Torquato's g0 diverges."""
PHI_CAP = 0.635
"""Default cap: phi_eff never exceeds it (g0 <= 170.7)."""
CAP_WIDTH = 1e-3
"""Default width w of the smooth cap."""


def g0_carnahan_starling(phi):
    """(1 - phi/2) / (1 - phi)^3."""
    return (1 - phi / 2) / (1 - phi) ** 3


def dg0_carnahan_starling(phi):
    """d/dphi of Carnahan-Starling: (5 - 2 phi) / (2 (1 - phi)^4)."""
    return (5 - 2 * phi) / (2 * (1 - phi) ** 4)


G0_F = g0_carnahan_starling(PHI_F)
"""g0_CS(phi_f) = 5.691627...: Torquato's branch starts here."""


def g0_torquato(phi):
    """g0_CS(phi_f) (phi_c - phi_f) / (phi_c - phi), uncapped."""
    return G0_F * (PHI_C - PHI_F) / (PHI_C - phi)


def dg0_torquato(phi):
    """d/dphi of Torquato's branch, g0_T / (phi_c - phi)."""
    return G0_F * (PHI_C - PHI_F) / (PHI_C - phi) ** 2


def softplus(z):
    """ln(1 + e^z), written to overflow for no z: max(z, 0) + ln(1 + e^-|z|)."""
    return ops.maximum(z, 0.0) + ops.log(1 + ops.exp(-abs(z)))


def sigmoid(z):
    """1 / (1 + e^-z) = d softplus / dz, overflow-free."""
    return ops.exp(-softplus(-z))


def capped_fraction(phi, cap=PHI_CAP, width=CAP_WIDTH):
    """phi_eff = cap - width softplus((cap - phi)/width): a smooth min(phi, cap), always below cap."""
    return cap - width * softplus((cap - phi) / width)


def capped_fraction_slope(phi, cap=PHI_CAP, width=CAP_WIDTH):
    """d phi_eff / d phi = sigmoid((cap - phi)/width), in (0, 1)."""
    return sigmoid((cap - phi) / width)


def g0(phi, cap=PHI_CAP, width=CAP_WIDTH):
    """Radial distribution function: CS below phi_f, (capped) Torquato above; ``cap=None``: uncapped."""
    dense = phi if cap is None else capped_fraction(phi, cap, width)
    dilute = ops.minimum(phi, PHI_F)  # = phi wherever selected; keeps CS away from its pole at 1
    return ops.where_lt(phi, PHI_F, g0_carnahan_starling(dilute), g0_torquato(dense))


def dg0_dphi(phi, cap=PHI_CAP, width=CAP_WIDTH):
    """dg0/dphi of ``g0`` (same cap), one-sided at phi_f (the branch the point belongs to)."""
    if cap is None:
        dense = dg0_torquato(phi)
    else:
        dense = dg0_torquato(capped_fraction(phi, cap, width)) * capped_fraction_slope(phi, cap, width)
    return ops.where_lt(phi, PHI_F, dg0_carnahan_starling(ops.minimum(phi, PHI_F)), dense)
