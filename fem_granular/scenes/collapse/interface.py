"""The grain interface of a collapse: what the problem and the scene ask of it, and the two ways it is
held (``interface.method``): markers carrying the grain volume (markers.MarkerInterface) or a
conservative level set (levelset.ConservativeLevelSet). Both define the P1 indicator psi the forms see.
"""

from typing import Protocol

from fem_granular.scenes.collapse.levelset import ConservativeLevelSet
from fem_granular.scenes.collapse.markers import MarkerInterface


class Interface(Protocol):
    psi: object  # the P1 grain indicator (dolfinx.fem.Function), 1 in the grains, 0 outside

    def seed_column(self, a):
        """psi of the column [0, 1] x [0, a] at rest."""

    def advect(self, dt, speed_max, h_min, context=None):
        """psi^n -> psi^{n+1} with the velocity of the step just accepted."""

    def grain_thickness(self, sample):
        """(r, H) on every rank: the grain thickness per r; ``sample()`` gives psi's own (r, core) profile
        (called only by a representation that needs it)."""

    def fraction_beyond(self, front, r, smeared, weight):
        """The share of the grains beyond r = ``front`` (psi's smeared thickness profile given)."""

    def check(self, row, t, bounds):
        """Raise AdmissibilityError where this representation has failed (diagnostics ``row`` at time t,
        ``bounds`` the case's diagnostics block)."""

    def state(self):
        """What a restart needs, as a dict of arrays and numbers."""

    def restore(self, state):
        """Take back :meth:`state`."""


def make_interface(case, psi, velocity, geom, h_fine, petsc_options):
    """The case's interface, moved by ``velocity`` (the P2 velocity Function of the last accepted step,
    refreshed by the problem before every advect)."""
    settings = case.interface
    if settings.method == "markers":
        return MarkerInterface(psi, velocity, geom, settings, h_fine, width=case.box()[0])
    return ConservativeLevelSet(psi, velocity, geom, settings, h_fine, petsc_options=petsc_options)
