"""The minimal scene's size: its cells and P1 dofs."""


def estimate_size(case):
    return {"cells": case.mesh.cells, "dofs": case.mesh.cells + 1, "keys": {"mesh.cells": case.mesh.cells}}
