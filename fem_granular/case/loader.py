"""Load a YAML case, apply overrides, validate it against its scene's schema.

Every problem becomes one :class:`CaseError` naming the key, the value and what is allowed.
"""

import copy
import os
import re
import stat
import typing
from pathlib import Path

import pydantic
import yaml
from pydantic import BaseModel

from fem_granular.scenes import SCENES


class CaseError(ValueError):
    """A bad case file or override (the CLI exits with code 2)."""


MAX_CASE_BYTES = 1 << 20
"""A case file is a page of settings; anything larger is refused before it is parsed."""
MAX_NODES = 100_000
"""Values (mappings, lists, scalars) a case may hold once YAML aliases are expanded."""


class _UniqueKeyLoader(yaml.SafeLoader):
    """YAML's safe loader, but a key given twice in one mapping is an error (PyYAML keeps the last)."""

    def construct_mapping(self, node, deep=False):
        seen = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                hash(key)
            except TypeError:
                raise yaml.constructor.ConstructorError(None, None, f"a mapping key must be a scalar, got {key!r}",
                                                        key_node.start_mark) from None
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"key {key!r} appears twice (first at line {seen[key].line + 1})", key_node.start_mark)
            seen[key] = key_node.start_mark
        return super().construct_mapping(node, deep)


def _parse_yaml(text):
    """YAML text -> data; duplicate keys, too many values and too deep nesting are YAMLErrors."""
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)
    except RecursionError:
        raise yaml.YAMLError("nested too deeply") from None
    budget = [MAX_NODES]

    def count(value, depth=0):
        budget[0] -= 1
        if budget[0] < 0 or depth > 50:
            raise yaml.YAMLError(f"more than {MAX_NODES} values or deeper than 50 levels (YAML aliases included)")
        if isinstance(value, dict):
            for k, v in value.items():
                count(k, depth + 1)
                count(v, depth + 1)
        elif isinstance(value, list):
            for v in value:
                count(v, depth + 1)

    count(data)
    return data


def scene_models():
    """scene name -> its pydantic case model."""
    return {name: scene.case_model() for name, scene in SCENES.items()}


def _model_of(scene):
    if not isinstance(scene, str) or scene not in SCENES:
        raise CaseError(f"scene = {scene!r}: unknown scene; allowed: {', '.join(sorted(SCENES))}")
    return SCENES[scene].case_model()


def _submodel(annotation):
    """The BaseModel inside an annotation such as ``Block``, ``Block | None`` or ``Optional[Block]``."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in typing.get_args(annotation):
        found = _submodel(arg)
        if found is not None:
            return found
    return None


def _leaf_paths(model, prefix=()):
    for name, field in model.model_fields.items():
        sub = _submodel(field.annotation)
        path = prefix + (name,)
        if sub is not None:
            yield from _leaf_paths(sub, path)
        else:
            yield path


def _block_paths(model, prefix=()):
    for name, field in model.model_fields.items():
        sub = _submodel(field.annotation)
        if sub is not None:
            yield prefix + (name,), sub
            yield from _block_paths(sub, prefix + (name,))


def resolve_key(scene, key):
    """A dotted path, or a bare key name that names exactly one leaf of the scene's schema."""
    model = _model_of(scene)
    paths = [".".join(p) for p in _leaf_paths(model)]
    for block, sub in _block_paths(model):
        bare_leaf = "." not in key and any(p.split(".")[-1] == key for p in paths)
        if key in (".".join(block), block[-1]) and key not in paths and not bare_leaf:
            inner = ", ".join(f"{'.'.join(block)}.{name}" for name in sub.model_fields)
            raise CaseError(f"{key}: a block of settings, not a value; set one of its keys: {inner}")
    if "." in key:
        # a dotted path may also go inside free-form dicts (solver.petsc_options.snes_monitor)
        if key in paths or any(key.startswith(p + ".") for p in paths) or any(p.startswith(key + ".") for p in paths):
            return key
        raise CaseError(f"{key}: no such key in a '{scene}' case; keys: {', '.join(paths)}")
    matches = [p for p in paths if p.split(".")[-1] == key]
    if len(matches) == 1:
        return matches[0]
    if not matches:
        raise CaseError(f"{key}: no such key in a '{scene}' case; keys: {', '.join(paths)}")
    raise CaseError(f"{key}: ambiguous bare key, use a dotted path: {', '.join(matches)}")


def _yaml_problem(error):
    """One line: what the YAML parser found, and where."""
    mark = getattr(error, "problem_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    return f"{getattr(error, 'problem', None) or str(error) or 'parse error'}{where}"


def parse_value(text):
    """--set values are YAML scalars or lists: 0.9, true, first_order, [1, 2]."""
    try:
        return _parse_yaml(text)
    except yaml.YAMLError as error:
        raise CaseError(f"value {text!r}: not valid YAML ({_yaml_problem(error)})") from None


def apply_override(raw, assignment):
    """Apply ``KEY=VALUE`` to the raw case dict (in place); KEY dotted or bare."""
    if "=" not in assignment:
        raise CaseError(f"--set {assignment!r}: expected KEY=VALUE")
    key, text = assignment.split("=", 1)
    scene = raw.get("scene")
    path = resolve_key(scene, key.strip()).split(".")
    node = raw
    for part in path[:-1]:
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        if not isinstance(child, dict):
            raise CaseError(f"{'.'.join(path)}: {part} is not a block")
        node = child
    node[path[-1]] = parse_value(text)
    return raw


_FIELD = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_TYPE_TAGS = {"float", "int", "str", "bool", "none", "list", "dict"}


def _field_loc(loc):
    """The location without pydantic's union-member tags ('constrained-float', "literal['auto']")."""
    return tuple(p for p in loc if isinstance(p, int) or (_FIELD.match(p) and p not in _TYPE_TAGS))


def _describe(error, raw):
    loc = ".".join(str(p) for p in error["loc"])
    kind = error["type"]
    value = error.get("input")
    if kind == "extra_forbidden":
        parent = _model_at(raw, error["loc"][:-1])
        allowed = ", ".join(parent.model_fields) if parent is not None else "see 'fem-granular schema'"
        return f"{loc}: unknown key (value {value!r}); allowed keys here: {allowed}"
    if kind == "missing":
        return f"{loc}: required key is missing"
    message = error["msg"]
    if message.startswith("Value error, "):
        message = message[len("Value error, "):]
    if isinstance(value, dict):  # a cross-field check on a whole block: the message names the keys
        return f"{loc}: {message}" if loc else message
    return f"{loc} = {value!r}: {message}"


_current_scene = {"model": None}


def _model_at(raw, loc):
    model = _current_scene["model"]
    for part in loc:
        if model is None or part not in model.model_fields:
            return None
        model = _submodel(model.model_fields[part].annotation)
    return model


def validate_case(raw, source="case"):
    """Validate a raw dict against its scene's schema; returns the case model."""
    if not isinstance(raw, dict):
        raise CaseError(f"{source}: a case file must be a YAML mapping, got {type(raw).__name__}")
    if "scene" not in raw:
        raise CaseError(f"{source}: scene: required key is missing; allowed: {', '.join(sorted(SCENES))}")
    model = _model_of(raw["scene"])
    _current_scene["model"] = model
    try:
        return model.model_validate(raw)
    except pydantic.ValidationError as error:
        grouped = {}  # one message per key: a union's alternatives joined by "or"
        for e in error.errors():
            grouped.setdefault(_field_loc(e["loc"]), []).append(e)
        lines = []
        for loc, errors in grouped.items():
            first = _describe({**errors[0], "loc": loc}, raw)
            others = [e["msg"].removeprefix("Value error, ") for e in errors[1:]]
            lines.append(first + "".join(f", or {m[0].lower()}{m[1:]}" for m in others))
        more = f" (and {len(lines) - 1} more: {'; '.join(lines[1:])})" if len(lines) > 1 else ""
        raise CaseError(f"{source}: {lines[0]}{more}") from None


def load_case(path, overrides=()):
    """Read, override and validate a case file. Returns (case, raw dict as resolved)."""
    path = Path(path)
    try:
        kind = os.stat(path).st_mode
        if not stat.S_ISREG(kind):  # a FIFO would block the open, a device never end
            what = "a folder" if stat.S_ISDIR(kind) else "a FIFO" if stat.S_ISFIFO(kind) else "not a regular file"
            raise CaseError(f"{path}: the case file is {what}; give a YAML file")
        with open(path, "rb") as handle:
            data = handle.read(MAX_CASE_BYTES + 1)
    except OSError as error:
        raise CaseError(f"{path}: cannot read the case file ({error.strerror})") from None
    if len(data) > MAX_CASE_BYTES:
        raise CaseError(f"{path}: more than {MAX_CASE_BYTES} bytes; a case file is at most that")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise CaseError(f"{path}: not UTF-8 text (byte 0x{data[error.start]:02x} at offset {error.start}); save "
                        "the case file as UTF-8") from None
    try:
        raw = _parse_yaml(text)
    except yaml.YAMLError as error:
        raise CaseError(f"{path}: not valid YAML ({_yaml_problem(error)})") from None
    if not isinstance(raw, dict):
        raise CaseError(f"{path}: a case file must be a YAML mapping")
    return case_from_dict(raw, overrides, source=str(path))


def case_from_dict(raw, overrides=(), source="case dict"):
    """Override (``KEY=VALUE`` strings) and validate a case given as a dict, which is left unchanged.
    Returns (case, the raw dict as resolved)."""
    raw = copy.deepcopy(raw)
    for assignment in overrides:
        apply_override(raw, assignment)
    return validate_case(raw, source=source), raw
