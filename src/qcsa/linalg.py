"""Stacked matrix products and 3 x 3 solves in NumPy's own elementwise loops, never BLAS or LAPACK.

BLAS and LAPACK pick their kernels (and so their last bits) by CPU; code whose results are thresholded uses these
instead (docs/architecture.md, "The same bits on every machine").
"""

from __future__ import annotations

import numpy as np


def stacked_matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Products of stacked matrices (..., i, j) x (..., j, k) in NumPy's own loops (``einsum``, not BLAS, whose
    kernels and last bits follow the CPU)."""
    return np.einsum("...ij,...jk->...ik", a, b)


def rigid_inverses(transforms: np.ndarray) -> np.ndarray:
    """(..., 4, 4) inverses (R^T, -R^T t) of rigid transforms in elementwise arithmetic: R^T t as three scaled
    columns summed in a fixed order, as :func:`qcsa.poses.transform_points` moves points."""
    transforms = np.asarray(transforms, dtype=np.float64)
    rotation_t = np.swapaxes(transforms[..., :3, :3], -1, -2)
    translation = transforms[..., :3, 3]
    inverse = np.zeros_like(transforms)
    inverse[..., :3, :3] = rotation_t
    rotated = translation[..., 0:1] * rotation_t[..., :, 0] + translation[..., 1:2] * rotation_t[..., :, 1]
    inverse[..., :3, 3] = -(rotated + translation[..., 2:3] * rotation_t[..., :, 2] + 0.0)
    inverse[..., 3, 3] = 1.0
    return inverse


def symmetric_3x3_quadratic_inverse(matrices: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """(P,) r^T C^-1 r of (P, 3) vectors r and (P, 3, 3) symmetric positive-definite matrices C.

    Through the adjugate (C^-1 = adj(C) / det(C)) in elementwise arithmetic, not LAPACK, whose kernels follow the
    CPU.
    """
    c = np.asarray(matrices, dtype=np.float64)
    r = np.asarray(vectors, dtype=np.float64)
    a, b, d = c[:, 0, 0], c[:, 0, 1], c[:, 0, 2]
    e, f, i = c[:, 1, 1], c[:, 1, 2], c[:, 2, 2]
    adj_00, adj_01, adj_02 = e * i - f * f, d * f - b * i, b * f - d * e
    adj_11, adj_12, adj_22 = a * i - d * d, b * d - a * f, a * e - b * b
    determinant = a * adj_00 + b * adj_01 + d * adj_02
    x, y, z = r[:, 0], r[:, 1], r[:, 2]
    quadratic = (
        adj_00 * x * x + adj_11 * y * y + adj_22 * z * z
        + 2.0 * (adj_01 * x * y + adj_02 * x * z + adj_12 * y * z)
    )  # fmt: skip
    return quadratic / determinant
