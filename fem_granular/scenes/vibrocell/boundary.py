"""Energy fluxes through the boundaries (docs/vibrocell.md §3.7), outward normal n, q.n the outgoing flux.

Pure functions of UFL expressions or NumPy arrays (``sqrt`` via ``x ** 0.5``).
"""

import math

SQRT_2PI = math.sqrt(2 * math.pi)


def vibrating_base_input(p, phi, Theta, V, e_b, contact_density="pressure", factor=1.0):
    """J_in = n_c sqrt(Theta/(2 pi)) [(1 + e_b)(1 + 3 e_b) V^2/2 - (1 - e_b^2) Theta]  (docs/vibrocell.md §3.7).

    n_c is the contact density: p/Theta (dense, default) or phi (strictly dilute). At e_b = 1 the
    base is a pure source 2 n_c V^2 sqrt(2 Theta/pi); at e_b < 1 a thermostat at
    Theta_b = (1 + 3 e_b) V^2 / (2 (1 - e_b)). ``factor`` is the calibration prefactor.
    """
    n_c = p / Theta if contact_density == "pressure" else phi
    return factor * n_c * Theta**0.5 / SQRT_2PI * ((1 + e_b) * (1 + 3 * e_b) * V * V / 2 - (1 - e_b * e_b) * Theta)


def seed_literal_base_input(p, Theta, e_b):
    """The seed's Eq. 11: the wall-loss formula of Eqs. 12-13 with its sign flipped (no V; 0 at e_b = 1)."""
    return p * (2 * Theta / math.pi) ** 0.5 * (1 - e_b)


def wall_loss(p, Theta, e_w, form="seed"):
    """D_w, the energy flux into a dissipative wall: seed Eqs. 12-13 p sqrt(2 Theta/pi)(1 - e_w),
    or the dilute Maxwellian p sqrt(Theta/(2 pi))(1 - e_w^2). Zero for an elastic wall."""
    if form == "seed":
        return p * (2 * Theta / math.pi) ** 0.5 * (1 - e_w)
    return p * Theta**0.5 / SQRT_2PI * (1 - e_w * e_w)
