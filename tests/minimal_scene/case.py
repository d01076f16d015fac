"""The minimal scene's schema: -u'' = f on (0, 1), u(0) = u(1) = 0, with f = pi^2 sin(pi x)."""

from typing import Literal

from fem_granular.case.blocks import OutputBlock, SolverBlock, Strict, key


class Mesh(Strict):
    cells: int = key(16, "cells of the interval", "1", ge=2, le=100000)


class Case(Strict):
    scene: Literal["minimal"] = key("minimal", "the scene")
    title: str = key("", "free text")
    mesh: Mesh = Mesh()
    solver: SolverBlock = SolverBlock()
    output: OutputBlock = OutputBlock()
