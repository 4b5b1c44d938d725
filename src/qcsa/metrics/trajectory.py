"""Trajectory metrics (paper Sec. IV-B, "Metrics"): the absolute trajectory error and its summaries, metres.

Estimate and reference are (N, 2) horizontal positions in the same world frame, anchored at the same first pose,
so no alignment is applied.
"""

from __future__ import annotations

import numpy as np


def ate_xy_rmse(reference_xy: np.ndarray, estimate_xy: np.ndarray) -> float:
    """Absolute trajectory error: RMSE (metres) of the horizontal position error.

    Both (N, 2) trajectories are in the same world frame and start from the same
    anchored first pose (odometry is initialised at the reference's first pose
    and the pose graph fixes it there), so no alignment is applied. This equals
    evo's APE translation RMSE without alignment on the SE(2)-projected poses.
    """
    reference_xy, estimate_xy = _trajectories(reference_xy, estimate_xy)
    error = estimate_xy - reference_xy
    return float(np.sqrt(np.mean(np.sum(error**2, axis=1))))


def max_xy_error(reference_xy: np.ndarray, estimate_xy: np.ndarray) -> float:
    """Largest horizontal position error over the trajectory, metres."""
    reference_xy, estimate_xy = _trajectories(reference_xy, estimate_xy)
    return float(np.max(np.linalg.norm(estimate_xy - reference_xy, axis=1)))


def _trajectories(reference_xy: np.ndarray, estimate_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    reference_xy = np.asarray(reference_xy, dtype=np.float64)
    estimate_xy = np.asarray(estimate_xy, dtype=np.float64)
    if reference_xy.ndim != 2 or reference_xy.shape[1] != 2 or len(reference_xy) == 0:
        raise ValueError(f"trajectories must be non-empty (N, 2) positions, got {reference_xy.shape}")
    if estimate_xy.shape != reference_xy.shape:
        raise ValueError(
            f"estimate {estimate_xy.shape} and reference {reference_xy.shape} differ in shape"
        )
    return reference_xy, estimate_xy


def ate_summary(per_sequence_ate: np.ndarray) -> tuple[float, float]:
    """(mean, worst) of per-sequence ATE values, metres (the paper's ATE mu/max)."""
    values = np.asarray(per_sequence_ate, dtype=np.float64)
    if values.ndim != 1 or len(values) == 0:
        raise ValueError(f"need a non-empty (S,) array of per-sequence ATE, got shape {values.shape}")
    return float(values.mean()), float(values.max())
