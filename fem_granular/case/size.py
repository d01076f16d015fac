"""Problem-size guard: estimate cells, dofs and memory from a case alone, and refuse what will not fit.

Each scene has ``<its package>.size.estimate_size(case)`` (cheap arithmetic, no mesh, no dolfinx;
``fem_granular.scenes.Scene.estimate_size``); :func:`check_size` compares its estimate with a dof
limit (``--max-dofs``), with the machine's physical memory and with an absolute cell bound, and
raises :class:`CaseError` (exit 2) with one line naming the keys that set the size.

Memory model (:func:`lu_bytes`): peak resident set of a serial run on the MUMPS LU path,
``base + c * dofs^alpha`` per scene (``Scene.memory`` in the registry), fitted to peak RSS
(``/usr/bin/time -v``, dolfinx 0.11 wheel, MUMPS, 1 rank; MB = 10^6 B) of short runs through
``python -m fem_granular run``:

- vibrocell (walls_V3_gd.yaml, mode transient, two steps; P1 l, P2^2 u, P1 th on quadrilaterals),
  cells_x x cells_y = 8x32, 32x128, 64x256, 96x384: 2 804, 41 924, 165 764, 371 524 dofs,
  194, 341, 932, 1 927 MB; least-squares fit base 185 MB, c = 1 320 B, alpha = 1.1 (2D nested-dissection
  fill grows as N log N; alpha = 1 misses by 7 %), within 3 % of each.
- collapse (a1.yaml, time.max_steps = 2, output.xdmf false; Taylor-Hood P2^2 x P1 triangles),
  mesh.width = auto (2.8), 20, 60: 13 894, 82 367, 246 713 dofs, 239, 440, 935 MB; fit base 210 MB
  (gmsh loaded), c = 865 B, alpha = 1.1, within 3 % (alpha = 1 fits this range too, but extrapolates low).
- incline (single_first_order.yaml; 1D, banded LU, linear): cells 200, 20 000: 1 604, 160 004 dofs,
  175, 382 MB; fit base 173 MB, c = 1 310 B per dof, alpha = 1 (the laminar start problem included).

Under MPI every rank carries the base (``ranks``); the factor is distributed at about the same total.
Extrapolated far beyond the measured range the model is an estimate, not a bound: it is meant to
refuse the run that would take the whole machine, not to budget the last 10 %.
"""

import math
import os

from fem_granular.case.loader import CaseError
from fem_granular.scenes import get as get_scene

DEFAULT_MAX_DOFS = 5_000_000
"""dof limit when the CLI gives none (``--max-dofs N`` raises it)."""

MAX_CELLS = 10 ** 9
"""Absolute bound on the cell count, whatever --max-dofs says (int32 local indices, and sanity)."""

MEMORY_FRACTION = 0.8
"""Refuse a run whose estimated peak memory exceeds this fraction of the machine's memory."""

def lu_bytes(dofs, scene, ranks=1):
    """Estimated peak resident memory (bytes, all ranks) of a run with ``dofs`` unknowns on the LU path."""
    base, c, alpha = get_scene(scene).memory  # (base bytes per rank, c, alpha): the module docstring
    dofs = float(dofs)
    fill = c * dofs ** alpha if math.isfinite(dofs) and dofs < 1e30 else math.inf
    return base * max(int(ranks), 1) + fill


def physical_memory():
    """Bytes of memory this process may use: physical memory, or a smaller cgroup (container) limit;
    None when unknown."""
    total = None
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        pass
    for path in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            with open(path) as f:
                text = f.read().strip()
        except OSError:
            continue
        if text.isdigit() and 0 < int(text) < (total or math.inf):
            total = int(text)
        break
    return total if total and total > 0 else None


def estimate_size(case):
    """{'cells', 'dofs', 'bytes', 'keys'} of a case, from its scene's ``size.estimate_size`` (no mesh built).

    ``keys`` maps the case keys that set the size to their values, for messages.
    """
    return get_scene(case.scene).estimate_size(case)


def _count(n):
    return f"{n:,}" if n < 10 ** 10 else f"{n:.2g}"


def format_bytes(n):
    if not math.isfinite(n):
        return "unbounded"
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if n >= scale or unit == "MB":
            return f"{n / scale:.3g} {unit}" if n < 1e15 else f"{n:.2g} B"


def _memory(n):
    return "~" + format_bytes(n) if math.isfinite(n) else "unbounded"


def check_size(case, max_dofs=None, ranks=1, memory=None):
    """Refuse a case too large for its limits: raise CaseError (one line) when the estimated dofs exceed
    ``max_dofs`` (None: DEFAULT_MAX_DOFS), the estimated memory exceeds MEMORY_FRACTION of ``memory``
    (None: :func:`physical_memory`; no memory check when that is unknown), or the cells exceed MAX_CELLS.
    ``ranks``: MPI processes of the run (each carries the base memory). Returns the estimate."""
    limit = DEFAULT_MAX_DOFS if max_dofs is None else int(max_dofs)
    size = estimate_size(case)
    cells, dofs, need = size["cells"], size["dofs"], lu_bytes(size["dofs"], case.scene, ranks)
    size["bytes"] = need
    memory = physical_memory() if memory is None else memory
    allowed = MEMORY_FRACTION * memory if memory else math.inf
    keys = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in size["keys"].items())
    what = (f"{keys}: about {_count(cells)} cells, {_count(dofs)} dofs, {_memory(need)} estimated peak memory "
            f"(MUMPS LU{f', {ranks} ranks' if ranks > 1 else ''})")
    if cells > MAX_CELLS:
        raise CaseError(f"{what}: more than the absolute bound of {_count(MAX_CELLS)} cells; coarsen the mesh")
    reasons = []
    if dofs > limit:
        reasons.append(f"over the limit of {_count(limit)} dofs (raise it with --max-dofs N, N >= {_count(dofs)})")
    if need > allowed:
        reasons.append(f"over {MEMORY_FRACTION:.0%} of this machine's {format_bytes(memory)} memory, "
                       f"{format_bytes(allowed)} (a limit --max-dofs does not lift)")
    if reasons:
        raise CaseError(f"{what}: {' and '.join(reasons)}; coarsen the mesh")
    return size


def describe_size(size):
    """'N cells, about D dofs, ~M MB' of an estimate (the mesh builders' progress line)."""
    return f"{_count(size['cells'])} cells, about {_count(size['dofs'])} dofs, {_memory(size['bytes'])}"
