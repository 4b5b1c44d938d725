"""Figures of the dataset (matplotlib, Agg backend)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from qcsa.labels import ReferenceLabels  # noqa: E402


def plot_reference_trajectories(
    sequences: list[tuple[str, np.ndarray, ReferenceLabels]], path: str | Path
) -> None:
    """One panel per sequence: the (N, 2) reference trajectory in grey and, per
    reference segment, its query-side and database-side keyframes in one colour
    joined by thin lines (the analogue of the paper's Fig. 2, bottom). All
    panels share the same axes, so the sequences can be compared in place."""
    columns = min(3, len(sequences))
    rows = -(-len(sequences) // columns)
    everything = np.vstack([xy for _, xy, _ in sequences])
    low, high = everything.min(axis=0) - 1.0, everything.max(axis=0) + 1.0
    width = 5.0
    height = width * (high[1] - low[1]) / (high[0] - low[0])
    fig, axes = plt.subplots(
        rows, columns, figsize=(width * columns, (height + 0.8) * rows), squeeze=False, sharex=True, sharey=True
    )
    colours = plt.get_cmap("tab20")
    for ax in axes.flat[len(sequences) :]:
        ax.set_visible(False)
    for ax, (name, xy, labels) in zip(axes.flat, sequences):
        ax.plot(xy[:, 0], xy[:, 1], color="0.7", lw=0.8, zorder=1)
        ax.plot(*xy[0], marker="o", color="k", ms=4, zorder=3)
        loops = labels.loop_pairs
        segment_of_loop = labels.segment_of(labels.cluster_id[loops[:, 0]], labels.cluster_id[loops[:, 1]])
        for segment in range(labels.n_segments):
            members = loops[segment_of_loop == segment]
            colour = colours(segment % 20)
            ax.add_collection(
                LineCollection(np.stack([xy[members[:, 0]], xy[members[:, 1]]], 1), colors=[colour], lw=0.4)
            )
            ax.scatter(*xy[np.unique(members)].T, s=4, color=colour, zorder=2)
        ax.set_title(f"{name}: {labels.n_segments} reference segments", fontsize=9)
        ax.set_xlim(low[0], high[0])
        ax.set_ylim(low[1], high[1])
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def plot_world_top_view(
    footprints: np.ndarray,
    categories: np.ndarray,
    extent: tuple[float, float, float, float],
    trajectories: list[tuple[str, np.ndarray]],
    path: str | Path,
) -> None:
    """Top view of the world: (K, 4) box footprints (xmin, ymin, xmax, ymax, metres)
    coloured by category, the room ``extent`` (xmin, ymin, xmax, ymax) and the
    reference trajectories drawn over it."""
    fig, ax = plt.subplots(figsize=(9, 6))
    names = sorted(set(categories.tolist()))
    palette = dict(zip(names, plt.get_cmap("Set2").colors))
    for name in names:
        x0, y0, x1, y1 = footprints[categories == name].T
        corners = np.stack(
            [np.stack([x0, y0], -1), np.stack([x1, y0], -1), np.stack([x1, y1], -1), np.stack([x0, y1], -1)], 1
        )
        ax.add_collection(PolyCollection(corners, facecolors=palette[name], edgecolors="none"))
        ax.plot([], [], "s", color=palette[name], label=name)
    for seq, xy in trajectories:
        ax.plot(xy[:, 0], xy[:, 1], lw=0.8, label=seq)
    xmin, ymin, xmax, ymax = extent
    ax.add_patch(Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, fill=False, color="k", lw=1))
    ax.set_xlim(xmin - 1, xmax + 1)
    ax.set_ylim(ymin - 1, ymax + 1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)
