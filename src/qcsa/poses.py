"""Pose conventions shared by every stage.

Quaternions are stored as ``(w, x, y, z)`` with unit norm; angles are radians
unless a name ends in ``_deg``; positions are metres. A planar pose is an
``(x, y, yaw)`` row. Every function is vectorised over a leading axis.
"""

from __future__ import annotations

import numpy as np

#: Relative widening of the KD-tree radius in :func:`planar_pairs_within`, so float rounding inside the tree
#: never drops a pair a caller's exact test keeps.
_SEARCH_SLACK = 1e-9


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angle(s) wrapped to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def yaw_to_quaternion(yaw: np.ndarray) -> np.ndarray:
    """(N,) yaw about +z -> (N, 4) quaternions (w, x, y, z)."""
    half = 0.5 * np.asarray(yaw, dtype=np.float64)
    zeros = np.zeros_like(half)
    return np.stack([np.cos(half), zeros, zeros, np.sin(half)], axis=-1)


def quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    """(N, 4) quaternions (w, x, y, z) -> (N, 3, 3) rotation matrices."""
    q = np.asarray(q, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=-2,
    )


def quaternion_to_yaw(q: np.ndarray) -> np.ndarray:
    """(N, 4) quaternions -> (N,) heading of the rotated x axis in the xy plane."""
    rot = quaternion_to_matrix(q)
    return np.arctan2(rot[..., 1, 0], rot[..., 0, 0])


def rotation_angle_between(q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
    """Geodesic SO(3) angle (radians, in [0, pi]) between rotations q_a and q_b.

    Broadcasts over leading axes, so ``q_a[:, None]`` against ``q_b[None]`` gives
    the full pairwise matrix.
    """
    q_a = np.asarray(q_a, dtype=np.float64)
    q_b = np.asarray(q_b, dtype=np.float64)
    q_a = q_a / np.linalg.norm(q_a, axis=-1, keepdims=True)
    q_b = q_b / np.linalg.norm(q_b, axis=-1, keepdims=True)
    dot = np.abs(np.sum(q_a * q_b, axis=-1))
    return 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))


def path_length(positions: np.ndarray) -> np.ndarray:
    """(N, D) positions -> (N,) cumulative travelled distance from the first one, metres."""
    positions = np.asarray(positions, dtype=np.float64)
    steps = np.linalg.norm(np.diff(positions, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])


def planar_pairs_within(xy: np.ndarray, radius_m: float) -> np.ndarray:
    """(P, 2) int64 index pairs (i, j), i < j, of the (N, 2) positions (metres) that may lie within
    ``radius_m`` of each other: every such pair, plus possibly a few just beyond it (the KD-tree radius is wider
    by one part in 10^9), so a caller applies its own exact distance test. O(N log N + P) time and memory where
    the N x N distance matrix needs O(N^2)."""
    from scipy.spatial import cKDTree  # 0.7 s to import; most importers of this module never search

    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    if len(xy) < 2:
        return np.zeros((0, 2), dtype=np.int64)
    radius = float(radius_m) * (1.0 + _SEARCH_SLACK) + _SEARCH_SLACK
    return cKDTree(xy).query_pairs(radius, output_type="ndarray").astype(np.int64).reshape(-1, 2)


def se2_relative(pose_a: np.ndarray, pose_b: np.ndarray) -> np.ndarray:
    """Pose of b expressed in the frame of a, for (..., 3) planar poses (x, y, yaw)."""
    pose_a = np.asarray(pose_a, dtype=np.float64)
    pose_b = np.asarray(pose_b, dtype=np.float64)
    dx = pose_b[..., 0] - pose_a[..., 0]
    dy = pose_b[..., 1] - pose_a[..., 1]
    c, s = np.cos(pose_a[..., 2]), np.sin(pose_a[..., 2])
    return np.stack(
        [c * dx + s * dy, -s * dx + c * dy, wrap_angle(pose_b[..., 2] - pose_a[..., 2])], axis=-1
    )


def se2_compose(pose_a: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """Pose a followed by the relative motion delta (both (..., 3) planar poses)."""
    pose_a = np.asarray(pose_a, dtype=np.float64)
    delta = np.asarray(delta, dtype=np.float64)
    c, s = np.cos(pose_a[..., 2]), np.sin(pose_a[..., 2])
    return np.stack(
        [
            pose_a[..., 0] + c * delta[..., 0] - s * delta[..., 1],
            pose_a[..., 1] + s * delta[..., 0] + c * delta[..., 1],
            wrap_angle(pose_a[..., 2] + delta[..., 2]),
        ],
        axis=-1,
    )


def se2_integrate(start: np.ndarray, deltas: np.ndarray) -> np.ndarray:
    """Chain (N-1, 3) relative motions from a (3,) start pose -> (N, 3) poses."""
    start = np.asarray(start, dtype=np.float64)
    deltas = np.asarray(deltas, dtype=np.float64).reshape(-1, 3)
    yaw = start[2] + np.concatenate([[0.0], np.cumsum(deltas[:, 2])])
    c, s = np.cos(yaw[:-1]), np.sin(yaw[:-1])
    steps = np.stack([c * deltas[:, 0] - s * deltas[:, 1], s * deltas[:, 0] + c * deltas[:, 1]], -1)
    xy = start[:2] + np.concatenate([np.zeros((1, 2)), np.cumsum(steps, axis=0)])
    return np.column_stack([xy, wrap_angle(yaw)])


def se2_inverse(poses: np.ndarray) -> np.ndarray:
    """(..., 3) inverses of (..., 3) planar poses: the world origin in each pose's frame."""
    return se2_relative(poses, np.zeros_like(poses))


def se2_adjoint(poses: np.ndarray) -> np.ndarray:
    """(..., 3, 3) adjoint maps of (..., 3) planar poses in GTSAM's tangent order (x, y, theta):
    ``T exp(xi) = exp(Ad_T xi) T``."""
    poses = np.asarray(poses, dtype=np.float64)
    c, s = np.cos(poses[..., 2]), np.sin(poses[..., 2])
    adjoint = np.zeros((*poses.shape[:-1], 3, 3))
    adjoint[..., 0, 0], adjoint[..., 0, 1], adjoint[..., 0, 2] = c, -s, poses[..., 1]
    adjoint[..., 1, 0], adjoint[..., 1, 1], adjoint[..., 1, 2] = s, c, -poses[..., 0]
    adjoint[..., 2, 2] = 1.0
    return adjoint


def se2_log(poses: np.ndarray) -> np.ndarray:
    """(..., 3) SE(2) logarithm (GTSAM's ``Pose2.Logmap``) of (..., 3) planar poses: (V^-1 t, theta)."""
    poses = np.asarray(poses, dtype=np.float64)
    theta = wrap_angle(poses[..., 2])
    small = np.abs(theta) < 1e-6
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(safe) / safe)  # sin(theta) / theta
    b = np.where(small, theta / 2.0, (1.0 - np.cos(safe)) / safe)  # (1 - cos(theta)) / theta
    x, y = poses[..., 0], poses[..., 1]
    norm = a**2 + b**2
    return np.stack([(a * x + b * y) / norm, (a * y - b * x) / norm, theta], axis=-1)


def transform_to_se2(transform: np.ndarray) -> np.ndarray:
    """(..., 4, 4) rigid transforms -> (..., 3) planar poses (x, y, yaw of the rotated x axis)."""
    transform = np.asarray(transform, dtype=np.float64)
    yaw = np.arctan2(transform[..., 1, 0], transform[..., 0, 0])
    return np.stack([transform[..., 0, 3], transform[..., 1, 3], yaw], axis=-1)


def relative_pose_error(measured: np.ndarray, reference: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Translation (m) and rotation (deg) error of (M, 3) planar relative poses against the reference.

    Both are poses of t in the frame of q. The error is the relative motion
    between the two: its translation norm and absolute yaw.
    """
    error = se2_relative(reference, measured)
    return np.hypot(error[..., 0], error[..., 1]), np.rad2deg(np.abs(wrap_angle(error[..., 2])))


def reference_relative_poses(reference_poses: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """(M, 3) reference pose of t in the frame of q for (M, 2) pairs, from (N, 3) planar poses."""
    reference_poses = np.asarray(reference_poses, dtype=np.float64)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    return se2_relative(reference_poses[pairs[:, 0]], reference_poses[pairs[:, 1]])


def transform_points(points: np.ndarray, transform: np.ndarray) -> np.ndarray:
    """(N, 3) float64 points moved by a 4 x 4 rigid transform, R p + t.

    Written as three scaled columns summed in a fixed order rather than ``points @ R.T``: BLAS kernels (and their
    last bits) follow the CPU, and the gate thresholds distances computed from these points.
    """
    points = np.asarray(points, dtype=np.float64)
    transform = np.asarray(transform, dtype=np.float64)
    rotation, translation = transform[:3, :3], transform[:3, 3]
    moved = points[:, 0:1] * rotation[:, 0] + points[:, 1:2] * rotation[:, 1]
    return moved + points[:, 2:3] * rotation[:, 2] + translation
