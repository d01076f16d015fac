"""1D depth-averaged (Savage-Hutter / Saint-Venant) collapse, radial or planar, with the same mu(I).

Dimensionless (lengths r0, g = 1). With w = r (radial) or 1 (planar), h the thickness and q = h u:

    d_t (w h) + d_r (w q)                  = 0
    d_t (w q) + d_r (w (q^2/h + h^2/2))    = (w' h^2/2) - w mu(I) h sgn(u)

the basal friction of a Bagnold profile, with the depth-averaged inertial number
I = (5/2) d* |u| / (h sqrt(phi h)) (Pouliquen & Forterre 2002; the profile of docs/collapse.md §6.1, T1, has
mean velocity 3/5 of its surface value). Finite volumes: MUSCL (minmod) reconstruction of (h, u)
with a hydrostatic reconstruction at wet/dry fronts, Rusanov fluxes, Heun in time, then an
implicit friction step that stops a cell when |q| <= dt mu h (Mangeney-Castelnau et al. 2005).
Stops when the kinetic energy falls below ``arrest_energy`` E_p(0), as the 2D solver does.
"""

import math

import numpy as np

from fem_granular.errors import AdmissibilityError
from fem_granular.scenes.collapse.case import default_t_end, lube_runout
from fem_granular.scenes.collapse.deposit import front_radius
from fem_granular.scenes.collapse.rheology import friction, parameter_values, parameters

DRY = 1e-8


WALL_CELLS = 10
"""Grains in the last this many cells end the run (BoxTooSmall)."""


class BoxTooSmall(AdmissibilityError):
    """The grains reached the model's far wall: its runout would be the box's, not the flow's (exit 3)."""


def _minmod(a, b):
    return np.where(a * b > 0, np.sign(a) * np.minimum(np.abs(a), np.abs(b)), 0.0)


class DepthAveraged:
    def __init__(self, a, law, geometry="axisymmetric", width=None, cells=None, friction=True, cfl=0.4,
                 resolution=200):
        """``law``: the rheology's parameter set (``rheology.parameters``: law, mu_s, mu_2, I_0, d_star, phi)."""
        self.a = a
        self.law = law
        self.d_star, self.phi = law.d_star, law.phi
        self.radial = geometry == "axisymmetric"
        self.width = width or default_width(a, geometry)
        n = cells or int(resolution * self.width)
        self.edges = np.linspace(0.0, self.width, n + 1)
        self.r = 0.5 * (self.edges[1:] + self.edges[:-1])
        self.dr = self.edges[1] - self.edges[0]
        self.w_face = self.edges if self.radial else np.ones_like(self.edges)
        self.w_cell = self.r if self.radial else np.ones_like(self.r)
        self.friction = friction
        self.cfl = cfl
        self.h = np.where(self.r < 1.0, a, 0.0)
        self.q = np.zeros_like(self.h)
        self.t = 0.0
        self.Ep0 = self.potential()

    def potential(self):
        return float(np.sum(0.5 * self.h ** 2 * self.w_cell) * self.dr)

    def kinetic(self):
        u = np.where(self.h > DRY, self.q / np.maximum(self.h, DRY), 0.0)
        return float(np.sum(0.5 * self.h * u * u * self.w_cell) * self.dr)

    def volume(self):
        return float(np.sum(self.h * self.w_cell) * self.dr)

    def _rhs(self, h, q):
        """-(1/w)(d_r(w F)) + geometric source, per cell."""
        u = np.where(h > DRY, q / np.maximum(h, DRY), 0.0)
        # ghost cells: symmetry at r = 0 (u odd), a wall at the far end
        hg = np.concatenate([[h[1], h[0]], h, [h[-1], h[-2]]])
        ug = np.concatenate([[-u[1], -u[0]], u, [-u[-1], -u[-2]]])
        dh = _minmod(hg[1:-1] - hg[:-2], hg[2:] - hg[1:-1])
        du = _minmod(ug[1:-1] - ug[:-2], ug[2:] - ug[1:-1])
        hc, uc = hg[1:-1], ug[1:-1]
        hL, hR = (hc + 0.5 * dh)[:-1], (hc - 0.5 * dh)[1:]  # left/right states at the n + 1 faces
        uL, uR = (uc + 0.5 * du)[:-1], (uc - 0.5 * du)[1:]
        hL, hR = np.maximum(hL, 0.0), np.maximum(hR, 0.0)
        qL, qR = hL * uL, hR * uR
        speed = np.maximum(np.abs(uL) + np.sqrt(hL), np.abs(uR) + np.sqrt(hR))
        f_h = 0.5 * (qL + qR) - 0.5 * speed * (hR - hL)
        f_q = 0.5 * (qL * uL + 0.5 * hL ** 2 + qR * uR + 0.5 * hR ** 2) - 0.5 * speed * (qR - qL)
        f_h[0] = f_h[-1] = 0.0  # no flux through the axis or the wall
        f_q[0] = 0.5 * hL[0] ** 2 if not self.radial else 0.0
        f_q[-1] = 0.5 * h[-1] ** 2
        wf = self.w_face
        dh_dt = -(wf[1:] * f_h[1:] - wf[:-1] * f_h[:-1]) / (self.dr * self.w_cell)
        source = 0.5 * h ** 2 * (wf[1:] - wf[:-1]) / self.dr  # w' h^2/2 (0 in planar flow)
        dq_dt = (-(wf[1:] * f_q[1:] - wf[:-1] * f_q[:-1]) / self.dr + source) / self.w_cell
        return dh_dt, dq_dt, float(speed.max())

    def _friction(self, dt):
        h, q = self.h, self.q
        wet = h > DRY
        u = np.where(wet, q / np.maximum(h, DRY), 0.0)
        I = 2.5 * self.d_star * np.abs(u) / (np.maximum(h, DRY) * np.sqrt(self.phi * np.maximum(h, DRY)))
        mu = self.mu_of_I(I)
        drag = dt * mu * h
        self.q = np.where(np.abs(q) <= drag, 0.0, q - np.sign(q) * drag)
        self.q[~wet] = 0.0

    def mu_of_I(self, I):
        """The basal friction mu(I) of the case's law."""
        return friction(I, self.law)

    def step(self, dt_limit=math.inf):
        dh1, dq1, speed = self._rhs(self.h, self.q)
        dt = min(self.cfl * self.dr / max(speed, 1e-12), dt_limit)
        h1 = np.maximum(self.h + dt * dh1, 0.0)
        q1 = self.q + dt * dq1
        dh2, dq2, _ = self._rhs(h1, q1)
        self.h = np.maximum(0.5 * (self.h + h1 + dt * dh2), 0.0)
        self.q = 0.5 * (self.q + q1 + dt * dq2)
        self.q[self.h <= DRY] = 0.0
        if self.friction:
            self._friction(dt)
        self.t += dt
        return dt

    def front(self, threshold):
        return front_radius(self.r, self.h, threshold, beyond=self.edges[-1])

    def run(self, t_end=None, arrest_energy=1e-4, arrest_after=0.5, front_thickness=None, max_steps=10 ** 6):
        """March to arrest (or ``t_end``); returns the summary scalars and the final profile."""
        t_end = t_end or default_t_end(self.a)
        threshold = (front_thickness or 1.0) * self.d_star
        v0 = self.volume()
        t_stop = None
        steps = 0
        history = {"t": [], "front": [], "Ek": []}
        while self.t < t_end * (1 - 1e-12) and steps < max_steps:
            self.step(t_end - self.t)
            steps += 1
            if np.any(self.h[-WALL_CELLS:] > DRY):
                raise BoxTooSmall(f"the depth-averaged pile reached its far wall (width {self.width:g} r0) at t = "
                                  f"{self.t:.3g}")
            Ek = self.kinetic() / self.Ep0
            history["t"].append(self.t)
            history["front"].append(self.front(threshold))
            history["Ek"].append(Ek)
            if self.t > arrest_after and Ek < arrest_energy:
                t_stop = self.t
                break
        return {"runout": self.front(threshold) - 1.0, "final_height": float(self.h.max()), "t_stop": t_stop,
                "mass_drift": self.volume() / v0 - 1.0, "steps": steps, "cells": len(self.r),
                "r": self.r, "h": self.h.copy(), "history": history}


def default_width(a, geometry="axisymmetric"):
    """The model's own box, in r0: the column, 2.5 times Lube's runout and one r0 more."""
    return 1.0 + 2.5 * lube_runout(a, geometry) + 1.0


def from_case(case, cells_per_r0=200, width=None):
    """The depth-averaged model of a collapse case (same grains, column, friction law and front definition).
    Raises ValueError for a case with physics it does not hold (Case.depth_averaged_lacks)."""
    lacks = case.depth_averaged_lacks()
    if lacks:
        raise ValueError(f"the depth-averaged model does not hold {lacks}")
    ph = case.physics
    return DepthAveraged(ph.aspect_ratio, parameters(**parameter_values(ph)), ph.geometry, width=width,
                         resolution=cells_per_r0)


def ritter(x, t, h0=1.0):
    """Exact dam break on a dry frictionless bed (planar, g = 1, dam at x = 0, reservoir x < 0)."""
    c0 = math.sqrt(h0)
    xi = np.asarray(x, dtype=float) / t
    return np.where(xi <= -c0, h0, np.where(xi >= 2 * c0, 0.0, (2 * c0 - xi) ** 2 / 9.0))
