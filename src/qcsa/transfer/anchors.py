"""Anchors and anchor-pair labels of the fixed-transfer validation (paper Sec. IV-B, HeLiPR paragraph; Table VI).

The transfer sequences are dense trajectories sampled every ``trajectory_spacing_m`` (1.0 m; their
keyframes). Along the reference trajectory of the query sequence a query anchor is taken every
``query_spacing_m`` (10.0 m) of path, along the database sequence a database anchor every
``database_spacing_m`` (5.0 m): the first keyframe at or past each multiple of the spacing, so the first
anchor is keyframe 0. A (query anchor, database anchor) pair is positive when the anchors' planar
reference distance is below ``positive_max_m`` (7.5 m) and a hard negative, for HN-acc, when it exceeds
``hard_negative_min_m`` (20.0 m); pairs in between are neither.

File ``anchors/<query>__<database>.npz``: ``query_anchors`` (Qa,) and ``database_anchors`` (Da,) int64
keyframe indices into the query and database sequences, ``distance_m`` (Qa, Da) float64 metres,
``positive`` and ``hard_negative`` (Qa, Da) bool.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from qcsa.config import AnchorConfig
from qcsa.io.atomic import atomic_write
from qcsa.io.errors import QcsaFormatError, SequenceFormatError
from qcsa.io.files import read_npz
from qcsa.io.sequence import planar_poses, read_keyframes
from qcsa.poses import path_length

ANCHOR_KEYS = ("query_anchors", "database_anchors", "distance_m", "positive", "hard_negative")
# Path lengths within this of a multiple of the spacing count as reaching it (a trajectory resampled at uniform
# arc length has chords a little shorter than its arcs), metres.
_ARC_TOLERANCE_M = 1e-3


class AnchorsFormatError(QcsaFormatError):
    """A transfer anchors file does not follow its format; the message names the file."""


def minimum_transfer_keyframes(n_max: int, segment_steps: str, cfg: AnchorConfig) -> int:
    """Keyframes a transfer sequence needs for one full segment of ``n_max`` positions from its first anchor: the
    segment steps one keyframe (``segment_steps`` "keyframes") or one query-anchor spacing ("anchors";
    :mod:`qcsa.transfer.evaluation`), so N >= (n_max - 1) step + 1."""
    step = 1 if segment_steps == "keyframes" else max(1, round(cfg.query_spacing_m / cfg.trajectory_spacing_m))
    return (n_max - 1) * step + 1


def require_transfer_keyframes(source: str, selected: int, minimum: int, spacing_m: float) -> None:
    """SequenceFormatError naming ``source`` when its ``selected`` keyframes (every ``spacing_m`` metres) are fewer
    than ``minimum`` (:func:`minimum_transfer_keyframes`)."""
    if selected < minimum:
        raise SequenceFormatError(
            f"{source}: {selected} keyframes every {spacing_m:g} m, too short for one transfer segment (at least "
            f"{minimum} = (qcsa.horizon[1] - 1) x the step of transfer.evaluation.segment_steps + 1)"
        )


def arc_length_samples(positions: np.ndarray, spacing_m: float) -> np.ndarray:
    """(A,) indices of the first of the (N, 2) positions at or past every multiple of ``spacing_m`` metres of
    path length, to within 1 mm (index 0 first; one index per multiple, none repeated)."""
    s = path_length(np.asarray(positions, dtype=np.float64))
    targets = np.arange(int(np.floor((s[-1] + _ARC_TOLERANCE_M) / spacing_m)) + 1) * spacing_m
    return np.unique(np.minimum(np.searchsorted(s, targets - _ARC_TOLERANCE_M), len(s) - 1))


@dataclass(frozen=True)
class TransferAnchors:
    """Anchors of one (query, database) evaluation and the labels of every anchor pair (module docstring)."""

    query_anchors: np.ndarray
    database_anchors: np.ndarray
    distance_m: np.ndarray
    positive: np.ndarray
    hard_negative: np.ndarray

    def save(self, path: str | Path) -> None:
        """Write the anchors to ``path`` (.npz) atomically."""
        with atomic_write(path) as handle:
            np.savez_compressed(handle, **{key: getattr(self, key) for key in ANCHOR_KEYS})

    @classmethod
    def load(cls, path: str | Path) -> "TransferAnchors":
        """Read an anchors file; errors name the file and the key."""
        arrays = read_npz(path, "transfer anchors file", ANCHOR_KEYS, AnchorsFormatError)
        shape = (len(arrays["query_anchors"]), len(arrays["database_anchors"]))
        for key, kind, expected in (
            ("query_anchors", "iu", shape[:1]), ("database_anchors", "iu", shape[1:]),
            ("distance_m", "f", shape), ("positive", "b", shape), ("hard_negative", "b", shape),
        ):
            if arrays[key].dtype.kind not in kind or arrays[key].shape != expected:
                raise AnchorsFormatError(
                    f"{path}: key '{key}' must be a {kind!r}-kind array of shape {expected} "
                    f"(got {arrays[key].dtype} of shape {arrays[key].shape})"
                )
        return cls(
            query_anchors=arrays["query_anchors"].astype(np.int64),
            database_anchors=arrays["database_anchors"].astype(np.int64),
            distance_m=arrays["distance_m"].astype(np.float64),
            positive=arrays["positive"],
            hard_negative=arrays["hard_negative"],
        )


def transfer_anchors(query_xy: np.ndarray, database_xy: np.ndarray, cfg: AnchorConfig) -> TransferAnchors:
    """Anchors and pair labels from the (Nq, 2) and (Nd, 2) planar reference keyframe positions, metres."""
    query = arc_length_samples(query_xy, cfg.query_spacing_m)
    database = arc_length_samples(database_xy, cfg.database_spacing_m)
    distance = np.linalg.norm(query_xy[query][:, None, :] - database_xy[database][None, :, :], axis=-1)
    return TransferAnchors(
        query_anchors=query,
        database_anchors=database,
        distance_m=distance,
        positive=distance < cfg.positive_max_m,
        hard_negative=distance > cfg.hard_negative_min_m,
    )


def sequence_anchors(query_keyframes: str | Path, database_keyframes: str | Path, cfg: AnchorConfig) -> TransferAnchors:
    """:func:`transfer_anchors` of two sequences given by their keyframes.parquet (reference poses)."""
    query_xy, database_xy = (planar_poses(read_keyframes(path), "ref")[:, :2] for path in (query_keyframes,
                                                                                          database_keyframes))
    return transfer_anchors(query_xy, database_xy, cfg)
