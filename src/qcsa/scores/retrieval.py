"""Top-M retrieval from score matrices and its quality against the reference positions.

Scores are "lower is better" and NaN where a pair is not valid (:mod:`qcsa.scores.compute`); the top-M of a
query are its M lowest valid scores, ties to the lower database index, -1 / NaN where it has fewer. Every
top-M of the project (the score files, the online admitter, the transfer evaluation) is :func:`top_m`'s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from qcsa.poses import planar_pairs_within


def top_m(scores: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Per query, the m lowest valid scores: (N, m) database indices (-1 = none) and scores (NaN = none).

    Ties are broken by the lower database index.
    """
    filled = np.where(np.isnan(scores), np.inf, scores)
    order = np.argsort(filled, axis=1, kind="stable")[:, :m]
    best = np.take_along_axis(filled, order, axis=1)
    missing = ~np.isfinite(best)
    return np.where(missing, -1, order), np.where(missing, np.nan, best).astype(np.float32)


def take_pairs(values: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """(N, m) float32 entries ``values[q, idx[q, j]]``, NaN where ``idx`` is -1 (e.g. the yaw of the top-M)."""
    taken = np.take_along_axis(values, np.maximum(idx, 0), axis=1)
    return np.where(idx >= 0, taken, np.nan).astype(np.float32)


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
    top1 = np.asarray(top1)
    t, q = planar_pairs_within(positions_xy, revisit_radius_m).T  # t < q
    close = np.linalg.norm(positions_xy[q] - positions_xy[t], axis=-1) <= revisit_radius_m
    has_revisit = np.full(len(positions_xy), exclusion <= 0)  # exclusion 0: t = q itself is a revisit
    has_revisit[q[close & (t <= q - exclusion)]] = True
    has_revisit &= top1 >= 0
    count = int(has_revisit.sum())
    if count == 0:
        return RetrievalQuality(0, float("nan"), float("nan"))
    queries = np.flatnonzero(has_revisit)
    top1_distance = np.linalg.norm(positions_xy[queries] - positions_xy[top1[queries]], axis=-1)
    return RetrievalQuality(
        count,
        float(np.mean(top1_distance <= revisit_radius_m)),
        float(np.mean(top1_distance > wrong_far_m)),
    )
