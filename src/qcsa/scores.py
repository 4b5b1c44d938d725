"""Score matrices, top-M retrieval with the recent-frame exclusion, and retrieval quality.

Scores are "lower is better". Entry ``[q, t]`` of a within-sequence matrix is
valid only for ``t <= q - exclusion`` (the database is the past beyond the
exclusion window); every other entry is NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from qcsa.descriptors.base import Descriptor


def exclusion_mask(n: int, exclusion: int) -> np.ndarray:
    """(n, n) bool: True where database index t <= query index q - exclusion."""
    q, t = np.indices((n, n))
    return t <= q - exclusion


def score_matrix(
    descriptor: Descriptor, descriptors: np.ndarray, exclusion: int
) -> tuple[np.ndarray, np.ndarray]:
    """Within-sequence (N, N) float32 scores and yaw estimates, NaN outside the valid past."""
    scores, yaw = descriptor.distances(descriptors, descriptors)
    valid = exclusion_mask(len(descriptors), exclusion)
    return (
        np.where(valid, scores, np.nan).astype(np.float32),
        np.where(valid, yaw, np.nan).astype(np.float32),
    )


def top_m(scores: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Per query, the m lowest valid scores: (N, m) database indices (-1 = none) and scores (NaN = none).

    Ties are broken by the lower database index.
    """
    filled = np.where(np.isnan(scores), np.inf, scores)
    order = np.argsort(filled, axis=1, kind="stable")[:, :m]
    best = np.take_along_axis(filled, order, axis=1)
    missing = ~np.isfinite(best)
    return np.where(missing, -1, order), np.where(missing, np.nan, best).astype(np.float32)


@dataclass(frozen=True)
class RetrievalQuality:
    """Top-1 outcome over queries that have a true revisit in the valid past."""

    revisit_queries: int
    recall_at_1: float
    wrong_far_top1: float


def retrieval_quality(
    positions_xy: np.ndarray,
    top1: np.ndarray,
    exclusion: int,
    revisit_radius_m: float,
    wrong_far_m: float,
) -> RetrievalQuality:
    """Recall@1 and the wrong-far rate of top-1 retrieval, from reference positions.

    A query q has a true revisit when some keyframe t <= q - exclusion lies
    within ``revisit_radius_m`` (horizontal, any heading). Among those queries,
    recall@1 is the share whose top-1 lies within ``revisit_radius_m`` and the
    wrong-far rate the share whose top-1 lies farther than ``wrong_far_m``
    (a look-alike place). Rates are NaN when no query has a revisit.
    """
    positions_xy = np.asarray(positions_xy, dtype=np.float64)
    n = len(positions_xy)
    distance = np.linalg.norm(positions_xy[:, None, :] - positions_xy[None, :, :], axis=-1)
    has_revisit = (exclusion_mask(n, exclusion) & (distance <= revisit_radius_m)).any(axis=1)
    has_revisit &= top1 >= 0
    count = int(has_revisit.sum())
    if count == 0:
        return RetrievalQuality(0, float("nan"), float("nan"))
    queries = np.flatnonzero(has_revisit)
    top1_distance = distance[queries, top1[queries]]
    return RetrievalQuality(
        count,
        float(np.mean(top1_distance <= revisit_radius_m)),
        float(np.mean(top1_distance > wrong_far_m)),
    )
