"""One sub-package per scene, and the registry every consumer reads the scenes from.

A scene is a sub-package with three modules: ``case`` (its schema, a pydantic model ``Case`` whose
``scene`` field is the scene's name and which holds the shared ``solver`` and ``output`` blocks of
``case.blocks``: ``run.run_case`` reads them), ``size`` (``estimate_size(case)``: cells, dofs and the keys
that set them, from the case alone, for the size guard) and ``scene`` (``run(case, run_dir) -> dict``
of scalar results, writing its fields and tables through ``run_dir``). Optional: a bench module
``fem_granular.bench.<name>`` and a stability map ``fem_granular.stability.<name>``, each with
``run(out_dir, quick, log)``. Adding a scene is the sub-package and one :func:`register` line below.
"""

import importlib
from dataclasses import dataclass


@dataclass(frozen=True)
class Scene:
    """One scene of the registry (modules are imported only when asked for: they pull in dolfinx)."""

    name: str
    summary: str
    package: str
    bench: bool = False
    stability: bool = False
    memory: tuple = (200e6, 1400.0, 1.1)
    """Peak resident bytes of a run on the LU path, base per rank + c dofs^alpha (measured per scene;
    ``case.size`` explains the fit)."""

    def case_model(self):
        """The scene's case schema (a pydantic model)."""
        return importlib.import_module(f"{self.package}.case").Case

    def estimate_size(self, case):
        """{'cells', 'dofs', 'keys'} of a case of this scene, without building a mesh."""
        return importlib.import_module(f"{self.package}.size").estimate_size(case)

    def run(self, case, run_dir):
        """Run a validated case of this scene into ``run_dir``; returns its scalar results."""
        return importlib.import_module(f"{self.package}.scene").run(case, run_dir)


SCENES = {}
"""name -> Scene, in registration order."""


def register(scene):
    """Add ``scene`` to the registry (a name registered twice is a mistake)."""
    if scene.name in SCENES:
        raise ValueError(f"scene {scene.name!r} is registered already")
    SCENES[scene.name] = scene
    return scene


def unregister(name):
    """Remove a scene (tests register throwaway scenes)."""
    SCENES.pop(name)


def lookup(table, name, what):
    """table[name] of a registry, or a KeyError naming ``what`` was asked for and the known names."""
    try:
        return table[name]
    except KeyError:
        raise KeyError(f"unknown {what} {name!r}; known: {', '.join(table)}") from None


def get(name):
    """SCENES[name], or a KeyError listing the known names."""
    return lookup(SCENES, name, "scene")


def with_bench():
    return [name for name, scene in SCENES.items() if scene.bench]


def with_stability():
    return [name for name, scene in SCENES.items() if scene.stability]


register(Scene("incline", "dense granular flow down an inclined moving plane, 1D across the layer (Fang)",
               "fem_granular.scenes.incline", bench=True, stability=True, memory=(173e6, 1310.0, 1.0)))
register(Scene("vibrocell", "granular gas in a vibrated 2D cell (Jenkins-Richman, Garzo-Dufty, Brey)",
               "fem_granular.scenes.vibrocell", bench=True, stability=True, memory=(185e6, 1320.0, 1.1)))
register(Scene("collapse", "axisymmetric granular column collapse with a regularised mu(I) rheology",
               "fem_granular.scenes.collapse", bench=True, stability=True, memory=(210e6, 865.0, 1.1)))
