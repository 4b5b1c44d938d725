"""Score matrices of a descriptor family: every keyframe against its valid past, or against another sequence.

Scores are "lower is better". Entry ``[q, t]`` of a within-sequence matrix is
valid only for ``t <= q - exclusion`` (the database is the past beyond the
exclusion window); every other entry is NaN. A cross-sequence matrix (queries
of one sequence against the keyframes of another) is valid everywhere. Yaw
estimates (radians, the rotation taking the database scan onto the query; NaN
where the family gives none) come with every score.

Queries are scored in blocks (:func:`score_blocks`) for both storages of
:mod:`qcsa.scores.storage`: :func:`score_matrix` fills the dense matrices,
:func:`paths_score_file` keeps only the pairs a "paths" file stores and never
holds the N x N matrix. Top-M retrieval is :mod:`qcsa.scores.retrieval`'s.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from qcsa.descriptors.base import Descriptor
from qcsa.scores.retrieval import take_pairs, top_m
from qcsa.scores.storage import ScoreFile, StoredPairs
from qcsa.segments import anchored_paths

#: Queries scored per call of ``Descriptor.distances`` (bounds memory and work only).
QUERY_BLOCK = 256


def exclusion_mask(n: int, exclusion: int) -> np.ndarray:
    """(n, n) bool: True where database index t <= query index q - exclusion."""
    q, t = np.indices((n, n))
    return t <= q - exclusion


def score_matrix(
    descriptor: Descriptor,
    descriptors: np.ndarray,
    exclusion: int,
    query_block: int = QUERY_BLOCK,
    on_block: Callable[[int, np.ndarray, np.ndarray], None] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Within-sequence (N, N) float32 scores and yaw estimates, NaN outside the valid past.

    Queries are scored in blocks of ``query_block`` (:func:`score_blocks`), so
    about half the pairs are never computed; ``on_block(start, scores, yaw)``
    sees every block, as in :func:`paths_score_file`.
    """
    n = len(descriptors)
    scores = np.full((n, n), np.nan, dtype=np.float32)
    yaw = np.full((n, n), np.nan, dtype=np.float32)
    for start, stop, block_scores, block_yaw in score_blocks(descriptor, descriptors, exclusion, query_block):
        if on_block is not None:
            on_block(start, block_scores, block_yaw)
        scores[start:stop, : block_scores.shape[1]] = block_scores
        yaw[start:stop, : block_yaw.shape[1]] = block_yaw
    return scores, yaw


def score_blocks(descriptor: Descriptor, descriptors: np.ndarray, exclusion: int, query_block: int = QUERY_BLOCK):
    """Yield (start, stop, scores, yaw): float32 (stop - start, P) rows of queries start..stop-1 of the
    within-sequence matrix, NaN outside the valid past.

    Each block is scored against only the database prefix P = stop - exclusion
    that some query of the block may use; blocks without any valid pair are
    skipped. Both storages score through these blocks, so their values are the
    same floats.
    """
    if exclusion < 0:
        raise ValueError(f"exclusion must be >= 0, got {exclusion}")
    n = len(descriptors)
    for start in range(0, n, query_block):
        stop = min(start + query_block, n)
        past = stop - exclusion  # database t <= q - exclusion for the block's last query q = stop - 1
        if past <= 0:
            continue
        block_scores, block_yaw = descriptor.distances(descriptors[start:stop], descriptors[:past])
        check_distances(descriptor, block_scores, block_yaw, (stop - start, past))
        invalid = np.arange(past)[None, :] > np.arange(start, stop)[:, None] - exclusion
        scores = np.where(invalid, np.nan, np.asarray(block_scores, dtype=np.float32))
        yaw = np.where(invalid, np.nan, np.asarray(block_yaw, dtype=np.float32))
        yield start, stop, scores, yaw


def cross_score_matrix(
    descriptor: Descriptor, queries: np.ndarray, database: np.ndarray, query_block: int = QUERY_BLOCK
) -> tuple[np.ndarray, np.ndarray]:
    """Cross-sequence (Nq, Nd) float32 scores and yaw estimates of every query against every database keyframe."""
    scores = np.empty((len(queries), len(database)), dtype=np.float32)
    yaw = np.empty(scores.shape, dtype=np.float32)
    for start in range(0, len(queries), query_block):
        stop = min(start + query_block, len(queries))
        block_scores, block_yaw = descriptor.distances(queries[start:stop], database)
        check_distances(descriptor, block_scores, block_yaw, (stop - start, len(database)))
        scores[start:stop], yaw[start:stop] = block_scores, block_yaw
    return scores, yaw


def check_distances(descriptor: Descriptor, scores: np.ndarray, yaw: np.ndarray, shape: tuple[int, int]) -> None:
    """ValueError naming the family when what its ``distances`` returned is not (scores, yaw) of ``shape``
    without NaN scores (the batch score jobs and :mod:`qcsa.online` check every call)."""
    name = type(descriptor).__name__
    for what, array in (("scores", scores), ("yaw", yaw)):
        if np.shape(array) != shape:
            raise ValueError(f"{name}.distances returned {what} of shape {np.shape(array)}, expected {shape}")
    if np.isnan(scores).any():
        raise ValueError(f"{name}.distances returned NaN scores; a family must score every pair it is given")


def null_sample_keys(n: int, exclusion: int, count: int, rng: np.random.Generator) -> np.ndarray:
    """Sorted flat keys q * n + t of ``count`` valid pairs (t <= q - exclusion) of an n-keyframe sequence, drawn
    uniformly without replacement; every valid pair when there are at most ``count``.

    Valid pairs are ranked in key order (row by row), so the full set comes out
    in the order of ``np.nonzero`` on the dense matrix.
    """
    per_query = np.maximum(np.arange(n, dtype=np.int64) - exclusion + 1, 0)
    first = np.concatenate([[0], np.cumsum(per_query)])  # rank of the pair (q, 0)
    total = int(first[-1])
    ranks = np.arange(total) if total <= count else np.sort(rng.choice(total, size=count, replace=False))
    q = np.searchsorted(first, ranks, side="right") - 1
    return q * n + (ranks - first[q])


def paths_score_file(
    name: str,
    seq: str,
    descriptor: Descriptor,
    descriptors: np.ndarray,
    exclusion: int,
    *,
    m: int,
    directions: list[int] | tuple[int, ...],
    h_max: int,
    null_pairs: int,
    rng: np.random.Generator,
    query_block: int = QUERY_BLOCK,
    on_block: Callable[[int, np.ndarray, np.ndarray], None] | None = None,
) -> ScoreFile:
    """The "paths" score file of descriptor ``name`` on sequence ``seq``, never holding the N x N matrix.

    Each query block of :func:`score_blocks` gives its rows' top-m (ties to the
    lower index, as :func:`top_m`), then the block's rows of every candidate path
    of the anchors scored so far (paths reach h_max - 1 rows past their anchor)
    and of the null sample (:func:`null_sample_keys`) are kept and the block is
    dropped. Memory: one block (query_block x N) plus the kept pairs. ``on_block(start, scores, yaw)`` sees
    every scored block before it is dropped (SeqSLAM's search, :mod:`qcsa.admission.seqslam`).
    """
    n = len(descriptors)
    null_keys = null_sample_keys(n, exclusion, null_pairs, rng)
    topm_idx = np.full((n, m), -1, dtype=np.int64)
    topm_score = np.full((n, m), np.nan, dtype=np.float32)
    topm_yaw = np.full((n, m), np.nan, dtype=np.float32)
    kept: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    for start, stop, scores, yaw in score_blocks(descriptor, descriptors, exclusion, query_block):
        if on_block is not None:
            on_block(start, scores, yaw)
        padded = np.pad(scores, ((0, 0), (0, max(m - scores.shape[1], 0))), constant_values=np.nan)
        idx, best = top_m(padded, m)
        topm_idx[start:stop], topm_score[start:stop] = idx, best
        topm_yaw[start:stop] = take_pairs(yaw, idx)  # idx < P: the padding is NaN, never chosen
        first = max(0, start - h_max + 1)
        paths = anchored_paths(
            np.arange(first, stop), topm_idx[first:stop], directions, (1, h_max),
            n_query=n, n_database=n, exclusion=exclusion,
        )  # fmt: skip
        in_block = paths.exists & (paths.query_idx >= start) & (paths.query_idx < stop)
        path_keys = paths.query_idx[in_block] * n + paths.db_idx[in_block]
        null_block = null_keys[np.searchsorted(null_keys, start * n) : np.searchsorted(null_keys, stop * n)]
        keys = np.unique(np.concatenate([path_keys, null_block]))
        rows, columns = keys // n - start, keys % n
        kept.append((keys, scores[rows, columns], yaw[rows, columns]))
    keys, pair_scores, pair_yaw = (
        np.concatenate([block[i] for block in kept]) if kept else np.zeros(0, dtype=dtype)
        for i, dtype in enumerate((np.int64, np.float32, np.float32))
    )
    null = np.isin(keys, null_keys, assume_unique=True)
    pairs = StoredPairs(n, keys, pair_scores, pair_yaw, null, int(h_max), tuple(int(d) for d in directions))
    return ScoreFile(name, seq, seq, exclusion, None, None, topm_idx, topm_score, topm_yaw, pairs)


def sequence_score_file(
    name: str,
    seq: str,
    descriptor: Descriptor,
    descriptors: np.ndarray,
    exclusion: int,
    *,
    m: int,
    storage: str,
    directions: list[int] | tuple[int, ...],
    h_max: int,
    null_pairs: int,
    rng: np.random.Generator,
    on_block: Callable[[int, np.ndarray, np.ndarray], None] | None = None,
) -> ScoreFile:
    """The within-sequence score file of descriptor ``name`` on ``seq`` in ``storage`` ("dense": the matrices, or
    "paths": :func:`paths_score_file`); ``on_block(start, scores, yaw)`` sees every scored block in either."""
    if storage == "paths":
        return paths_score_file(name, seq, descriptor, descriptors, exclusion, m=m, directions=directions, h_max=h_max,
                                null_pairs=null_pairs, rng=rng, on_block=on_block)  # fmt: skip
    scores, yaw = score_matrix(descriptor, descriptors, exclusion, on_block=on_block)
    return ScoreFile.from_matrix(name, seq, seq, exclusion, scores, yaw, m)
