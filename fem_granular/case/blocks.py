"""Case-file blocks shared by every scene: solver, output and logging settings."""

import types
import typing
from typing import Literal, Union

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, field_validator

from fem_granular.case import petsc_policy

PetscValue = Union[bool, int, float, str, None]


def key(default, description, unit=None, symbol=None, **constraints):
    """A documented case key: every key carries its meaning, unit and paper symbol."""
    extra = {}
    if unit is not None:
        extra["unit"] = unit
    if symbol is not None:
        extra["symbol"] = symbol
    text = description
    if unit is not None or symbol is not None:
        text += " [" + ", ".join(s for s in (f"symbol {symbol}" if symbol else "", f"unit {unit}" if unit else "") if s) + "]"
    return Field(default, description=text, json_schema_extra=extra or None, **constraints)


def _takes_bool(annotation):
    """Whether a field's annotation admits a boolean (bool itself, a Literal of one, Any, a free dict)."""
    if annotation is bool or annotation is typing.Any:
        return True
    origin = typing.get_origin(annotation)
    if origin is Literal:
        return any(isinstance(v, bool) for v in typing.get_args(annotation))
    if origin in (dict, Union, types.UnionType):
        return origin is dict or any(_takes_bool(a) for a in typing.get_args(annotation))
    return False


def _no_bool(value, annotation, where=""):
    """Refuse a boolean where a number (or a list of numbers) is expected: pydantic would read it as 0 or 1."""
    if isinstance(value, bool) and not _takes_bool(annotation):
        raise ValueError(f"{where}a boolean ({str(value).lower()}) where a number is expected")
    if isinstance(value, list) and typing.get_origin(annotation) is list:
        (item,) = typing.get_args(annotation) or (typing.Any,)
        for i, v in enumerate(value):
            _no_bool(v, item, f"item {i}: ")
    return value


class Strict(BaseModel):
    """Unknown keys are errors, values are validated on assignment too; numbers are finite and never
    booleans (YAML's true would otherwise be read as 1)."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True, allow_inf_nan=False)
    _origin: typing.Optional[dict] = PrivateAttr(default=None)
    """Where a case came from (``run.load``: the file or '(dict)', the overrides, the raw dict as given)."""

    @field_validator("*", mode="before")
    @classmethod
    def _numbers_are_not_booleans(cls, value, info):
        return _no_bool(value, cls.model_fields[info.field_name].annotation)


class SolverBlock(Strict):
    """Nonlinear solver settings (PETSc SNES)."""

    petsc_options: dict[str, PetscValue] = key(
        {}, "PETSc options merged over the scene's defaults (newtonls, bt line search, MUMPS LU), keys without "
        "prefix or leading dash, e.g. {snes_monitor: null, snes_max_it: 80}; only the solver families of "
        "docs/user_guide.md §5 (types from a fixed list, numbers, flags, monitors to the log), never code or files")

    @field_validator("petsc_options")
    @classmethod
    def _allowed_options(cls, options):
        return petsc_policy.check(options)


class OutputBlock(Strict):
    """What a run writes, and where."""

    directory: str = key("", "output folder; empty means results/<case file name>; --output overrides it")
    xdmf: bool = key(True, "write XDMF fields (P1) for ParaView")
    plots: bool = key(True, "write PNG plots")
    log_level: Literal["DEBUG", "INFO", "WARNING", "ERROR"] = key("INFO", "log level (DEBUG shows Newton residuals)")


RESULT_NEUTRAL = ("title", "output", "checkpoint")
"""Case keys (blocks) that never change a run's result: a restart or a kept sweep point may differ in them."""


class CheckpointBlock(Strict):
    """Checkpoints of a time-dependent run (DIR.partial/checkpoint/), resumed with ``run --restart DIR``."""

    every_steps: int = key(50, "write a checkpoint every this many accepted time steps (0: not by count)", "1", ge=0)
    every_seconds: float = key(300.0, "write a checkpoint once this much wall time has passed since the last one "
                               "(0: not by time)", "s", ge=0)
    keep: int = key(2, "checkpoints kept; older ones are deleted once a newer one is written", "1", ge=1, le=1000)
    stop_after_steps: int = key(0, "stop with a checkpoint (exit 4, resumable) after this many steps of this run "
                                "or restart (0: never)", "1", ge=0)
    stop_after_seconds: float = key(0.0, "stop with a checkpoint (exit 4, resumable) at the first step after this "
                                    "much wall time of this run or restart, e.g. below a batch job's limit "
                                    "(0: never)", "s", ge=0)
