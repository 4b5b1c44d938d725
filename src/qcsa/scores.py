"""Score matrices, top-M retrieval with the recent-frame exclusion, and retrieval quality.

Scores are "lower is better". Entry ``[q, t]`` of a within-sequence matrix is
valid only for ``t <= q - exclusion`` (the database is the past beyond the
exclusion window); every other entry is NaN. A cross-sequence matrix (queries
of one sequence against the keyframes of another) is valid everywhere. Yaw
estimates (radians, the rotation taking the database scan onto the query; NaN
where the family gives none) come with every score.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from qcsa.descriptors.base import Descriptor
from qcsa.io.atomic import atomic_write
from qcsa.io.errors import QcsaFormatError
from qcsa.io.files import read_npz

#: Queries scored per call of ``Descriptor.distances`` (bounds memory and work only).
QUERY_BLOCK = 256


def exclusion_mask(n: int, exclusion: int) -> np.ndarray:
    """(n, n) bool: True where database index t <= query index q - exclusion."""
    q, t = np.indices((n, n))
    return t <= q - exclusion


def score_matrix(
    descriptor: Descriptor, descriptors: np.ndarray, exclusion: int, query_block: int = QUERY_BLOCK
) -> tuple[np.ndarray, np.ndarray]:
    """Within-sequence (N, N) float32 scores and yaw estimates, NaN outside the valid past.

    Queries are scored in blocks of ``query_block``, each against only the
    database prefix some query of the block may use, so about half the pairs
    are never computed.
    """
    if exclusion < 0:
        raise ValueError(f"exclusion must be >= 0, got {exclusion}")
    n = len(descriptors)
    scores = np.full((n, n), np.nan, dtype=np.float32)
    yaw = np.full((n, n), np.nan, dtype=np.float32)
    for start in range(0, n, query_block):
        stop = min(start + query_block, n)
        past = stop - exclusion  # database t <= q - exclusion for the block's last query q = stop - 1
        if past <= 0:
            continue
        block_scores, block_yaw = descriptor.distances(descriptors[start:stop], descriptors[:past])
        _check_result(descriptor, block_scores, block_yaw, (stop - start, past))
        scores[start:stop, :past] = block_scores
        yaw[start:stop, :past] = block_yaw
    valid = exclusion_mask(n, exclusion)
    scores[~valid] = np.nan
    yaw[~valid] = np.nan
    return scores, yaw


def cross_score_matrix(
    descriptor: Descriptor, queries: np.ndarray, database: np.ndarray, query_block: int = QUERY_BLOCK
) -> tuple[np.ndarray, np.ndarray]:
    """Cross-sequence (Nq, Nd) float32 scores and yaw estimates of every query against every database keyframe."""
    scores = np.empty((len(queries), len(database)), dtype=np.float32)
    yaw = np.empty(scores.shape, dtype=np.float32)
    for start in range(0, len(queries), query_block):
        stop = min(start + query_block, len(queries))
        block_scores, block_yaw = descriptor.distances(queries[start:stop], database)
        _check_result(descriptor, block_scores, block_yaw, (stop - start, len(database)))
        scores[start:stop], yaw[start:stop] = block_scores, block_yaw
    return scores, yaw


def _check_result(descriptor: Descriptor, scores: np.ndarray, yaw: np.ndarray, shape: tuple[int, int]) -> None:
    name = type(descriptor).__name__
    for what, array in (("scores", scores), ("yaw", yaw)):
        if np.shape(array) != shape:
            raise ValueError(f"{name}.distances returned {what} of shape {np.shape(array)}, expected {shape}")
    if np.isnan(scores).any():
        raise ValueError(f"{name}.distances returned NaN scores; a family must score every pair it is given")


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


_SCORE_ARRAYS = ("scores", "yaw", "topm_idx", "topm_score", "topm_yaw")
_SCORE_KEYS = ("descriptor", "query_seq", "database_seq", "exclusion", *_SCORE_ARRAYS)


class ScoreFormatError(QcsaFormatError):
    """A score file does not follow its format; the message names the file."""


@dataclass(frozen=True, eq=False)
class ScoreFile:
    """One ``scores/{descriptor}/{seq}.npz`` (or a cross-sequence file).

    ``scores``, ``yaw`` float32 (Nq, Nd); ``topm_idx`` int64 (Nq, M) database
    indices (-1 = none), ``topm_score`` and ``topm_yaw`` float32 (Nq, M).
    ``exclusion`` is the recent-frame exclusion of a within-sequence matrix
    (``query_seq == database_seq``) and -1 for a cross-sequence one.
    """

    descriptor: str
    query_seq: str
    database_seq: str
    exclusion: int
    scores: np.ndarray
    yaw: np.ndarray
    topm_idx: np.ndarray
    topm_score: np.ndarray
    topm_yaw: np.ndarray

    @classmethod
    def from_matrix(
        cls,
        descriptor: str,
        query_seq: str,
        database_seq: str,
        exclusion: int,
        scores: np.ndarray,
        yaw: np.ndarray,
        m: int,
    ) -> "ScoreFile":
        """Attach the top-m retrieval (indices, scores, yaw) to a score matrix."""
        idx, best = top_m(scores, m)
        return cls(descriptor, query_seq, database_seq, exclusion, scores, yaw, idx, best, take_pairs(yaw, idx))

    @property
    def is_cross_sequence(self) -> bool:
        return self.exclusion < 0

    def save(self, path: str | Path) -> None:
        """Write the file atomically: no partial file on failure."""
        with atomic_write(path) as handle:
            np.savez_compressed(
                handle,
                descriptor=np.array(self.descriptor),
                query_seq=np.array(self.query_seq),
                database_seq=np.array(self.database_seq),
                exclusion=np.array(self.exclusion, dtype=np.int64),
                **{key: getattr(self, key) for key in _SCORE_ARRAYS},
            )

    @classmethod
    def load(cls, path: str | Path) -> "ScoreFile":
        """Read and check a score file; errors name the file and the key."""
        arrays = read_npz(path, "score file", _SCORE_KEYS, ScoreFormatError)
        matrix_shape = arrays["scores"].shape
        if len(matrix_shape) != 2 or arrays["yaw"].shape != matrix_shape:
            raise ScoreFormatError(
                f"{path}: 'scores' and 'yaw' must be (Nq, Nd) matrices of one shape, "
                f"got {matrix_shape} and {arrays['yaw'].shape}"
            )
        top_shape = arrays["topm_idx"].shape
        if len(top_shape) != 2 or top_shape[0] != matrix_shape[0] or any(
            arrays[key].shape != top_shape for key in ("topm_score", "topm_yaw")
        ):
            raise ScoreFormatError(f"{path}: 'topm_idx', 'topm_score', 'topm_yaw' must be ({matrix_shape[0]}, M)")
        return cls(
            descriptor=str(arrays["descriptor"]),
            query_seq=str(arrays["query_seq"]),
            database_seq=str(arrays["database_seq"]),
            exclusion=int(arrays["exclusion"]),
            scores=arrays["scores"].astype(np.float32),
            yaw=arrays["yaw"].astype(np.float32),
            topm_idx=arrays["topm_idx"].astype(np.int64),
            topm_score=arrays["topm_score"].astype(np.float32),
            topm_yaw=arrays["topm_yaw"].astype(np.float32),
        )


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
