"""Candidate segment paths and segment scores of QCSA (paper Sec. III-C, Eqs. 3-6).

For query q, retrieved candidate t_m (rank m < M), direction s and horizon h
the path is {(q + i, t_m + s i)}, i = 0 .. h-1. A path exists when each of its
pairs lies in the sequence and has its database index at least ``exclusion``
keyframes older than its query index (t_m + s i <= q + i - exclusion);
candidates missing from the top-M (index -1) have no paths. A path's score
T is the sum of its pair LLRs; a query's best segment maximises T over m, s
and h in [n_min, n_max], the first maximum in (m, s, h) order on ties.
:func:`anchored_paths` builds the same paths for a subset of anchor queries
against another sequence (no exclusion; both sides may step ``stride``
keyframes per pair), as the fixed-transfer evaluation needs.

Every query is handled at once: the path positions form (N, M, S, n_max)
index arrays, the pair values are one look-up in the score file (either
storage, :mod:`qcsa.scores.storage`), and the score of every horizon is a cumulative
sum along the last axis.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

#: Position of each representative role on a path of horizon h.
REPRESENTATIVE_POSITIONS = {
    "first": lambda h: np.zeros_like(h),
    "middle": lambda h: (h - 1) // 2,
    "last": lambda h: h - 1,
}


@dataclass(frozen=True, eq=False)
class SegmentPaths:
    """Every position of every candidate path: (N, M, S, n_max) arrays.

    ``query_idx`` and ``db_idx`` are int64 keyframe indices (0 where the
    position does not exist), ``exists`` is True where the position and every
    earlier position of its path exist (so a path of horizon h exists iff
    ``exists[..., h - 1]``). ``directions`` are the s values of axis 2.
    """

    query_idx: np.ndarray
    db_idx: np.ndarray
    exists: np.ndarray
    directions: tuple[int, ...]
    n_min: int
    n_max: int

    @property
    def n_queries(self) -> int:
        return self.query_idx.shape[0]

    def horizon_exists(self) -> np.ndarray:
        """(N, M, S, n_max) bool: the path of horizon h = index + 1 exists and n_min <= h."""
        usable = self.exists.copy()
        usable[..., : self.n_min - 1] = False
        return usable


def segment_paths(
    topm_idx: np.ndarray, directions: list[int] | tuple[int, ...], horizon: tuple[int, int], exclusion: int
) -> SegmentPaths:
    """The candidate paths of every query of a within-sequence top-M table (N, M) of database indices."""
    topm_idx = np.asarray(topm_idx, dtype=np.int64)
    if topm_idx.ndim != 2:
        raise ValueError(f"topm_idx must be (N, M), got shape {topm_idx.shape}")
    n = topm_idx.shape[0]
    return anchored_paths(np.arange(n), topm_idx, directions, horizon, n_query=n, n_database=n, exclusion=exclusion)


def anchored_paths(
    query_start: np.ndarray,
    candidates: np.ndarray,
    directions: list[int] | tuple[int, ...],
    horizon: tuple[int, int],
    *,
    n_query: int,
    n_database: int,
    stride: int = 1,
    exclusion: int | None = None,
) -> SegmentPaths:
    """The paths {(q_j + stride i, t_jm + s stride i)} of N anchor queries q_j (N,) and their candidates (N, M).

    Indices are keyframes of a query sequence of ``n_query`` and a database of
    ``n_database`` keyframes (one sequence when ``exclusion`` is given: then
    every database index must also be at least ``exclusion`` older than its
    query index). :func:`segment_paths` is the case q_j = j, stride 1.
    """
    query_start = np.asarray(query_start, dtype=np.int64)
    topm_idx = np.asarray(candidates, dtype=np.int64)
    n_min, n_max = int(horizon[0]), int(horizon[1])
    if topm_idx.ndim != 2 or query_start.shape != topm_idx.shape[:1]:
        raise ValueError(f"need (N,) query anchors and (N, M) candidates, got {query_start.shape}, {topm_idx.shape}")
    if not 1 <= n_min <= n_max:
        raise ValueError(f"horizon must be [n_min, n_max] with 1 <= n_min <= n_max, got {horizon}")
    if not directions or any(s not in (1, -1) for s in directions):
        raise ValueError(f"directions must be a non-empty list of +1/-1, got {directions}")
    if stride < 1:
        raise ValueError(f"stride must be a positive number of keyframes, got {stride}")
    i = np.arange(n_max) * stride
    s = np.asarray(directions, dtype=np.int64)
    query_idx = query_start[:, None, None, None] + i  # (N, 1, 1, n_max)
    db_idx = topm_idx[:, :, None, None] + s[:, None] * i  # (N, M, S, n_max)
    query_idx = np.broadcast_to(query_idx, db_idx.shape)
    present = (topm_idx[:, :, None, None] >= 0) & (query_idx < n_query) & (db_idx >= 0) & (db_idx < n_database)
    if exclusion is not None:
        present &= db_idx <= query_idx - exclusion
    exists = np.logical_and.accumulate(present, axis=-1)
    return SegmentPaths(
        query_idx=np.where(exists, query_idx, 0),
        db_idx=np.where(exists, db_idx, 0),
        exists=exists,
        directions=tuple(int(d) for d in directions),
        n_min=n_min,
        n_max=n_max,
    )


def pair_values(
    paths: SegmentPaths, lookup: np.ndarray | Callable[[np.ndarray, np.ndarray], np.ndarray],
    rows: np.ndarray | None = None,
) -> np.ndarray:
    """(N, M, S, n_max) float64 value of every existing path position, NaN elsewhere.

    ``lookup`` is a matrix indexed ``[q, t]`` or a function of (q, t) index
    arrays returning their values (:meth:`qcsa.scores.storage.ScoreFile.values`, which
    answers for either score storage); a function is asked only about existing
    positions. ``rows`` (the shape of ``paths.query_idx``) names the row that
    holds each position's query keyframe, for values of only some query rows
    (the streaming admitter's look-ahead window); by default the row is the
    query index itself.
    """
    rows = paths.query_idx if rows is None else rows
    if callable(lookup):
        values = np.full(paths.exists.shape, np.nan)
        values[paths.exists] = lookup(rows[paths.exists], paths.db_idx[paths.exists])
        return values
    values = np.asarray(lookup)[rows, paths.db_idx].astype(np.float64)
    return np.where(paths.exists, values, np.nan)


def path_scores(paths: SegmentPaths, pair_llr: np.ndarray) -> np.ndarray:
    """(N, M, S, n_max) T of every path: entry h - 1 is the path of horizon h, -inf where it does not exist.

    ``pair_llr`` holds the LLR of every path position (any value where the
    position does not exist).
    """
    cumulative = np.cumsum(np.where(paths.exists, pair_llr, 0.0), axis=-1)
    return np.where(paths.horizon_exists(), cumulative, -np.inf)


@dataclass(frozen=True, eq=False)
class BestSegments:
    """The best segment pi*(q) of every query (Eq. 6).

    ``z`` (N,) float64 T*(q) = Z_q, -inf for a query without any path; ``rank``
    (N,) the candidate index m, ``direction`` (N,) s, ``horizon`` (N,) h, all
    -1 / 0 where the query has no path.
    """

    z: np.ndarray
    rank: np.ndarray
    direction: np.ndarray
    horizon: np.ndarray

    @property
    def has_segment(self) -> np.ndarray:
        return np.isfinite(self.z)

    def representatives(self, paths: SegmentPaths, roles: list[str]) -> dict[str, np.ndarray]:
        """Representative pairs of the best segments of the queries that have one.

        Returns ``anchor`` (R,) query of the segment, ``q``/``t`` (R,) the pair,
        ``role`` (R,) its role name and ``rank`` (R,) the candidate index m;
        ordered by anchor, then by ``roles``. A pair repeated within one segment
        (middle = first on short paths) appears once, under its first role.
        """
        unknown = [role for role in roles if role not in REPRESENTATIVE_POSITIONS]
        if unknown:
            raise ValueError(f"unknown representative roles {unknown}; known: {list(REPRESENTATIVE_POSITIONS)}")
        anchors = np.flatnonzero(self.has_segment)
        s_axis = np.argmax(self.direction[anchors][:, None] == np.asarray(paths.directions)[None, :], axis=1)
        positions = np.stack([REPRESENTATIVE_POSITIONS[role](self.horizon[anchors]) for role in roles], axis=1)
        m = self.rank[anchors][:, None]
        anchor = np.broadcast_to(anchors[:, None], positions.shape)
        q = paths.query_idx[anchor, m, s_axis[:, None], positions]
        t = paths.db_idx[anchor, m, s_axis[:, None], positions]
        first_of_pair = np.ones(positions.shape, dtype=bool)
        for j in range(1, len(roles)):
            first_of_pair[:, j] = ~(positions[:, :j] == positions[:, j : j + 1]).any(axis=1)
        role = np.broadcast_to(np.array(roles, dtype=object), positions.shape)
        keep = first_of_pair.ravel()
        return {
            "anchor": anchor.ravel()[keep],
            "q": q.ravel()[keep],
            "t": t.ravel()[keep],
            "role": role.ravel()[keep],
            "rank": np.broadcast_to(m, positions.shape).ravel()[keep],
        }


def best_segments(paths: SegmentPaths, scores: np.ndarray) -> BestSegments:
    """Best segment per query from the (N, M, S, n_max) path scores of :func:`path_scores`."""
    n, n_m, n_s, n_h = scores.shape
    flat = scores.reshape(n, -1)
    best = np.argmax(flat, axis=1)  # first maximum in (m, s, h) order
    z = flat[np.arange(n), best]
    m, s_axis, h_index = np.unravel_index(best, (n_m, n_s, n_h))
    found = np.isfinite(z)
    directions = np.asarray(paths.directions, dtype=np.int64)
    return BestSegments(
        z=np.where(found, z, -np.inf),
        rank=np.where(found, m, -1),
        direction=np.where(found, directions[s_axis], 0),
        horizon=np.where(found, h_index + 1, 0),
    )


def path_positions(paths: SegmentPaths, h: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(P, h) query and database indices and validity of every path of horizon h, P = N * M * S.

    Rows follow the C order of (q, m, s); validity is False on every position
    of a path that does not exist.
    """
    exists = np.broadcast_to(paths.exists[..., h - 1 : h], paths.exists[..., :h].shape)
    n_paths = int(np.prod(paths.exists.shape[:-1]))
    return (
        paths.query_idx[..., :h].reshape(n_paths, h),
        paths.db_idx[..., :h].reshape(n_paths, h),
        exists.reshape(n_paths, h),
    )
