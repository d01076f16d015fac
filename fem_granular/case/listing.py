"""A scene's case keys as a readable table: `fem-granular schema SCENE`, and the manual's key tables.

One row per leaf key of the scene's schema: its dotted path, type, default, bounds, unit and what it
does, read from the pydantic models (the one place where keys live). The manual's tables are this
output between ``<!-- keys: SCENE -->`` and ``<!-- /keys -->`` (``scripts/key_tables.py`` writes them;
a test checks they are current), so they cannot drift from the code.
"""

import json
import re
import types
import typing

import annotated_types
from pydantic import BaseModel
from pydantic_core import PydanticUndefined

from fem_granular.case.loader import _submodel

_BOUNDS = ((annotated_types.Gt, "gt", "> {}"), (annotated_types.Ge, "ge", ">= {}"), (annotated_types.Lt, "lt", "< {}"),
           (annotated_types.Le, "le", "<= {}"), (annotated_types.MinLen, "min_length", "at least {} items"),
           (annotated_types.MaxLen, "max_length", "at most {} items"))


def _type_name(annotation):
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin is typing.Literal:
        return " / ".join(json.dumps(a) if isinstance(a, str) else str(a).lower() for a in args)
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_type_name(a) for a in args if a is not type(None)) + \
            (" or null" if type(None) in args else "")
    if origin is typing.Annotated:
        return _type_name(args[0])
    if origin is list:
        return f"list of {_type_name(args[0])}" if args else "list"
    if origin is dict:
        return "mapping"
    return getattr(annotation, "__name__", str(annotation))


def _bounds(field):
    parts = []
    for kind, attribute, text in _BOUNDS:
        for item in field.metadata:
            if isinstance(item, kind):
                parts.append(text.format(_number(getattr(item, attribute))))
    for arg in typing.get_args(field.annotation):  # bounds inside a union member (Annotated[float, Field(gt=0)])
        for item in getattr(arg, "__metadata__", ()):
            for inner in getattr(item, "metadata", [item]):
                for kind, attribute, text in _BOUNDS:
                    if isinstance(inner, kind):
                        parts.append(text.format(_number(getattr(inner, attribute))))
    return ", ".join(parts)


def _number(value):
    return f"{value:g}" if isinstance(value, float) else str(value)


def _default(field):
    value = field.default
    if value is PydanticUndefined:
        return "(required)"
    if isinstance(value, BaseModel):
        return ""
    if isinstance(value, float):
        return _number(value)
    if isinstance(value, str):
        return json.dumps(value)
    return json.dumps(value, default=str)


def _help(field):
    """The description without the trailing '[symbol ..., unit ...]' (own columns here)."""
    return re.sub(r"\s*\[(symbol [^\]]*|unit [^\]]*)\]$", "", field.description or "")


def key_rows(model, prefix=""):
    """[{key, type, default, bounds, unit, symbol, help}] of every leaf of ``model``, in schema order."""
    rows = []
    for name, field in model.model_fields.items():
        path = f"{prefix}{name}"
        sub = _submodel(field.annotation)
        if sub is not None and not (typing.get_origin(field.annotation) is list):
            rows += key_rows(sub, path + ".")
            continue
        extra = field.json_schema_extra or {}
        rows.append({"key": path, "type": _type_name(field.annotation), "default": _default(field),
                     "bounds": _bounds(field), "unit": extra.get("unit", ""), "symbol": extra.get("symbol", ""),
                     "help": _help(field)})
    return rows


def markdown_table(model):
    """The keys of ``model`` as a Markdown table (the manual's)."""
    lines = ["| key | type | default | bounds | unit | meaning |", "|---|---|---|---|---|---|"]
    for r in key_rows(model):
        meaning = (f"{r['symbol']}: " if r["symbol"] else "") + r["help"]
        cells = [f"`{r['key']}`", r["type"], f"`{r['default']}`" if r["default"] else "", r["bounds"], r["unit"],
                 meaning]
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines)


def text_listing(model, width=110):
    """The keys as aligned text for a terminal: key, type, default and bounds on one line, the meaning
    wrapped below."""
    import textwrap

    out = []
    for r in key_rows(model):
        head = f"{r['key']}  ({r['type']}; default {r['default'] or '-'}" + (f"; {r['bounds']}" if r["bounds"] else "") \
            + (f"; unit {r['unit']}" if r["unit"] else "") + (f"; symbol {r['symbol']}" if r["symbol"] else "") + ")"
        out.append(head)
        out += textwrap.wrap(r["help"], width, initial_indent="    ", subsequent_indent="    ")
    return "\n".join(out)


MARKER = re.compile(r"(<!-- keys: (?P<scene>[a-z_]+) [^>]*-->\n)(?P<body>.*?)(<!-- /keys -->)", re.S)


def refresh(text, models):
    """``text`` (a chapter of the manual) with every block between ``<!-- keys: SCENE ... -->`` and
    ``<!-- /keys -->`` replaced by that scene's current :func:`markdown_table` (``models``: scene -> model)."""
    return MARKER.sub(lambda m: m.group(1) + "\n" + markdown_table(models[m.group("scene")]) + "\n\n" + m.group(4), text)
