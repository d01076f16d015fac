"""Property-based fuzzing of the CLI contract (hypothesis), from the bundled cases.

The contract: exit 0 success; 2 a bad case file, key, value or output path: exactly one stderr line
starting "fem-granular: error:" and nothing written (neither DIR nor DIR.partial); 3 a failed solve or a
non-finite/inadmissible result: DIR.partial with FAILED.txt, never a DIR that looks complete; never a
traceback, never a hang, never a file touched outside the output folder.

Every example runs the CLI in a fresh directory (its cwd) holding the case file and a sentinel folder;
the directory tree (names, sizes, mtimes) is compared before and after. Most examples go through
``validate`` (no solve), called in this process (``cli.main``, its stdout and stderr captured);
``run`` gets the values that must be refused before any work, and the incline (1-3 s a solve) a few
runs that really solve, each as a subprocess: a timeout is a hang, and every subprocess runs under
an address-space limit so that a case wrongly accepted cannot exhaust the machine's memory.
"""

# The dolfinx wheel needs libmpi loaded by mpi4py before dolfinx or petsc4py is imported.
from mpi4py import MPI  # noqa: F401

import contextlib
import copy
import functools
import io
import json
import math
import os
import resource
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import types
import typing
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, note, settings
from hypothesis import strategies as st

from conftest import CASES, ROOT, _mpirun_prefix, without_launcher_report

from fem_granular.case import scene_models
from fem_granular.case.loader import _submodel

PREFIX = "fem-granular: error:"
VALIDATE_TIMEOUT = 60  # s: validate never solves
REFUSE_TIMEOUT = 60  # s: a run that must be refused before any work
SOLVE_TIMEOUT = 120  # s: an incline run that really solves (1-3 s)
MPI_TIMEOUT = 120  # s
MEMORY_LIMIT = 6 * 2**30  # bytes of address space per process (a normal incline run needs < 2 GB)

BASES = {
    "incline": CASES / "incline" / "single_first_order.yaml",
    "vibrocell": CASES / "vibrocell" / "column_V3_gd.yaml",
    "collapse": CASES / "collapse" / "a1.yaml",
}
BASE_TEXT = {scene: path.read_text() for scene, path in BASES.items()}
BASE_RAW = {scene: yaml.safe_load(text) for scene, text in BASE_TEXT.items()}
CHEAP = ("incline", "vibrocell")  # scenes whose full run takes seconds (a wrongly accepted value then fails fast)


def fuzz_settings(n, **extra):
    return settings(max_examples=n, deadline=None, derandomize=True, database=None, print_blob=False,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                           HealthCheck.filter_too_much, HealthCheck.data_too_large], **extra)


# ---------------------------------------------------------------------------------------------
# The schema's leaves, from the scene models: dotted path -> (kinds, nullable)

def _kinds(annotation):
    args = typing.get_args(annotation)
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        alternatives = [a for a in args if a is not type(None)]
        nullable = len(alternatives) < len(args)
    else:
        alternatives, nullable = [annotation], False
    kinds = set()
    for a in alternatives:
        origin = typing.get_origin(a)
        if a is bool:
            kinds.add("bool")
        elif a is int:
            kinds.add("integer")
        elif a is float:
            kinds.add("number")
        elif a is str:
            kinds.add("str")
        elif origin is typing.Literal:
            kinds.add("literal")
        elif origin is list:
            kinds.add("float_list" if typing.get_args(a) == (float,) else "list")
        elif origin is dict:
            kinds.add("dict")
        else:
            kinds.add("other")
    return frozenset(kinds), nullable


def _leaves(model, prefix=()):
    for name, field in model.model_fields.items():
        sub = _submodel(field.annotation)
        if sub is not None:
            yield from _leaves(sub, prefix + (name,))
        else:
            yield ".".join(prefix + (name,)), _kinds(field.annotation)


def _blocks(model, prefix=()):
    yield ".".join(prefix), model
    for name, field in model.model_fields.items():
        sub = _submodel(field.annotation)
        if sub is not None:
            yield from _blocks(sub, prefix + (name,))


MODELS = scene_models()
LEAVES = {scene: dict(_leaves(model)) for scene, model in MODELS.items()}
BLOCKS = {scene: dict(_blocks(model)) for scene, model in MODELS.items()}
SCALAR_KINDS = {"bool", "integer", "number", "str", "literal"}


def is_numeric(kinds):
    return bool(kinds & {"number", "integer"}) and "str" not in kinds and kinds <= {"number", "integer", "literal"}


def is_scalar(kinds):
    return kinds <= SCALAR_KINDS


def is_size_key(path, kinds):
    """Integer keys that size the mesh or the marker/cell count."""
    last = path.split(".")[-1]
    return "integer" in kinds and ("cells" in last or last == "markers_per_cell")


# ---------------------------------------------------------------------------------------------
# Values, as YAML source text (the same text goes into --set KEY=TEXT or into the case file)

NONFINITE = ["nan", "NaN", ".nan", ".NaN", ".NAN", "inf", "-inf", "+inf", "Infinity", "-Infinity", ".inf",
             "-.inf", "+.inf", ".Inf", "-.Inf", ".INF", "1e999", "-1e999", "1.0e+999", "-1.0e+999"]
BOOLS = ["true", "false", "True", "FALSE", "yes", "no", "on", "off", "Yes", "OFF"]
HUGE = ["1.0e+300", "-1.0e+300", "1e300", "1.0e+30", "1000000000", "1.0e+9", "-1000000000", "9" * 30,
        "1" + "0" * 400, "1.7976931348623157e+308"]
SMALL = ["0", "0.0", "-0.0", "-1", "-5", "-1.0e-300", "1.0e-300", "5e-324"]
CONTAINERS = ["[]", "{}", "[1, 2]", "[0.9]", "{a: 1}", "[[[[[]]]]]", "{x: {y: {z: [1, {w: 2}]}}}", "[.nan]",
              "[0.9, .inf]"]
NULLS = ["~", "null", "Null"]
TAGS = ["!!python/object/apply:os.system ['echo pwned > pwned.txt']", "!!python/name:os.system",
        "!!python/tuple [1, 2]", "!!set {a, b}", "!!omap [a: 1]"]


def _number(text):
    try:
        value = yaml.safe_load(text)
        return float(value) if not isinstance(value, bool) else None
    except (ValueError, TypeError, OverflowError, yaml.YAMLError):
        return None


_junk_leaf = (st.none() | st.booleans() | st.integers() | st.floats(allow_nan=True, allow_infinity=True)
              | st.text(max_size=6))
JUNK = st.recursive(_junk_leaf, lambda inner: st.lists(inner, max_size=3)
                    | st.dictionaries(st.text(max_size=6), inner, max_size=3), max_leaves=15)
UNICODE = st.text(alphabet=st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=16)


def flow(value):
    """One-line YAML flow text of a container."""
    return yaml.safe_dump(value, default_flow_style=True, allow_unicode=True, width=10**9).strip()


@st.composite
def value_for(draw, path, kinds, nullable):
    """(YAML text, must the CLI refuse it?, label) for one leaf."""
    cls = draw(st.sampled_from(["nonfinite", "bool", "huge", "small", "container", "null", "tag", "unicode",
                                "junk"]))
    if cls == "nonfinite":
        text = draw(st.sampled_from(NONFINITE))
        if "float_list" in kinds:
            text = f"[0.9, 0.0, {text}]"
            return text, True, "non-finite number in a list of numbers"
        return text, is_numeric(kinds), "non-finite number"
    if cls == "bool":
        return draw(st.sampled_from(BOOLS)), is_numeric(kinds), "boolean for a number"
    if cls == "huge":
        text = draw(st.sampled_from(HUGE))
        value = _number(text)
        must = is_size_key(path, kinds) and value is not None and value >= 1e9
        return text, must, "huge mesh size" if must else "huge number"
    if cls == "small":
        return draw(st.sampled_from(SMALL)), False, "zero/negative/tiny number"
    if cls == "container":
        return draw(st.sampled_from(CONTAINERS)), is_scalar(kinds), "container for a scalar"
    if cls == "null":
        return draw(st.sampled_from(NULLS)), is_scalar(kinds) and not nullable, "null for a required scalar"
    if cls == "tag":
        return draw(st.sampled_from(TAGS)), True, "python/unsafe YAML tag"
    if cls == "unicode":
        return json.dumps(draw(UNICODE)), False, "unicode string"
    junk = draw(st.one_of(st.lists(JUNK, min_size=1, max_size=3), st.dictionaries(st.text(max_size=6), JUNK,
                                                                                   min_size=1, max_size=3)))
    return flow(junk), is_scalar(kinds), "nested junk"


TOKEN = "__FUZZ_VALUE__"


def set_path(raw, path, value):
    node = raw
    parts = path.split(".")
    for part in parts[:-1]:
        child = node.get(part)
        if not isinstance(child, dict):
            child = node[part] = {}
        node = child
    node[parts[-1]] = value


def case_with(scene, path, text):
    """The base case of ``scene`` with ``path`` set to the YAML source ``text``."""
    raw = json.loads(json.dumps(BASE_RAW[scene]))
    set_path(raw, path, TOKEN)
    return yaml.safe_dump(raw, sort_keys=False, allow_unicode=True, width=10**9).replace(TOKEN, text)


def dump(raw):
    return yaml.safe_dump(raw, sort_keys=False, allow_unicode=True, width=10**9)


# ---------------------------------------------------------------------------------------------
# Running the CLI in a sandbox, and the contract


def _limit_memory(limit=MEMORY_LIMIT):
    return lambda: resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


@functools.lru_cache(maxsize=None)
def _launcher(ranks):
    return tuple(_mpirun_prefix(ranks))


def _display(args):
    return shlex.join(a.decode(errors="backslashreplace") if isinstance(a, bytes) else str(a) for a in args)


class Sandbox:
    """A fresh directory, the cwd of one CLI call: the case file, a sentinel folder, the output."""

    def __init__(self, root):
        self.dir = Path(tempfile.mkdtemp(prefix="ex", dir=root))
        (self.dir / "sentinel").mkdir()
        (self.dir / "sentinel" / "keep.txt").write_text("must stay as it is\n")
        self.result = None

    def write(self, content, name="case.yaml"):
        path = self.dir / name
        if isinstance(content, str):
            content = content.encode("utf-8", errors="surrogateescape")
        path.write_bytes(content)
        return name

    def snapshot(self):
        tree = {}
        for top, dirs, files in os.walk(self.dir):
            for name in dirs + files:
                path = Path(top) / name
                rel = str(path.relative_to(self.dir))
                st_ = path.lstat()
                tree[rel] = ("dir", None, None) if path.is_dir() and not path.is_symlink() else \
                    ("file", st_.st_size, st_.st_mtime_ns)
        return tree

    def cli(self, args, timeout, ranks=1, memory=MEMORY_LIMIT):
        """(returncode, stdout, stderr); a timeout fails as a hang (the process group is killed).
        ``validate`` runs in this process (it never solves: 10 ms an example instead of an interpreter's
        start), everything else as a subprocess of its own."""
        self.command = f"(cd {self.dir.name} && {_display(['fem-granular', *args])})" + (
            f" under mpirun -n {ranks}" if ranks > 1 else "")
        if args[0] == "validate" and ranks == 1 and not any(str(a).startswith("/dev/") for a in args):
            return self._in_process([os.fsdecode(a) for a in args], timeout)
        env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
        env.pop("PYTHONWARNINGS", None)
        command = [sys.executable, "-m", "fem_granular", *args]
        if ranks > 1:
            command = [*_launcher(ranks), *command]
        proc = subprocess.Popen(command, cwd=self.dir, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                stdin=subprocess.DEVNULL, start_new_session=True, preexec_fn=_limit_memory(memory))
        try:
            out, err = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
            raise AssertionError(f"HANG: {self.command} did not end within {timeout} s") from None
        err = err.decode(errors="replace")
        err = without_launcher_report(err) if ranks > 1 else err
        self.result = (proc.returncode, out.decode(errors="replace"), err)
        return self.result

    def _in_process(self, args, timeout):
        """``cli.main(args)`` here, its output captured; SIGALRM after ``timeout`` s fails it as a hang."""
        from fem_granular import cli

        def hang(signum, frame):
            raise AssertionError(f"HANG: {self.command} did not end within {timeout} s")

        out, err = io.StringIO(), io.StringIO()
        here = os.getcwd()
        os.chdir(self.dir)
        previous = signal.signal(signal.SIGALRM, hang)
        signal.alarm(timeout)
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                try:
                    code = cli.main(args)
                except SystemExit as stop:  # argparse's own errors
                    code = stop.code if isinstance(stop.code, int) else 2
        finally:
            signal.alarm(0)
            signal.signal(signal.SIGALRM, previous)
            os.chdir(here)
        self.result = (code, out.getvalue(), err.getvalue())
        return self.result

    def cleanup(self):
        shutil.rmtree(self.dir, ignore_errors=True)


def _inside(rel, outputs):
    return any(rel == o or rel.startswith(o + os.sep) for o in outputs)


def check_contract(box, before, *, command, out=None, must_refuse=False, why=""):
    """Assert the CLI contract on ``box.result``; ``out`` is the output folder (relative to the sandbox)."""
    rc, stdout, stderr = box.result
    after = box.snapshot()
    tail = "\n    ".join(stderr.strip().splitlines()[-6:])
    where = f"[{why}] {box.command}\n  exit {rc}; stderr tail:\n    {tail}"
    try:
        note(where)
    except Exception:  # outside a hypothesis test
        pass
    assert "Traceback" not in stderr and "Traceback" not in stdout, f"TRACEBACK: {where}"
    allowed = {0, 2} if command == "validate" else {0, 2, 3}
    assert rc in allowed, f"EXIT CODE {rc} not in {sorted(allowed)}: {where}"
    if rc == 2:
        lines = [line for line in stderr.split("\n") if line.strip()]  # newlines, as a terminal or grep counts
        assert len(lines) == 1 and lines[0].startswith(PREFIX), \
            f"EXIT 2 WITHOUT EXACTLY ONE '{PREFIX}' LINE ({len(lines)} lines): {where}"
        assert after == before, f"EXIT 2 BUT WROTE/CHANGED {sorted(set(after.items()) ^ set(before.items()))}: {where}"
    if must_refuse:
        assert rc == 2, f"ACCEPTED (exit {rc}) a value that must be refused with exit 2: {where}"
    if command == "validate":
        assert after == before, f"VALIDATE WROTE {sorted(set(after.items()) ^ set(before.items()))}: {where}"
        return
    if out is None:
        return
    outputs = [os.path.normpath(out), os.path.normpath(out) + ".partial"]
    changed = {k for k in set(before) | set(after) if before.get(k) != after.get(k) and not _inside(k, outputs)}
    # a run may only create or change the output folder; its parent folders may appear for a nested --output
    changed = {k for k in changed if not (after.get(k, ("",))[0] == "dir" and k not in before
                                          and any(o.startswith(k + os.sep) for o in outputs))}
    assert not changed, f"TOUCHED OUTSIDE THE OUTPUT FOLDER: {sorted(changed)}: {where}"
    final, partial = box.dir / out, box.dir / (os.path.normpath(out) + ".partial")
    if rc == 3:
        assert not (final / "summary.json").exists(), f"EXIT 3 BUT A COMPLETE-LOOKING {out}/summary.json: {where}"
        assert (partial / "FAILED.txt").is_file(), f"EXIT 3 WITHOUT {out}.partial/FAILED.txt: {where}"
    if rc == 0 and command == "run":
        assert (final / "summary.json").is_file() and not partial.exists(), f"EXIT 0 WITHOUT A FINISHED {out}: {where}"


def run_in_box(root, args, *, command, content=None, out=None, must_refuse=False, why="", timeout=None,
               ranks=1, setup=None, keep=False):
    """Write ``content`` as case.yaml, run ``command`` (args after it), check the contract."""
    box = Sandbox(root)
    try:
        if content is not None:
            box.write(content)
        if setup is not None:
            setup(box)
        before = box.snapshot()
        argv = [command, *args] + (["--output", out] if out is not None and command != "validate" else [])
        timeout = timeout or (VALIDATE_TIMEOUT if command == "validate" else REFUSE_TIMEOUT)
        box.cli(argv, timeout, ranks=ranks)
        check_contract(box, before, command=command, out=out, must_refuse=must_refuse, why=why)
        return box
    finally:
        if not keep:
            box.cleanup()


# ---------------------------------------------------------------------------------------------
# Strategies over whole examples

SCENES = st.sampled_from(sorted(BASES))


@st.composite
def leaf_example(draw, scenes=SCENES):
    """(scene, path, YAML text, must refuse, label)."""
    scene = draw(scenes)
    path = draw(st.sampled_from(sorted(LEAVES[scene])))
    kinds, nullable = LEAVES[scene][path]
    text, must, label = draw(value_for(path, kinds, nullable))
    return scene, path, text, must, label


def _free_form(scene, block):
    return block.split(".")[-1] == "petsc_options"


@st.composite
def unknown_key_example(draw, scenes=SCENES):
    """(scene, block path, key) with a key that block does not have."""
    scene = draw(scenes)
    block = draw(st.sampled_from(sorted(b for b in BLOCKS[scene] if not _free_form(scene, b))))
    fields = BLOCKS[scene][block].model_fields
    key = draw(st.one_of(UNICODE, st.sampled_from(["Sigma", "sigma ", "physic", "mesh_cells", "ü", "名前", "🙂",
                                                   "cells\u200b", "ﬁgure"])))
    key = key.strip()
    bare_names = {p.split(".")[-1] for p in LEAVES[scene]}  # a bare --set name resolves to a real leaf
    if (not key or key in fields or key in bare_names or key in ("<<", "=")
            or any(c in key for c in ".=\n\r\t") or key.startswith(("-", "#", "!", "&", "*"))):
        key = "unknown_ü_" + str(len(key))
    return scene, block, key


NON_UTF8 = [b"\xff", b"\xfe", b"\xc3\x28", b"\x80", b"\xed\xa0\x80", b"\xf5\x80\x80\x80", b"\xc0\xaf", b"\xe2\x82"]


@st.composite
def file_example(draw, scenes=SCENES):
    """(file bytes, must refuse, label): whole-file damage of a bundled case."""
    scene = draw(scenes)
    text = BASE_TEXT[scene]
    data = text.encode()
    kind = draw(st.sampled_from(["empty", "comment", "scalar", "list", "null", "multidoc", "non_utf8", "utf16",
                                 "duplicate", "duplicate_nested", "nul", "unknown_top", "deep", "truncate",
                                 "bom", "scene_junk", "byte_flip", "tabs"]))
    if kind == "empty":
        return draw(st.sampled_from([b"", b"\n", b"   \n\n"])), True, "empty file"
    if kind == "comment":
        return b"# nothing but a comment\n", True, "only a comment"
    if kind == "scalar":
        return draw(st.sampled_from([b"42\n", b"incline\n", b"'scene: incline'\n", b".nan\n"])), True, "scalar file"
    if kind == "list":
        return b"- " + data.replace(b"\n", b"\n  "), True, "a list, not a mapping"
    if kind == "null":
        return b"~\n", True, "null document"
    if kind == "multidoc":
        return data + b"\n---\n" + data, True, "two YAML documents"
    if kind == "non_utf8":
        bad = draw(st.sampled_from(NON_UTF8))
        at = draw(st.integers(0, len(data)))
        # insert at a character boundary (the bundled cases are ASCII, so any index is one)
        return data[:at] + bad + data[at:], True, f"non-UTF-8 bytes {bad!r} at byte {at}"
    if kind == "utf16":
        # YAML allows UTF-16/32 with a BOM: accepted or refused, never a traceback
        return text.encode(draw(st.sampled_from(["utf-16", "utf-16-le", "utf-32"]))), False, "UTF-16/32 file"
    if kind == "duplicate":
        top = draw(st.sampled_from(sorted(BASE_RAW[scene])))
        same = draw(st.booleans())
        value = BASE_RAW[scene][top] if same else ("changed" if isinstance(BASE_RAW[scene][top], str) else {})
        line = f"{top}: {flow(value) if isinstance(value, (dict, list)) else json.dumps(value)}\n"
        return data + b"\n" + line.encode(), True, f"duplicate top-level key {top!r}"
    if kind == "duplicate_nested":
        block = {"incline": "physics", "vibrocell": "physics", "collapse": "physics"}[scene]
        leaf = sorted(BASE_RAW[scene][block])[0]
        value = BASE_RAW[scene][block][leaf]
        raw = dict(BASE_RAW[scene])
        raw.pop(block)
        body = ", ".join([f"{k}: {json.dumps(v)}" for k, v in BASE_RAW[scene][block].items()]
                         + [f"{leaf}: {json.dumps(value)}"])
        return (dump(raw) + f"{block}: {{{body}}}\n").encode(), True, f"duplicate key {block}.{leaf}"
    if kind == "nul":
        at = draw(st.integers(0, len(data)))
        return data[:at] + b"\x00" + data[at:], True, f"NUL byte at {at}"
    if kind == "unknown_top":
        key = draw(UNICODE).strip() or "ü"
        raw = dict(BASE_RAW[scene])
        if key in MODELS[scene].model_fields or key in ("<<", "="):
            key += "_x"
        raw[key] = draw(JUNK)
        return dump(raw).encode(), True, f"unknown top-level key {key!r}"
    if kind == "deep":
        depth = draw(st.sampled_from([200, 1000, 5000, 20000]))
        opener, closer = draw(st.sampled_from([("[", "]"), ("{a: ", "}")]))
        return (text + f"title: {opener * depth}1{closer * depth}\n").encode(), True, f"nesting {depth} deep"
    if kind == "truncate":
        at = draw(st.integers(0, len(data)))
        return data[:at], False, f"truncated at byte {at}"
    if kind == "bom":
        return b"\xef\xbb\xbf" + data, False, "UTF-8 BOM"
    if kind == "scene_junk":
        value = draw(st.sampled_from(["[incline]", "{a: 1}", "42", "~", "true", ".nan", "Incline", "'incline '",
                                      "[[{}]]"]))
        raw = dict(BASE_RAW[scene])
        raw.pop("scene")
        return (f"scene: {value}\n" + dump(raw)).encode(), True, f"scene: {value}"
    if kind == "byte_flip":
        at = draw(st.integers(0, max(0, len(data) - 1)))
        byte = draw(st.integers(0, 127))
        return data[:at] + bytes([byte]) + data[at + 1:], False, f"byte {at} set to {byte}"
    # tabs: YAML forbids tabs for indentation
    return data.replace(b"\n  ", b"\n\t"), False, "tab indentation"


# ---------------------------------------------------------------------------------------------
# validate: cheap, most of the examples


@fuzz_settings(200)
@given(example=leaf_example(), via_set=st.booleans())
def test_validate_fuzzed_leaf_values(tmp_path, example, via_set):
    """One leaf of a bundled case set to junk, through --set or in the file: exit 0 or 2 (never a
    traceback); non-finite numbers, booleans for numbers, containers or null for scalars, unsafe tags and
    mesh sizes of 1e9 must be refused with one line."""
    scene, path, text, must, label = example
    _validate_with(tmp_path, scene, path, text, via_set, must,
                   f"{scene} {path} = {text} ({label}, {'--set' if via_set else 'in the file'})")


def _validate_with(tmp_path, scene, path, text, via_set, must, why):
    """``validate`` of a bundled case with ``path`` set to ``text``, by --set or written into the file."""
    if via_set:
        content, args = BASE_TEXT[scene], ["case.yaml", "--set", f"{path}={text}"]
    else:
        content, args = case_with(scene, path, text), ["case.yaml"]
    run_in_box(tmp_path, args, command="validate", content=content, must_refuse=must, why=why)


@fuzz_settings(80)
@given(example=file_example())
def test_validate_damaged_files(tmp_path, example):
    """Empty, non-mapping, non-UTF-8, duplicate-key, deeply nested, multi-document files: exit 2, one line."""
    data, must, label = example
    run_in_box(tmp_path, ["case.yaml"], command="validate", content=data, must_refuse=must, why=label)


@fuzz_settings(60)
@given(example=unknown_key_example(), via_set=st.booleans(), value=st.sampled_from(["1", "x", "[1]", "{}", "~"]))
def test_validate_unknown_keys(tmp_path, example, via_set, value):
    """A key the schema does not have, in any block (unicode too): exit 2 with one line."""
    scene, block, key = example
    path = f"{block}.{key}" if block else key
    _validate_with(tmp_path, scene, path, value, via_set, True, f"{scene}: unknown key {path!r}")


BAD_SET = ["noequals", "=1", ".=1", "physics..sigma=1", "physics.sigma.x=1", "sigma=", "physics=1",
           "mesh=[1]", "..=..", "ü=1", "physics.ü=1", "scene=collapse", "scene=[incline]", "scene={a: 1}",
           "scene=", "title=[", "title={", "title=\"unterminated", "title=a: b: c", "cells=1e9",
           "mesh.cells=1000000000", "title=!!python/object/apply:os.system ['echo pwned > pwned.txt']"]


@fuzz_settings(20)
@given(scene=SCENES, assignment=st.sampled_from(BAD_SET) | st.builds(lambda k, v: f"{k}={v}", UNICODE, UNICODE))
def test_validate_malformed_set(tmp_path, scene, assignment):
    """Malformed --set: exit 0 or 2 (one line), never a traceback."""
    assignment = assignment.replace("\n", " ").replace("\r", " ")
    must = assignment in BAD_SET and not (assignment == "scene=collapse" and scene == "collapse")
    run_in_box(tmp_path, ["case.yaml", "--set", assignment], command="validate", content=BASE_TEXT[scene],
               must_refuse=must, why=f"{scene}: --set {assignment!r}")


# PETSc options: names of the allowed families, and of the families that load code, read or write files
# or start programs, under the sub-solver prefixes, with values that name types, numbers and files.
# validate must refuse the acting ones and never touch a file (the sandbox holds a payload module and
# a victim file to aim at).
ACTING_NAMES = ["pc_python_type", "ksp_python_type", "snes_python_type", "snes_linesearch_python_type",
                "mat_python_type", "options_file", "options_file_yaml", "options_left", "help", "version", "log_view",
                "log_trace", "malloc_dump", "memory_view", "on_error_attach_debugger", "start_in_debugger",
                "stop_for_debugger", "snes_view_pre", "snes_monitor_solution", "snes_monitor_lg_residualnorm",
                "ksp_view_mat", "ksp_view_rhs", "mat_view", "vec_view", "viewer_binary_filename", "draw_pause",
                "dll_append", "mat_mumps_icntl_1", "mat_mumps_icntl_2", "mat_mumps_icntl_3", "mat_mumps_icntl_22",
                "history"]
ALLOWED_NAMES = [name for name in __import__("fem_granular.case.petsc_policy", fromlist=["x"]).allowed_names()
                 if not name.endswith("_N")] + ["mat_mumps_icntl_14", "mat_mumps_icntl_28", "mat_mumps_cntl_1"]
OPTION_PREFIXES = ["", "", "", "fieldsplit_0_", "fieldsplit_u_", "sub_", "mg_levels_", "mg_levels_1_", "mg_coarse_"]
ACTING_VALUES = ["python", "shell", "payload.X", ":victim.txt", "ascii:victim.txt", "binary:victim.bin",
                 "ascii:victim.txt::append", "draw", "hdf5:victim.h5", ":/dev/null", "victim.txt"]
PLAIN_VALUES = [None, True, False, 0, 1, -1, 50, 1e-8, "1e-8", 0.5, "lu", "mumps", "gmres", "bogus", ".inf", "ü",
                "::ascii_info_detail", ""]


@st.composite
def petsc_option_example(draw):
    acting_name = draw(st.booleans())
    name = draw(st.sampled_from(OPTION_PREFIXES)) + draw(st.sampled_from(ACTING_NAMES if acting_name
                                                                         else ALLOWED_NAMES))
    acting_value = draw(st.sampled_from([False, False, True]))
    value = draw(st.sampled_from(ACTING_VALUES if acting_value else PLAIN_VALUES))
    return name, value, acting_name or acting_value


def _option_box(box):
    (box.dir / "payload.py").write_text("open('PAYLOAD_RAN', 'w').write('x')\nclass X:\n    pass\n")
    (box.dir / "victim.txt").write_text("years of work\n")


@fuzz_settings(120)
@given(example=petsc_option_example(), scene=SCENES)
def test_validate_fuzzed_petsc_options(tmp_path, example, scene):
    """No PETSc option a case sets runs code or writes a file; the acting ones are refused (exit 2, one line)."""
    name, value, acting = example
    raw = copy.deepcopy(BASE_RAW[scene])
    raw.setdefault("solver", {})["petsc_options"] = {name: value}
    run_in_box(tmp_path, ["case.yaml"], command="validate", content=dump(raw), setup=_option_box,
               must_refuse=acting, why=f"{scene}: petsc_options {name} = {value!r}")


# fixed probes through validate: the worst cases, each must be refused with one line
VALIDATE_PROBES = [
    ("incline", ["--set", "physics.Xi_2=inf"], "Xi_2 = inf"),
    ("incline", ["--set", "physics.Xi_1=.inf"], "Xi_1 = .inf"),
    ("incline", ["--set", "physics.G_x=1e999"], "G_x = 1e999 (inf)"),
    ("incline", ["--set", "physics.sigma=true"], "sigma = true"),
    ("incline", ["--set", "figure.values=[0.9, .nan]"], "figure.values with nan"),
    ("incline", ["--set", "mesh.cells=1000000000"], "1e9 cells"),
    ("vibrocell", ["--set", "initial.Theta=-5"], "initial.Theta = -5"),
    ("vibrocell", ["--set", "initial.Theta=0"], "initial.Theta = 0"),
    ("vibrocell", ["--set", "initial.Theta=.nan"], "initial.Theta = nan"),
    ("vibrocell", ["--set", "initial.Theta=.inf"], "initial.Theta = inf"),
    ("vibrocell", ["--set", "steady.dt_max=.inf"], "steady.dt_max = inf"),
    ("vibrocell", ["--set", "figure.delta_e=[0.0, .nan]"], "delta_e with nan"),
    ("vibrocell", ["--set", "mesh.cells_y=1000000000"], "1e9 cells_y"),
    ("collapse", ["--set", "physics.r0=.inf"], "r0 = inf"),
    ("collapse", ["--set", "time.t_end=.inf"], "t_end = inf"),
    ("collapse", ["--set", "physics.law=barker_gray", "--set", "mesh.h_over_d=1.0e-9"], "h = 1e-9 d: ~1e20 cells"),
    ("collapse", ["--set", "mesh.width=1.0e+9"], "box 1e9 r0 wide"),
    ("collapse", ["--set", "mesh.height=1.0e+9"], "box 1e9 r0 high"),
    ("collapse", ["--set", "depth_averaged_cells=1000000000"], "1e9 depth-averaged cells"),
    ("incline", ["--set", b"title=\xff\xfe"], "non-UTF-8 bytes in a --set value"),
    ("incline", ["--set", b"physics.\xff=1"], "non-UTF-8 bytes in a --set key"),
]


@pytest.mark.parametrize("scene, args, label", VALIDATE_PROBES, ids=[p[2] for p in VALIDATE_PROBES])
def test_validate_probes(tmp_path, scene, args, label):
    box = run_in_box(tmp_path, ["case.yaml", *args], command="validate", content=BASE_TEXT[scene],
                     must_refuse=True, why=label)
    assert box.result[0] == 2


def _alias_bomb(levels, width=10):
    lines = ["scene: incline", "a0: &a0 [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]"]
    for i in range(1, levels):
        lines.append(f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * width)}]")
    return "\n".join(lines) + "\n"


FILE_PROBES = [
    (b"scene: incline\ntitle: \xff\xfe\n", "non-UTF-8 title"),
    (BASE_TEXT["collapse"].encode() + b"# \xe9t\xe9 (latin-1)\n", "latin-1 comment"),
    (b"scene: [incline]\n", "scene is a list"),
    (b"scene: {incline: 1}\n", "scene is a mapping"),
    (b"scene: incline\nphysics: {sigma: 0.9, sigma: 0.8}\n", "duplicate physics.sigma"),
    (b"scene: incline\nscene: vibrocell\n", "duplicate scene"),
    (("scene: incline\ntitle: " + "[" * 5000 + "]" * 5000 + "\n").encode(), "title nested 5000 deep"),
    (_alias_bomb(7).encode(), "alias bomb (1e7 leaves) under unknown keys"),
    (b"scene: incline\n? [a, b]\n: 1\n", "unhashable key"),
    (b"scene: incline\n1: 2\n~: 3\n", "non-string keys"),
    (b"", "empty file"),
]


@pytest.mark.parametrize("data, label", FILE_PROBES, ids=[p[1] for p in FILE_PROBES])
def test_validate_file_probes(tmp_path, data, label):
    run_in_box(tmp_path, ["case.yaml"], command="validate", content=data, must_refuse=True, why=label)


def test_validate_missing_and_directory_case(tmp_path):
    run_in_box(tmp_path, ["no_such.yaml"], command="validate", must_refuse=True, why="missing case file")
    run_in_box(tmp_path, ["sentinel"], command="validate", must_refuse=True, why="a folder as case file")


@pytest.mark.parametrize("device", ["/dev/null", "/dev/zero", pytest.param("/dev/urandom", marks=pytest.mark.slow)])
def test_validate_device_as_case_file(tmp_path, device):
    """A character device reads forever (st_size 0): refused, not read until memory runs out (2 GB cap)."""
    box = Sandbox(tmp_path)
    try:
        before = box.snapshot()
        box.cli(["validate", device], VALIDATE_TIMEOUT, memory=2 * 2**30)
        check_contract(box, before, command="validate", must_refuse=True, why=f"{device} as the case file")
    finally:
        box.cleanup()


# ---------------------------------------------------------------------------------------------
# run: values that must be refused before any work (the cheap scenes, so an acceptance fails fast)


@st.composite
def refused_run_example(draw, scenes):
    """(file bytes, extra args, label) that `run` must refuse with exit 2."""
    kind = draw(st.sampled_from(["leaf", "leaf", "leaf", "unknown", "file"]))
    if kind == "leaf":
        scene, path, text, must, label = draw(leaf_example(scenes).filter(lambda e: e[3]))
        via_set = draw(st.booleans())
        if via_set:
            return BASE_TEXT[scene].encode(), ["--set", f"{path}={text}"], f"{scene} --set {path}={text} ({label})"
        return case_with(scene, path, text).encode(), [], f"{scene} {path}: {text} in the file ({label})"
    if kind == "unknown":
        scene, block, key = draw(unknown_key_example(scenes))
        path = f"{block}.{key}" if block else key
        return case_with(scene, path, "1").encode(), [], f"{scene}: unknown key {path!r} in the file"
    data, must, label = draw(file_example(scenes).filter(lambda e: e[1]))
    return data, [], label


@fuzz_settings(25)
@given(example=refused_run_example(st.sampled_from(CHEAP)))
def test_run_refuses_before_any_work(tmp_path, example):
    data, extra, label = example
    run_in_box(tmp_path, ["case.yaml", *extra], command="run", content=data, out="out", must_refuse=True,
               why=label)


@pytest.mark.slow
@fuzz_settings(10)
@given(example=refused_run_example(st.just("collapse")))
def test_run_refuses_before_any_work_collapse(tmp_path, example):
    data, extra, label = example
    run_in_box(tmp_path, ["case.yaml", *extra], command="run", content=data, out="out", must_refuse=True,
               why=label)


RUN_PROBES = [
    ("incline", ["--set", "physics.Xi_2=inf"], "incline Xi_2 = inf"),
    ("incline", ["--set", "physics.Xi_1=.inf"], "incline Xi_1 = inf"),
    ("incline", ["--set", "physics.sigma=yes"], "incline sigma = yes"),
    ("vibrocell", ["--set", "initial.Theta=-5"], "vibrocell Theta = -5"),
    ("vibrocell", ["--set", "initial.Theta=.nan"], "vibrocell Theta = nan"),
    ("incline", ["--set", b"title=\xff"], "non-UTF-8 --set title"),
]


@pytest.mark.parametrize("scene, args, label", RUN_PROBES, ids=[p[2] for p in RUN_PROBES])
def test_run_probes(tmp_path, scene, args, label):
    run_in_box(tmp_path, ["case.yaml", *args], command="run", content=BASE_TEXT[scene], out="out",
               must_refuse=True, why=label)


@pytest.mark.parametrize("data, label", FILE_PROBES, ids=[p[1] for p in FILE_PROBES])
def test_run_file_probes(tmp_path, data, label):
    run_in_box(tmp_path, ["case.yaml"], command="run", content=data, out="out", must_refuse=True, why=label)


@pytest.mark.slow
@pytest.mark.parametrize("args, label", [(p[1], p[2]) for p in VALIDATE_PROBES if p[0] == "collapse"],
                         ids=[p[2] for p in VALIDATE_PROBES if p[0] == "collapse"])
def test_run_probes_collapse(tmp_path, args, label):
    """Huge or non-finite collapse cases must be refused before a mesh is built (memory-limited)."""
    run_in_box(tmp_path, ["case.yaml", *args], command="run", content=BASE_TEXT["collapse"], out="out",
               must_refuse=True, why=label)


# output paths: bad ones are refused with one line and nothing written


def _file(name):
    def setup(box):
        (box.dir / name).write_text("a user file\n")
    return setup


def _folder_with_file(name):
    def setup(box):
        (box.dir / name).mkdir()
        (box.dir / name / "notes.txt").write_text("a user file\n")
    return setup


OUTPUT_PROBES = [
    ("existing_file", _file("existing_file"), True, "output is an existing file"),
    ("existing_file/sub", _file("existing_file"), True, "output inside an existing file"),
    ("case.yaml", None, True, "output is the case file itself"),
    ("sentinel/keep.txt", None, True, "output is a file in another folder"),
    ("out", _file("out.partial"), False, "out.partial exists as a file"),
    ("out", _folder_with_file("out.partial"), False, "out.partial exists as a folder of user files"),
    ("ü名🙂 out", None, False, "unicode output name"),
    ("a/b/c/out", None, False, "nested new output folder"),
]


@pytest.mark.parametrize("out, setup, must, label", OUTPUT_PROBES, ids=[p[3] for p in OUTPUT_PROBES])
def test_run_output_paths(tmp_path, out, setup, must, label):
    run_in_box(tmp_path, ["case.yaml"], command="run", content=BASE_TEXT["incline"], out=out, setup=setup,
               must_refuse=must, why=label, timeout=SOLVE_TIMEOUT)


def test_run_output_dot_keeps_the_case_file(tmp_path):
    """`--output .` (the folder holding the case file and the user's files): refused, or at least the
    case file and the sentinel are not deleted."""
    root = tmp_path / "outer"
    root.mkdir()
    box = Sandbox(root)
    try:
        box.write(BASE_TEXT["incline"])
        before = box.snapshot()
        box.cli(["run", "case.yaml", "--output", "."], SOLVE_TIMEOUT)
        rc, stdout, stderr = box.result
        where = f"{box.command}: exit {rc}; stderr tail: {stderr.strip().splitlines()[-3:]}"
        assert "Traceback" not in stderr, f"TRACEBACK: {where}"
        assert rc in (0, 2, 3), where
        assert (box.dir / "case.yaml").is_file() and (box.dir / "sentinel" / "keep.txt").is_file(), \
            f"DELETED THE CASE FILE / USER FILES in the cwd: {where}"
        if rc == 2:
            check_contract(box, before, command="run", out=".", must_refuse=True, why="--output .")
    finally:
        shutil.rmtree(root, ignore_errors=True)


def test_run_output_directory_in_case_file(tmp_path):
    """output.directory from the case file (no --output): a NUL byte or an existing file is refused."""
    for directory, label in [("bad\u0000dir", "NUL in output.directory"), ("sentinel/keep.txt",
                                                                           "output.directory is a file")]:
        raw = dict(BASE_RAW["incline"], output={"directory": directory})
        run_in_box(tmp_path, ["case.yaml"], command="run", content=dump(raw), out=None, must_refuse=True,
                   why=label)


# ---------------------------------------------------------------------------------------------
# sweep: bad grids are refused before any point runs


@fuzz_settings(10)
@given(grid=st.one_of(
    st.builds(lambda k, v: f"{k}=0.9,{v}", st.sampled_from(["sigma", "physics.Xi_2", "physics.Xi_1"]),
              st.sampled_from(NONFINITE + BOOLS)),
    st.builds(lambda k: f"{k}=0.9,0.8", UNICODE.filter(lambda s: s.strip() and "=" not in s and "\n" not in s and "\r" not in s
                                                       and s.strip() not in LEAVES["incline"]
                                                       and s.strip().split(".")[-1] not in
                                                       {p.split(".")[-1] for p in LEAVES["incline"]})),
    st.sampled_from(["sigma", "sigma=", "sigma=,", "=0.9", "sigma=[0.9", "mesh.cells=1000000000,200",
                     "sigma=0.9,0.9", "physics.model=laminar,bogus"])))
def test_sweep_refuses_bad_grids(tmp_path, grid):
    run_in_box(tmp_path, ["case.yaml", "--grid", grid], command="sweep", content=BASE_TEXT["incline"], out="out",
               must_refuse=True, why=f"sweep --grid {grid!r}")


SWEEP_PROBES = [
    (["--grid", "sigma=0.9,0.8"], "existing_file", "sweep output is an existing file"),
    (["--grid", "sigma=0.9,0.8", "--set", "physics.Xi_2=inf"], "out", "sweep --set Xi_2=inf"),
    (["--grid", "sigma=0.9,0.8", "--grid", "sigma=0.7"], "out", "sweep: one key on two axes"),
]


@pytest.mark.parametrize("args, out, label", SWEEP_PROBES, ids=[p[2] for p in SWEEP_PROBES])
def test_sweep_probes(tmp_path, args, out, label):
    run_in_box(tmp_path, ["case.yaml", *args], command="sweep", content=BASE_TEXT["incline"],
               setup=_file("existing_file"), out=out, must_refuse=True, why=label)


# ---------------------------------------------------------------------------------------------
# incline runs that really solve (capped): extreme but finite values and PETSc option junk


HEADLINE = ("u_plane", "u_surface", "porosity_plane", "porosity_surface", "dissipation_plane",
            "dissipation_surface", "k_surface")


def _check_solved(box, why):
    """Exit 0 must mean finite results; exit 3 was checked by the contract."""
    rc = box.result[0]
    if rc != 0:
        return
    summary = json.loads((box.dir / "out" / "summary.json").read_text())
    bad = {k: summary.get(k) for k in HEADLINE if not isinstance(summary.get(k), (int, float))
           or not math.isfinite(summary[k])}
    assert not bad, f"EXIT 0 WITH NON-FINITE RESULTS {bad}: [{why}] {box.command}"
    profiles = box.dir / "out" / "profiles.csv"
    if profiles.exists():
        cells = {c.strip().lower() for line in profiles.read_text().splitlines()[1:] for c in line.split(",")}
        assert not cells & {"nan", "inf", "-inf"}, \
            f"EXIT 0 WITH NaN/inf IN profiles.csv: [{why}] {box.command}"


INCLINE_NUMERIC = sorted(p for p, (k, _) in LEAVES["incline"].items() if is_numeric(k) and
                         p.startswith(("physics.", "continuation.")))


@fuzz_settings(6)
@given(path=st.sampled_from(INCLINE_NUMERIC),
       text=st.sampled_from(["1.0e+300", "1.0e-300", "1.0e+30", "1.0e+15", "5e-324", "0", "1.0e+308"]))
def test_incline_runs_extreme_finite_values(tmp_path, path, text):
    _run_incline_with(tmp_path, f"{path}={text}")


def _run_incline_with(tmp_path, assignment):
    """The incline case with one --set, run to its end: refused (2), failed (3) or solved (0)."""
    why = f"incline --set {assignment}"
    box = run_in_box(tmp_path, ["case.yaml", "--set", assignment], command="run",
                     content=BASE_TEXT["incline"], out="out", why=why, timeout=SOLVE_TIMEOUT, keep=True)
    try:
        _check_solved(box, why)
    finally:
        box.cleanup()


PETSC_JUNK = ["snes_type=bogus", "snes_max_it=-1", "snes_max_it=0", "snes_max_it=.inf", "snes_max_it=nan",
              "snes_rtol=-1", "snes_rtol=.nan", "ksp_type=bogus", "pc_type=bogus", "pc_factor_mat_solver_type=bogus",
              "snes_linesearch_type=ü", "snes_max_it=1", "snes_atol=1.0e+300", "snes_max_it=[1, 2]",
              "snes_max_it={a: 1}", "snes_monitor=true"]


@fuzz_settings(6)
@given(option=st.sampled_from(PETSC_JUNK))
def test_incline_runs_petsc_option_junk(tmp_path, option):
    """Bad PETSc options: refused (2), or a failed solve (3), never a traceback / PETSc crash."""
    _run_incline_with(tmp_path, f"solver.petsc_options.{option}")


# ---------------------------------------------------------------------------------------------
# under mpirun -n 2: the worst probes end promptly, exit 2, one line (rank 0 only)

MPI_PROBES = [
    ("incline", ["--output", "existing_file"], _file("existing_file"), BASE_TEXT["incline"].encode(),
     "output is an existing file"),
    ("incline", ["--set", "physics.Xi_2=inf", "--output", "out"], None, BASE_TEXT["incline"].encode(),
     "incline Xi_2 = inf"),
    ("vibrocell", ["--set", "initial.Theta=-5", "--output", "out"], None, BASE_TEXT["vibrocell"].encode(),
     "vibrocell Theta = -5"),
    ("incline", ["--output", "out"], None, b"scene: incline\ntitle: \xff\xfe\n", "non-UTF-8 case file"),
]


@pytest.mark.parametrize("scene, args, setup, data, label", MPI_PROBES, ids=[p[4] for p in MPI_PROBES])
def test_mpi_probes_refused_by_rank0_once(tmp_path, scene, args, setup, data, label):
    box = Sandbox(tmp_path)
    try:
        box.write(data)
        if setup:
            setup(box)
        before = box.snapshot()
        box.cli(["run", "case.yaml", *args], MPI_TIMEOUT, ranks=2)
        out = args[args.index("--output") + 1]
        check_contract(box, before, command="run", out=out, must_refuse=True, why=f"{label}, 2 ranks")
    finally:
        box.cleanup()
