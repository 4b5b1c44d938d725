"""Reference labels of one sequence (paper Sec. IV-B, "Reference labels").

Everything is computed from the reference trajectory of the keyframe table.
Distances are metres, angles degrees (argument names end in ``_deg``), times
seconds. Cluster and keyframe indices are int64.

Interpretations where the paper is brief:

* Reference loop pair (q, t), t < q: horizontal (xy) distance strictly below
  ``max_distance_m`` ("below 0.5 m"); geodesic SO(3) angle of the relative
  rotation at most ``max_rotation_deg`` ("within 12 deg"); ``stamp_q - stamp_t
  >= min_time_gap_s`` ("30 s minimum"); reference path length between the two
  keyframes ``>= min_path_gap_m`` ("a 3.0 m path-length gap" read as a minimum).
  Path length is the cumulative 3-D distance along the keyframe positions.
* Motion clusters: a cluster starts at a keyframe and takes every following
  keyframe until the path length since that first keyframe reaches
  ``cluster_size_m``; that keyframe starts the next cluster. Ids are 0, 1, ...
  without holes and non-decreasing in k, so a keyframe step longer than the
  cluster size still advances the id by exactly one.
* Reference-positive cluster pairs: the unique (c_q, c_t) of the loop pairs.
  The pair is unordered for lookups: (a, b) and (b, a) are the same pair.
* Reference segments: 8-connected components of the positive pairs in the
  (c_q, c_t) grid (two pairs are neighbours when both cluster ids differ by at
  most one). This keeps the band, a few clusters wide, that a revisit leaves
  along the diagonal in one segment and tolerates unequal progress on the two passes.
  Segment ids follow the raster order (c_q, then c_t) of each segment's first
  pair. Direction is the sign of the covariance of c_q and c_t over the
  segment: FORWARD (+1) when they increase together, REVERSE (-1) when c_t
  decreases as c_q increases, UNDIRECTED (0) when it is zero (a single pair or
  an axis-aligned run). A forward and a reverse run that touch form one segment.
* Candidate overlap: the path's valid pairs are mapped to cluster pairs and,
  per reference segment, the pairs inside it are read in path order. A run
  continues while consecutive in-segment pairs skip at most ``max_gap``
  clusters (Chebyshev distance in the cluster grid minus one); repeated
  consecutive cluster pairs count once. The matched count is the longest such
  run over all segments, counted in distinct cluster pairs. Matching ignores
  the candidate's direction s: a path crossing a band matches only a few pairs.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from functools import cached_property
from pathlib import Path

import numpy as np
import pandas as pd

from qcsa.config import LabelsConfig
from qcsa.io.atomic import atomic_write
from qcsa.io.errors import QcsaFormatError
from qcsa.io.files import read_npz
from qcsa.poses import path_length, planar_pairs_within, rotation_angle_between


class Direction(IntEnum):
    """Direction of a reference segment in the (c_q, c_t) grid."""

    REVERSE = -1
    UNDIRECTED = 0
    FORWARD = 1


class OverlapClass(IntEnum):
    """Label of a candidate segment path against the reference segments."""

    HARD_NEGATIVE = 0
    AMBIGUOUS = 1
    OVERLAP = 2


class LabelsFormatError(QcsaFormatError):
    """A labels file does not follow the expected format; the message names the file."""


def reference_loop_pairs(
    position: np.ndarray,
    quaternion: np.ndarray,
    stamp: np.ndarray,
    *,
    max_distance_m: float,
    max_rotation_deg: float,
    min_time_gap_s: float,
    min_path_gap_m: float,
) -> np.ndarray:
    """(L, 2) keyframe pairs (q, t), t < q, sorted by q then t, meeting all four rules.

    ``position`` is (N, 3) metres, ``quaternion`` (N, 4) (w, x, y, z), ``stamp``
    (N,) seconds. Distance is horizontal (xy) and strict; the other rules are
    inclusive (see the module docstring).
    """
    position = np.asarray(position, dtype=np.float64)
    stamp = np.asarray(stamp, dtype=np.float64)
    arc = path_length(position)
    t, q = planar_pairs_within(position[:, :2], max_distance_m).T  # t < q
    close = np.hypot(position[q, 0] - position[t, 0], position[q, 1] - position[t, 1]) < max_distance_m
    apart = np.abs(stamp[q] - stamp[t]) >= min_time_gap_s
    along = np.abs(arc[q] - arc[t]) >= min_path_gap_m
    keep = close & apart & along
    q, t = q[keep], t[keep]
    order = np.lexsort((t, q))
    q, t = q[order], t[order]
    quaternion = np.asarray(quaternion, dtype=np.float64)
    aligned = rotation_angle_between(quaternion[q], quaternion[t]) <= np.deg2rad(max_rotation_deg)
    return np.column_stack([q[aligned], t[aligned]]).astype(np.int64)


class MotionClusterTracker:
    """Motion clusters of a trajectory that grows one position at a time (the online Admitter's and, position by
    position, :func:`motion_clusters`).

    A keyframe opens a new cluster when its path length (m) reaches the current cluster's first keyframe's
    path length plus ``cluster_size_m``, so a keyframe's cluster depends only on the path up to it.
    """

    def __init__(self, cluster_size_m: float):
        self.cluster_size_m = cluster_size_m
        self.cluster_id: list[int] = []
        self._previous: np.ndarray | None = None
        self._arc = 0.0
        self._cluster_start_arc = 0.0

    def add(self, position: np.ndarray) -> int:
        """The cluster id of the next keyframe at ``position`` (3,), metres."""
        position = np.asarray(position, dtype=np.float64)
        if self._previous is None:
            self.cluster_id.append(0)
        else:
            self._arc += path_length(np.stack([self._previous, position]))[1]
            if self._arc >= self._cluster_start_arc + self.cluster_size_m:
                self._cluster_start_arc = self._arc
                self.cluster_id.append(self.cluster_id[-1] + 1)
            else:
                self.cluster_id.append(self.cluster_id[-1])
        self._previous = position
        return self.cluster_id[-1]


def motion_clusters(position: np.ndarray, *, cluster_size_m: float) -> np.ndarray:
    """(N,) motion-cluster id of each keyframe along the (N, 3) reference positions (m): the ids of a
    :class:`MotionClusterTracker` fed them in order, from the same path lengths computed in one pass."""
    position = np.asarray(position, dtype=np.float64)
    arcs = path_length(position).tolist() if len(position) else []  # path_length has one entry even for none
    cluster_id, current, start = [], 0, 0.0
    for k, arc in enumerate(arcs):
        if k and arc >= start + cluster_size_m:
            current, start = current + 1, arc
        cluster_id.append(current)
    return np.array(cluster_id, dtype=np.int64)


def positive_cluster_pairs(loop_pairs: np.ndarray, cluster_id: np.ndarray) -> np.ndarray:
    """(K, 2) unique cluster pairs (c_q, c_t) of the (L, 2) keyframe loop pairs, sorted."""
    loop_pairs = np.asarray(loop_pairs, dtype=np.int64).reshape(-1, 2)
    return np.unique(np.asarray(cluster_id, dtype=np.int64)[loop_pairs], axis=0)


def reference_segments(pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Segment id (K,) of each unique cluster pair in (K, 2) ``pairs`` and the (S,) directions.

    Segments are 8-connected components in the cluster grid, numbered in raster
    order; directions are :class:`Direction` values as int8.
    """
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    if len(pairs) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int8)
    # Graph of the K pairs (O(K) memory; the clusters x clusters grid is quadratic in the sequence length): an
    # edge to each pair found at one of the 8 neighbouring cells (or the same cell) by binary search on the
    # raster key, which orders pairs by c_q, then c_t, and leaves a free column on both sides of c_t.
    width = int(pairs[:, 1].max()) + 3
    key = (pairs[:, 0] + 1) * width + pairs[:, 1] + 1
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    source, target = [], []
    for offset in (d_a * width + d_b for d_a in (-1, 0, 1) for d_b in (-1, 0, 1)):
        position = np.minimum(np.searchsorted(sorted_key, key + offset), len(key) - 1)
        found = np.flatnonzero(sorted_key[position] == key + offset)
        source.append(found)
        target.append(order[position[found]])
    source, target = np.concatenate(source), np.concatenate(target)
    # scipy.sparse is imported here, not at the top: it adds ~0.1 s to the start of every job that imports labels.
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    graph = coo_matrix((np.ones(len(source), dtype=np.int8), (source, target)), shape=(len(key), len(key)))
    n_segments, component = connected_components(graph, directed=False)
    first_key = np.full(n_segments, np.iinfo(np.int64).max)
    np.minimum.at(first_key, component, key)
    raster_rank = np.empty(n_segments, dtype=np.int64)
    raster_rank[np.argsort(first_key)] = np.arange(n_segments)
    segment_id = raster_rank[component]
    # Sign of n * sum(ab) - sum(a) * sum(b), i.e. of the covariance, in exact integers.
    sums = [
        np.rint(np.bincount(segment_id, weights=w, minlength=n_segments)).astype(np.int64)
        for w in (None, pairs[:, 0], pairs[:, 1], pairs[:, 0] * pairs[:, 1])
    ]
    count, sum_a, sum_b, sum_ab = sums
    direction = np.sign(count * sum_ab - sum_a * sum_b).astype(np.int8)
    return segment_id, direction


_NPZ_KEYS = (
    "cluster_id",
    "loop_pairs",
    "positive_cluster_pairs",
    "segment_id",
    "segment_direction",
)


@dataclass(frozen=True, eq=False)
class ReferenceLabels:
    """The reference labels of one sequence (``labels/{seq}.npz``).

    ``cluster_id`` (N,) motion cluster per keyframe; ``loop_pairs`` (L, 2)
    keyframe pairs (q, t), t < q; ``positive_cluster_pairs`` (K, 2) unique
    (c_q, c_t); ``segment_id`` (K,) reference segment of each positive pair;
    ``segment_direction`` (S,) int8 :class:`Direction` per segment.
    """

    cluster_id: np.ndarray
    loop_pairs: np.ndarray
    positive_cluster_pairs: np.ndarray
    segment_id: np.ndarray
    segment_direction: np.ndarray

    @property
    def n_keyframes(self) -> int:
        return len(self.cluster_id)

    @property
    def n_clusters(self) -> int:
        return int(self.cluster_id[-1]) + 1 if len(self.cluster_id) else 0

    @property
    def n_segments(self) -> int:
        return len(self.segment_direction)

    def segments(self) -> list[np.ndarray]:
        """The (n_i, 2) cluster pairs of each segment, indexed by segment id."""
        return [self.positive_cluster_pairs[self.segment_id == s] for s in range(self.n_segments)]

    @cached_property
    def _sorted_keys(self) -> tuple[np.ndarray, np.ndarray]:
        keys = self._keys(self.positive_cluster_pairs[:, 0], self.positive_cluster_pairs[:, 1])
        order = np.argsort(keys)
        return keys[order], self.segment_id[order]

    def _keys(self, c_a: np.ndarray, c_b: np.ndarray) -> np.ndarray:
        return np.maximum(c_a, c_b) * self.n_clusters + np.minimum(c_a, c_b)

    def segment_of(self, c_a: np.ndarray, c_b: np.ndarray) -> np.ndarray:
        """Segment id of each unordered cluster pair (c_a, c_b), -1 when reference-negative."""
        c_a = np.asarray(c_a, dtype=np.int64)
        c_b = np.asarray(c_b, dtype=np.int64)
        for c in (c_a, c_b):
            if c.size and (c.min() < 0 or c.max() >= self.n_clusters):
                raise ValueError(f"cluster id out of range [0, {self.n_clusters})")
        keys, segment = self._sorted_keys
        if len(keys) == 0:
            return np.full(np.broadcast(c_a, c_b).shape, -1, dtype=np.int64)
        query = self._keys(c_a, c_b)
        pos = np.minimum(np.searchsorted(keys, query), len(keys) - 1)
        return np.where(keys[pos] == query, segment[pos], -1)

    def is_positive(self, c_a: np.ndarray, c_b: np.ndarray) -> np.ndarray:
        """Whether each unordered cluster pair (c_a, c_b) is reference-positive."""
        return self.segment_of(c_a, c_b) >= 0

    def clusters_of(self, keyframes: np.ndarray, valid: np.ndarray | None = None) -> np.ndarray:
        """Cluster id of each keyframe index where ``valid`` (default: everywhere), 0 elsewhere."""
        keyframes = np.asarray(keyframes, dtype=np.int64)
        valid = np.ones(keyframes.shape, dtype=bool) if valid is None else valid
        chosen = keyframes[valid]
        if chosen.size and (chosen.min() < 0 or chosen.max() >= self.n_keyframes):
            raise ValueError(f"valid keyframe index out of range [0, {self.n_keyframes})")
        return self.cluster_id[np.where(valid, keyframes, 0)]

    def save(self, path: str | Path) -> None:
        """Write the labels to ``path`` (.npz) atomically: no partial file on failure."""
        with atomic_write(path) as handle:
            np.savez_compressed(handle, **{key: getattr(self, key) for key in _NPZ_KEYS})

    @classmethod
    def load(cls, path: str | Path) -> "ReferenceLabels":
        """Read and validate a labels file; errors name the file and the key."""
        arrays = read_npz(path, "labels file", _NPZ_KEYS, LabelsFormatError)
        _validate(arrays, path)
        return cls(
            cluster_id=arrays["cluster_id"].astype(np.int64),
            loop_pairs=arrays["loop_pairs"].astype(np.int64),
            positive_cluster_pairs=arrays["positive_cluster_pairs"].astype(np.int64),
            segment_id=arrays["segment_id"].astype(np.int64),
            segment_direction=arrays["segment_direction"].astype(np.int8),
        )


def _validate(arrays: dict[str, np.ndarray], path: Path) -> None:
    """Check dtypes, shapes and index ranges of the arrays of a labels file (every key is present)."""

    def fail(key: str, expected: str) -> None:
        got = arrays[key]
        raise LabelsFormatError(
            f"{path}: key '{key}' must be {expected} (got {got.dtype} array of shape {got.shape})"
        )

    pair_keys = ("loop_pairs", "positive_cluster_pairs")
    for key in _NPZ_KEYS:
        value = arrays[key]
        if value.dtype.kind not in "iu":
            fail(key, "an integer array")
        if key in pair_keys and (value.ndim != 2 or value.shape[1] != 2):
            fail(key, "of shape (n, 2)")
        if key not in pair_keys and value.ndim != 1:
            fail(key, "one-dimensional")
    cluster = arrays["cluster_id"]
    steps = np.diff(cluster)
    if len(cluster) == 0 or cluster[0] != 0 or ((steps != 0) & (steps != 1)).any():
        fail("cluster_id", "non-empty, starting at 0 and non-decreasing in steps of 0 or 1")
    n_keyframes, n_clusters = len(cluster), int(cluster[-1]) + 1
    loops = arrays["loop_pairs"]
    ordered = (loops[:, 1] < loops[:, 0]).all()
    if loops.size and (loops.min() < 0 or loops.max() >= n_keyframes or not ordered):
        fail("loop_pairs", f"pairs (q, t) with 0 <= t < q < {n_keyframes}")
    pairs = arrays["positive_cluster_pairs"]
    if pairs.size and (pairs.min() < 0 or pairs.max() >= n_clusters):
        fail("positive_cluster_pairs", f"cluster ids in [0, {n_clusters})")
    segment, direction = arrays["segment_id"], arrays["segment_direction"]
    if len(segment) != len(pairs):
        fail("segment_id", f"of length {len(pairs)} (one per positive cluster pair)")
    if segment.size and (segment.min() < 0 or segment.max() >= len(direction)):
        fail("segment_id", f"segment ids in [0, {len(direction)})")
    if not np.isin(direction, [-1, 0, 1]).all():
        fail("segment_direction", "values in {-1, 0, 1}")


def labels_from_keyframes(keyframes: pd.DataFrame, config: LabelsConfig) -> ReferenceLabels:
    """Reference labels of a keyframe table (columns of ``qcsa.io.sequence``) under ``config``."""
    position = keyframes[["ref_x", "ref_y", "ref_z"]].to_numpy(dtype=np.float64)
    quaternion = keyframes[["ref_qw", "ref_qx", "ref_qy", "ref_qz"]].to_numpy(dtype=np.float64)
    loops = reference_loop_pairs(
        position,
        quaternion,
        keyframes["stamp"].to_numpy(dtype=np.float64),
        max_distance_m=config.loop_max_distance_m,
        max_rotation_deg=config.loop_max_rotation_deg,
        min_time_gap_s=config.loop_min_time_gap_s,
        min_path_gap_m=config.loop_min_path_gap_m,
    )
    cluster = motion_clusters(position, cluster_size_m=config.cluster_size_m)
    pairs = positive_cluster_pairs(loops, cluster)
    segment, direction = reference_segments(pairs)
    return ReferenceLabels(cluster, loops, pairs, segment, direction)


def _path_arrays(
    query_idx: np.ndarray, db_idx: np.ndarray, valid: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Same-shape int64 index arrays and a boolean validity mask (all True when None)."""
    query_idx = np.asarray(query_idx, dtype=np.int64)
    db_idx = np.asarray(db_idx, dtype=np.int64)
    valid = np.ones(query_idx.shape, dtype=bool) if valid is None else np.asarray(valid, dtype=bool)
    if not query_idx.shape == db_idx.shape == valid.shape:
        raise ValueError(
            f"query_idx {query_idx.shape}, db_idx {db_idx.shape} and valid {valid.shape} "
            "must have the same shape"
        )
    return query_idx, db_idx, valid


def classify_overlap(
    labels: ReferenceLabels,
    query_idx: np.ndarray,
    db_idx: np.ndarray,
    valid: np.ndarray | None = None,
    *,
    min_pairs: int,
    max_gap: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Overlap class (P,) int8 :class:`OverlapClass` and matched cluster-pair count (P,).

    ``query_idx`` and ``db_idx`` are (P, h) keyframe indices of P candidate
    paths; ``valid`` (P, h) masks unused positions (e.g. for h below the
    maximum). OVERLAP: matched >= ``min_pairs``; AMBIGUOUS: 1 .. min_pairs-1;
    HARD_NEGATIVE: 0. Runs are defined in the module docstring.
    """
    query_idx, db_idx, valid = _path_arrays(query_idx, db_idx, valid)
    if query_idx.ndim != 2 or query_idx.shape[1] == 0:
        raise ValueError(f"query_idx and db_idx must be (P, h) with h >= 1, got {query_idx.shape}")
    c_q = labels.clusters_of(query_idx, valid)
    c_t = labels.clusters_of(db_idx, valid)
    segment = np.where(valid, labels.segment_of(c_q, c_t), -1)
    n_paths, horizon = segment.shape
    # previous[p, i]: last position j < i with the same segment id as position i, or -1
    # (only read where position i is matched).
    same = (segment[:, :, None] == segment[:, None, :]) & np.tri(horizon, k=-1, dtype=bool)
    previous = np.where(same.any(axis=2), horizon - 1 - np.argmax(same[:, :, ::-1], axis=2), -1)
    run = np.zeros((n_paths, horizon), dtype=np.int64)
    rows = np.arange(n_paths)
    for i in range(horizon):
        j = np.maximum(previous[:, i], 0)
        step = np.maximum(np.abs(c_q[:, i] - c_q[rows, j]), np.abs(c_t[:, i] - c_t[rows, j]))
        continues = (previous[:, i] >= 0) & (step - 1 <= max_gap)
        run[:, i] = np.where(continues, run[rows, j] + (step > 0), 1) * (segment[:, i] >= 0)
    matched = run.max(axis=1, initial=0)
    classes = np.where(
        matched >= min_pairs,
        OverlapClass.OVERLAP,
        np.where(matched > 0, OverlapClass.AMBIGUOUS, OverlapClass.HARD_NEGATIVE),
    ).astype(np.int8)
    return classes, matched


def likelihood_sample_masks(
    labels: ReferenceLabels,
    query_idx: np.ndarray,
    db_idx: np.ndarray,
    valid: np.ndarray | None = None,
    *,
    min_cluster_gap: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Masks of the scores that fit f+ and f_HN, same shape as the keyframe index arrays.

    f+: the cluster pair is reference-positive. f_HN: it is reference-negative
    and |c_q - c_t| > ``min_cluster_gap``. Invalid entries are in neither.
    """
    query_idx, db_idx, valid = _path_arrays(query_idx, db_idx, valid)
    c_q = labels.clusters_of(query_idx, valid)
    c_t = labels.clusters_of(db_idx, valid)
    positive = labels.is_positive(c_q, c_t) & valid
    hard_negative = ~positive & valid & (np.abs(c_q - c_t) > min_cluster_gap)
    return positive, hard_negative
