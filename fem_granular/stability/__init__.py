"""Stability maps: where each scene's methods converge and where they stop, and why.

A map is a grid over two parameters, solved once per variant (e.g. with and without
continuation). Each point runs one callable; the project's failure types are caught and turned
into a record with a short reason class (the legend of the plot) and the full diagnosis. A point
whose callable returns is "converged" and carries its headline metrics; the callable is expected
to have checked its own answer (admissibility, residual) and to raise :class:`CheckError`
otherwise, so a converged marker is never a silent wrong result.

Each scene module ``fem_granular.stability.<scene>`` exposes ``run(out_dir, quick, log)`` and
builds :class:`StabilityMap` objects, computes them with :func:`compute_map` and writes them with
:func:`write_outputs`. A point's callable ``point(x, y, variant, comm)`` solves on ``comm``: every rank
(the default), or under ``--ranks-per-point K`` a group of K ranks, the points handed out to the groups as
they become free (``fem_granular.parallel``); world rank 0 writes.
"""

import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from mpi4py import MPI

from fem_granular.bench import write_rows
from fem_granular.case import CaseError
from fem_granular.errors import AdmissibilityError, FemGranularError
from fem_granular.solve.continuation import ContinuationError
from fem_granular.solve.snes import SolveError
from fem_granular.solve.stepping import SteppingError

CONVERGED = "converged"
FAILED = "failed"


class CheckError(RuntimeError):
    """A solve that reported convergence but whose answer fails an independent check."""

    def __init__(self, reason, message):
        self.reason = reason
        super().__init__(message)


@dataclass
class Axis:
    """One parameter of a map: its case key (the CSV column), its paper symbol, its values."""

    name: str
    symbol: str
    values: list
    log: bool = False


@dataclass
class StabilityMap:
    """``point(x, y, variant)`` returns {metric: float, ...} (optionally "newton_iterations") or raises."""

    name: str
    title: str
    x: Axis
    y: Axis
    variants: list
    point: Callable
    metric: str = ""  # the metric printed next to converged markers ("" for none)
    notes: str = ""
    records: list = field(default_factory=list)


def root_solve_error(error):
    """The SolveError at the root of a chain of failures, if any."""
    seen = set()
    while error is not None and id(error) not in seen:
        if isinstance(error, SolveError):
            return error
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    return None


_VIOLATION = {">": "<=", ">=": "<", "<": ">=", "<=": ">"}  # the bound's negation is what happened


def reason_class(error):
    """A short class for a failure: the legend entry of the map (the message keeps the detail)."""
    if isinstance(error, CheckError):
        return f"check: {error.reason}"
    if isinstance(error, CaseError):
        return "refused by the case schema"
    if isinstance(error, SolveError):
        return f"SNES {error.short}"
    if isinstance(error, ContinuationError):
        root = root_solve_error(error.__cause__)
        return "continuation stalled" + (f" (SNES {root.short})" if root else "")
    if isinstance(error, SteppingError):
        march = "pseudo-time" if error.pseudo_time else "time stepping"
        return {"stagnated": f"{march}: stagnated", "dt_min": "dt below dt_min",
                "not_steady": "pseudo-time: not steady", "not_finite": f"{march}: not finite"}[error.kind]
    if isinstance(error, AdmissibilityError):
        if error.quantity and error.bound:
            operator, _, bound = error.bound.partition(" ")
            return f"inadmissible: {error.quantity} {_VIOLATION[operator]} {bound.split(' = ')[0].strip()}"
        return "inadmissible"
    return type(error).__name__


def run_point(point, x, y, variant, reason_of=None, comm=MPI.COMM_WORLD):
    """Run ``point(x, y, variant)`` and return its record; the project's failure types are caught.

    ``reason_of(error)`` may return a scene-specific short class (None: the generic one). Any other
    exception is a bug, not a map point, and propagates. ``newton_iterations``: the point's total
    when it converged, the failing solve's own count when it failed.
    """
    caught = (FemGranularError, CheckError, CaseError)
    t0 = time.perf_counter()
    record = {"x": x, "y": y, "variant": variant, "status": CONVERGED, "reason": "", "message": "",
              "newton_iterations": None, "metrics": {}}
    try:
        metrics = dict(point(x, y, variant))
    except caught as error:
        root = root_solve_error(error)
        record.update(status=FAILED, reason=(reason_of and reason_of(error)) or reason_class(error),
                      message=" ".join(str(error).split()),
                      newton_iterations=max(len(root.residuals) - 1, 0) if root else None)
    else:
        iterations = metrics.pop("newton_iterations", None)
        record.update(newton_iterations=iterations, metrics={k: float(v) for k, v in metrics.items()})
    # the slowest rank's time, the same on every rank
    record["wall_s"] = comm.allreduce(time.perf_counter() - t0, op=MPI.MAX)
    return record


def compute_map(stability_map, log=print, reason_of=None, groups=None):
    """Every point of every variant (on ``groups``, a ``parallel.Groups``: default one group of all
    ranks); fills and returns ``stability_map.records``, in the map's order, on every rank."""
    from fem_granular.output.log import points_progress
    from fem_granular.parallel import Groups

    m = stability_map
    points = [(x, y, variant) for variant in m.variants for y in m.y.values for x in m.x.values]
    groups = groups or Groups()
    world = groups.world

    def work(point, comm):
        x, y, variant = point
        r = run_point(lambda *xyv: m.point(*xyv, comm), x, y, variant, reason_of, comm)
        outcome = (f"{r['reason']}" if r["status"] == FAILED else
                   ", ".join(f"{k}={v:.4g}" for k, v in list(r["metrics"].items())[:3]))
        line = (f"[stability] {m.name} [{variant}] {m.x.name}={x:g} {m.y.name}={y:g}: {r['status']} ({outcome}) "
                f"{r['wall_s']:.2f} s")
        if comm.rank == 0:  # (each group's leader: its own points)
            log(line) if world.rank == 0 else print(line, file=sys.stderr, flush=True)
        return r

    results = groups.map(points, work, progress=points_progress(log, f"[stability] {m.name}", len(points)))
    m.records = world.bcast(None if results is None else [r for _, r in results], root=0)
    return m.records


def _csv_rows(m):
    metric_keys = list(dict.fromkeys(k for r in m.records for k in r["metrics"]))
    rows = []
    for r in m.records:
        rows.append({"map": m.name, "variant": r["variant"], "x_name": m.x.name, "x": r["x"],
                     "y_name": m.y.name, "y": r["y"], "status": r["status"], "reason": r["reason"],
                     "newton_iterations": "" if r["newton_iterations"] is None else r["newton_iterations"],
                     "wall_s": f"{r['wall_s']:.4f}",
                     **{k: r["metrics"].get(k, "") for k in metric_keys}, "message": r["message"]})
    return rows


_FAILURE_MARKERS = ("X", "s", "^", "v", "D", "P", "*", "<", ">", "h", "p", "8")


def _positions(axis):
    """Evenly spaced plot positions for the grid values (log-spaced values stay readable)."""
    return {v: i for i, v in enumerate(axis.values)}


def _tick(v):
    return f"{v:g}"


def draw_map(path, m):
    """One panel per variant: a marker per grid point, green converged, red by failure class."""
    import matplotlib.pyplot as plt

    from fem_granular.output.plots import save

    reasons = list(dict.fromkeys(r["reason"] for r in m.records if r["status"] == FAILED))
    marker_of = {reason: _FAILURE_MARKERS[i % len(_FAILURE_MARKERS)] for i, reason in enumerate(reasons)}
    px, py = _positions(m.x), _positions(m.y)
    n = len(m.variants)
    fig, axes = plt.subplots(1, n, figsize=(0.55 * len(m.x.values) * n + 2.5 * n + 1.5,
                                            0.45 * len(m.y.values) + 2.8), squeeze=False, sharey=True)
    handles = {}
    for ax, variant in zip(axes[0], m.variants):
        for r in (r for r in m.records if r["variant"] == variant):
            X, Y = px[r["x"]], py[r["y"]]
            if r["status"] == CONVERGED:
                h = ax.scatter([X], [Y], marker="o", s=110, color="tab:green", edgecolor="k", zorder=3)
                handles.setdefault(CONVERGED, h)
                if m.metric and m.metric in r["metrics"]:
                    ax.annotate(f"{r['metrics'][m.metric]:.3g}", (X, Y), xytext=(0, 8), textcoords="offset points",
                                ha="center", fontsize=6.5, color="0.25")
            else:
                h = ax.scatter([X], [Y], marker=marker_of[r["reason"]], s=110, color="tab:red", edgecolor="k",
                               zorder=3)
                handles.setdefault(r["reason"], h)
        ax.set_xticks(range(len(m.x.values)), [_tick(v) for v in m.x.values], rotation=45, fontsize=8)
        ax.set_yticks(range(len(m.y.values)), [_tick(v) for v in m.y.values], fontsize=8)
        ax.set_xlim(-0.6, len(m.x.values) - 0.4)
        ax.set_ylim(-0.6, len(m.y.values) - 0.4 + 0.3)
        ax.set_xlabel(m.x.symbol)
        ax.set_title(variant, fontsize=9)
        ax.grid(alpha=0.25)
    axes[0][0].set_ylabel(m.y.symbol)
    # one label per handle, converged first (the first record drawn may be a failure)
    order = sorted(handles, key=lambda kind: kind != CONVERGED)
    labels = [CONVERGED + (f" (label: {m.metric})" if m.metric else "") if kind == CONVERGED else f"failed: {kind}"
              for kind in order]
    fig.legend([handles[k] for k in order], labels, loc="lower center", ncol=min(3, len(labels)), fontsize=8,
               bbox_to_anchor=(0.5, -0.02 - 0.035 * math.ceil(len(labels) / 3)))
    fig.suptitle(m.title, fontsize=10)
    fig.tight_layout()
    save(fig, path)


def boundary_lines(m):
    """Per variant and y value: which x values converged (the measured boundary, in words)."""
    lines = []
    for variant in m.variants:
        lines.append(f"- **{variant}**:")
        for y in m.y.values:
            row = [r for r in m.records if r["variant"] == variant and r["y"] == y]
            ok = [r["x"] for r in row if r["status"] == CONVERGED]
            failed = sorted({r["reason"] for r in row if r["status"] == FAILED})
            text = (f"converged at {m.x.name} in {{{', '.join(_tick(v) for v in ok)}}}" if ok else "nothing converged")
            if failed:
                text += f"; failed ({'; '.join(failed)}) elsewhere"
            lines.append(f"  - {m.y.name} = {_tick(y)}: {text}")
    return lines


def write_outputs(out_dir, scene, maps, quick=False, intro="", comm=MPI.COMM_WORLD):
    """``<map>.csv`` and ``<map>.png`` per map and one ``report.md``; rank 0 writes."""
    if comm.rank != 0:
        return
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    lines = [f"# Stability maps: {scene}" + (" (quick)" if quick else ""), ""]
    if intro:
        lines += [intro, ""]
    for m in maps:
        write_rows(out_dir / f"{m.name}.csv", _csv_rows(m))
        draw_map(out_dir / f"{m.name}.png", m)
        done = sum(r["status"] == CONVERGED for r in m.records)
        summary = (f"{m.x.name} ({m.x.symbol}) against {m.y.name} ({m.y.symbol}); {done} of {len(m.records)} "
                   f"points converged; {sum(r['wall_s'] for r in m.records):.1f} s in all.")
        lines += [f"## {m.title}", "", summary, ""]
        if m.notes:
            lines += [m.notes, ""]
        lines += boundary_lines(m) + ["", f"![{m.name}]({m.name}.png)", "", "Failures:", ""]
        failed = [r for r in m.records if r["status"] == FAILED]
        lines += [f"- [{r['variant']}] {m.x.name}={_tick(r['x'])}, {m.y.name}={_tick(r['y'])}: "
                  f"**{r['reason']}**: {r['message'][:400]}" for r in failed] or ["- none"]
        lines.append("")
    (out_dir / "report.md").write_text("\n".join(lines))
