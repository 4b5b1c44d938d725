"""Evaluation metrics, each stating exactly what it computes."""

from __future__ import annotations

import numpy as np


def ate_xy_rmse(reference_xy: np.ndarray, estimate_xy: np.ndarray) -> float:
    """Absolute trajectory error: RMSE (metres) of the horizontal position error.

    Both (N, 2) trajectories are in the same world frame and start from the same
    anchored first pose (odometry is initialised at the reference's first pose
    and the pose graph fixes it there), so no alignment is applied. This equals
    evo's APE translation RMSE without alignment on the SE(2)-projected poses.
    """
    error = np.asarray(estimate_xy, dtype=np.float64) - np.asarray(reference_xy, dtype=np.float64)
    return float(np.sqrt(np.mean(np.sum(error**2, axis=1))))


def max_xy_error(reference_xy: np.ndarray, estimate_xy: np.ndarray) -> float:
    """Largest horizontal position error over the trajectory, metres."""
    error = np.asarray(estimate_xy, dtype=np.float64) - np.asarray(reference_xy, dtype=np.float64)
    return float(np.max(np.linalg.norm(error, axis=1)))
