"""Matplotlib figures shared by the scenes (drawn on rank 0, Agg backend, saved atomically)."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from fem_granular.output.run_dir import writing  # noqa: E402

COLOURS = plt.rcParams["axes.prop_cycle"].by_key()["color"]


def save(fig, path):
    path = Path(path)
    try:
        writing(path, lambda tmp: fig.savefig(tmp, format=path.suffix[1:], dpi=130, bbox_inches="tight"))
    finally:
        plt.close(fig)


def profile_panels(path, panels, curves, depth_label="y", title=""):
    """Profiles across a layer, depth on the vertical axis as in the papers' figures.

    ``panels``: [(field, axis label), ...]; ``curves``: [{"label", "colour", "dashed", "y",
    "fields": {field: values}}, ...] (a curve lacking a field is not drawn in that panel).
    """
    fig, axes = plt.subplots(1, len(panels), figsize=(3.2 * len(panels), 4.2), sharey=True)
    axes = list(axes) if len(panels) > 1 else [axes]
    for ax, (field, label) in zip(axes, panels):
        for curve in curves:
            if field not in curve["fields"]:
                continue
            ax.plot(curve["fields"][field], curve["y"], color=curve["colour"],
                    linestyle="--" if curve.get("dashed") else "-", linewidth=1.4,
                    label=curve["label"])
        ax.set_xlabel(label)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel(depth_label)
    handles, labels = [], []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 6), frameon=False,
               bbox_to_anchor=(0.5, -0.02 - 0.04 * (len(labels) > 6)))
    if title:
        fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    save(fig, path)


def scalar_chart(path, x, x_label, series, title="", logx=False, logy=False, curves=None, curve_label=""):
    """One panel per scalar against a swept parameter: ``series`` = {name: values}. ``curves`` (one value
    per point: a second swept parameter) draws one labelled line per distinct value instead of one line."""
    names = list(series)
    cols = min(3, len(names))
    rows = -(-len(names) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 2.8 * rows), squeeze=False)
    groups = list(dict.fromkeys(curves)) if curves is not None else [None]
    for ax, name in zip(axes.flat, names):
        for group in groups:
            pick = [i for i in range(len(x)) if curves is None or curves[i] == group]
            label = None if group is None else f"{curve_label} = {group}"
            ax.plot([x[i] for i in pick], [series[name][i] for i in pick], "o-", label=label)
        if curves is not None and ax is axes.flat[0]:
            ax.legend(fontsize=7)
        ax.set_xlabel(x_label)
        ax.set_title(name, fontsize=9)
        ax.grid(alpha=0.3)
        if logx:
            ax.set_xscale("log")
        if logy:
            ax.set_yscale("log")
    for ax in list(axes.flat)[len(names):]:
        ax.set_visible(False)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    save(fig, path)
