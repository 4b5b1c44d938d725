"""Trajectory figures: reference, odometry-only and optimised trajectories, false loop factors in red and the
worst-measured factors drawn thick with their error."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

#: How many of a panel's worst-measured factors the figures draw thick.
WORST_FACTORS_MARKED = 3


@dataclass(frozen=True)
class TrajectoryPanel:
    """One optimised trajectory of a sequence and the loop factors behind it.

    ``estimate_xy`` (N, 2) metres; ``factor_pairs`` (M, 2) keyframe pairs
    (q, t), ``false_factor`` (M,) bool (reference-negative factors),
    ``factor_error_m`` (M,) their measurement's translation error against the
    reference relative pose (m) and ``worst_factors`` row positions into them
    of the factors to draw thick, worst first.
    """

    title: str
    estimate_xy: np.ndarray
    factor_pairs: np.ndarray
    false_factor: np.ndarray
    factor_error_m: np.ndarray
    worst_factors: np.ndarray
    ate_m: float


def plot_sequence_trajectories(
    seq: str, reference_xy: np.ndarray, odometry_xy: np.ndarray, odometry_ate_m: float,
    panels: list[TrajectoryPanel], path: str | Path,
) -> None:  # fmt: skip
    """One panel per optimised trajectory of sequence ``seq``, sharing axes.

    Each panel shows the (N, 2) reference (black), the odometry-only
    trajectory (grey, dashed) and the optimised one (blue). A false loop factor
    is a red segment joining the reference positions of its two keyframes
    (the places the factor claims are the same); true factors are thin green
    segments. The panel's worst factors are drawn thick in the same colours and
    annotated with their measurement error in metres.
    """
    columns = min(2, len(panels))
    rows = -(-len(panels) // columns)
    everything = np.vstack([reference_xy, odometry_xy, *(p.estimate_xy for p in panels)])
    low, high = everything.min(axis=0) - 1.0, everything.max(axis=0) + 1.0
    width = 6.5
    height = width * (high[1] - low[1]) / (high[0] - low[0])
    fig, axes = plt.subplots(
        rows, columns, figsize=(width * columns, (height + 1.0) * rows), squeeze=False, sharex=True, sharey=True
    )
    for ax in axes.flat[len(panels) :]:
        ax.set_visible(False)
    for ax, panel in zip(axes.flat, panels):
        pairs = np.asarray(panel.factor_pairs, dtype=np.int64).reshape(-1, 2)
        false = np.asarray(panel.false_factor, dtype=bool)
        segments = np.stack([reference_xy[pairs[:, 0]], reference_xy[pairs[:, 1]]], axis=1)
        ax.add_collection(LineCollection(segments[~false], colors="tab:green", lw=0.4, alpha=0.6, zorder=2))
        ax.add_collection(LineCollection(segments[false], colors="tab:red", lw=0.8, zorder=4))
        worst = np.asarray(panel.worst_factors, dtype=np.int64)
        colours = np.where(false[worst], "tab:red", "tab:green")
        ax.add_collection(LineCollection(segments[worst], colors=colours, lw=2.4, zorder=5))
        for segment, error_m in zip(segments[worst], np.asarray(panel.factor_error_m)[worst]):
            ax.annotate(f"{error_m:.2f} m", segment.mean(axis=0), fontsize=6, zorder=6, xytext=(3, 3),
                        textcoords="offset points")  # fmt: skip
        ax.plot(*reference_xy.T, color="k", lw=0.9, zorder=3)
        ax.plot(*odometry_xy.T, color="0.55", lw=0.9, ls="--", zorder=3)
        ax.plot(*panel.estimate_xy.T, color="tab:blue", lw=0.9, zorder=3)
        ax.set_title(
            f"{seq}, {panel.title}: ATE {panel.ate_m:.2f} m (odometry {odometry_ate_m:.2f} m), "
            f"{int(false.sum())} false / {int((~false).sum())} true factors",
            fontsize=8,
        )
        ax.set_xlim(low[0], high[0])
        ax.set_ylim(low[1], high[1])
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    handles = [
        Line2D([], [], color="k", lw=0.9, label="reference"),
        Line2D([], [], color="0.55", lw=0.9, ls="--", label="odometry only"),
        Line2D([], [], color="tab:blue", lw=0.9, label="optimised"),
        Line2D([], [], color="tab:red", lw=0.8, label="false loop factor (reference positions)"),
        Line2D([], [], color="tab:green", lw=0.4, label="true loop factor"),
        Line2D([], [], color="0.3", lw=2.4, label="worst measurements (error in m)"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    fig.savefig(path, dpi=150)
    plt.close(fig)
