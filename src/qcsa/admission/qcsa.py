"""QCSA admission (paper Sec. III-E, Algorithm 1) on one test sequence.

Per query: the best segment pi*(q) under the fold's LLR map; abstain when
Z_q < a_delta; otherwise its representative pairs (first/middle/last by
default) go to the shared G-ICP gate and the passing ones become loop factors
with the G-ICP relative pose. After a factor is accepted at anchor query q,
representative pairs on the same motion-cluster pair are suppressed (no G-ICP,
no factor) up to anchor q + ``suppression_frames``. Queries are processed in
keyframe order, as online.

The gate is shared and cached: the proposals are the representatives of
every query that triggers at the loosest configured delta, registered once,
and each operating point's delta decides which of them the policy asks for. G-ICP/q counts only the
evaluations the policy makes (triggered, not suppressed). Motion clusters for
suppression are computed from the odometry, the trajectory a robot has online.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import pandas as pd

from qcsa.admission.factors import FactorSet, SequenceInputs, keyframe_pairs, pairs_among, sequence_factors
from qcsa.admission.proposals import PROPOSAL_COLUMNS, validate_proposals
from qcsa.calibration import FoldCalibration, LlrMap
from qcsa.config import GateConfig
from qcsa.labels import motion_clusters
from qcsa.scores.storage import ScoreFile
from qcsa.segments import BestSegments, SegmentPaths, best_segments, pair_values, path_scores, segment_paths


def query_segments(
    score_file: ScoreFile, llr_map: LlrMap, *, directions: list[int], horizon: tuple[int, int]
) -> tuple[SegmentPaths, BestSegments]:
    """Candidate paths and best segment of every query of a within-sequence score file."""
    if score_file.is_cross_sequence:
        raise ValueError(f"{score_file.descriptor}: QCSA needs a within-sequence score file")
    paths = segment_paths(score_file.topm_idx, directions, horizon, score_file.exclusion)
    scores = path_scores(paths, llr_map(pair_values(paths, score_file.values)))
    return paths, best_segments(paths, scores)


def representative_table(
    score_file: ScoreFile,
    llr_map: LlrMap,
    *,
    directions: list[int],
    horizon: tuple[int, int],
    roles: list[str],
) -> pd.DataFrame:
    """Representative pairs of every query's best segment in proposal columns, plus ``z`` (Z_q of the anchor).

    ``segment_id`` is the anchor query; ``rank`` the candidate's rank (1-based);
    ``score`` and ``yaw`` the descriptor's score and yaw of the pair itself.
    Rows are ordered by anchor, then by ``roles``.
    """
    paths, best = query_segments(score_file, llr_map, directions=directions, horizon=horizon)
    return segment_representatives(score_file, paths, best, roles)


def segment_representatives(
    score_file: ScoreFile, paths: SegmentPaths, best: BestSegments, roles: list[str], database_offset: int = 0
) -> pd.DataFrame:
    """:func:`representative_table` of given paths and best segments (whose indices ``score_file`` scores):
    ``segment_id`` is the path row of the anchor, ``t`` the database index plus ``database_offset`` (a
    cross-sequence pair's database scan follows the query scans in the gate's scan store)."""
    reps = best.representatives(paths, roles)
    q, t = reps["q"], reps["t"]
    table = pd.DataFrame(
        {
            "seq": score_file.query_seq,
            "q": q,
            "t": t + database_offset,
            "rank": reps["rank"] + 1,
            "score": score_file.values(q, t).astype(np.float64),
            "yaw": score_file.yaws(q, t).astype(np.float64),
            "segment_id": reps["anchor"],
            "role": reps["role"].astype(str),
        }
    )
    table = validate_proposals(table, f"QCSA representatives of {score_file.descriptor}/{score_file.query_seq}")
    table["z"] = best.z[reps["anchor"]]
    return table


log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SegmentSettings:
    """The segment keys of ``qcsa:`` in the config: path directions (+1/-1), the horizon [n_min, n_max]
    (pairs) and the representative roles."""

    directions: list[int]
    horizon: tuple[int, int]
    representatives: list[str]


@dataclass(frozen=True, eq=False)
class Trigger:
    """Every query's best-segment representatives (with ``z``) and the fold's boundary a_delta."""

    representatives: pd.DataFrame
    boundary: float

    @property
    def reaches(self) -> np.ndarray:
        """(R,) bool: which representatives belong to a query whose Z_q reaches a_delta."""
        return self.representatives["z"].to_numpy() >= self.boundary

    @property
    def triggered(self) -> pd.DataFrame:
        """The representatives of the queries whose Z_q reaches a_delta, in anchor order."""
        return self.representatives[self.reaches].reset_index(drop=True)


def triggered_representatives(
    score_file: ScoreFile, fold: FoldCalibration, delta: float, settings: SegmentSettings
) -> Trigger:
    """The representative table of a test sequence under its LOSO fold, and the fold's a_delta at ``delta``."""
    if fold.test_seq != score_file.query_seq:
        raise ValueError(f"fold of {fold.test_seq} used on {score_file.query_seq}")
    reps = representative_table(
        score_file,
        fold.hard_negative_llr,
        directions=settings.directions,
        horizon=tuple(settings.horizon),
        roles=settings.representatives,
    )
    trigger = Trigger(reps, fold.query_boundary(delta))
    if not np.isfinite(trigger.boundary):
        log.warning("%s: a_delta is +inf (delta %g, n_cal %d): no query triggers", fold.test_seq, delta,
                    len(fold.query_maxima))  # fmt: skip
    anchors, reaches = reps["segment_id"].to_numpy(), trigger.reaches
    log.info(
        "%s: %d queries with a segment, %d reach a_delta %.3f of delta %g: %d representative pairs",
        fold.test_seq, len(np.unique(anchors)), len(np.unique(anchors[reaches])), trigger.boundary, delta,
        int(reaches.sum()),
    )  # fmt: skip
    return trigger


def qcsa_proposals(score_files: list[ScoreFile], folds: list[FoldCalibration], loosest_delta: float,
                   settings: SegmentSettings) -> pd.DataFrame:  # fmt: skip
    """The proposal table of one descriptor and horizon: the representatives that trigger at the loosest
    configured delta on every sequence (any smaller delta selects a subset of them)."""
    tables = [
        triggered_representatives(score_file, fold, loosest_delta, settings).triggered[list(PROPOSAL_COLUMNS)]
        for score_file, fold in zip(score_files, folds, strict=True)
    ]
    return pd.concat(tables, ignore_index=True)


def qcsa_factors(
    proposals: pd.DataFrame,
    sequences: list[SequenceInputs],
    folds: list[FoldCalibration],
    *,
    delta: float,
    gate_on: bool,
    settings: SegmentSettings,
    suppression_frames: int,
    gate_config: GateConfig,
    cluster_size_m: float,
) -> FactorSet:
    """QCSA's factors of one operating point (delta, gate on or off) on every sequence of one descriptor.

    Each sequence's triggered representatives must be among ``proposals`` (the
    gate registered only those); suppression (:func:`suppressed_insertion`,
    ``suppression_frames`` keyframes) uses motion clusters of size
    ``cluster_size_m`` (m) on the odometry, the trajectory a robot has online.
    """
    parts = []
    for inputs, fold in zip(sequences, folds, strict=True):
        triggered = triggered_representatives(inputs.score_file, fold, delta, settings).triggered
        proposed = keyframe_pairs(proposals[proposals["seq"] == inputs.seq])
        if not pairs_among(keyframe_pairs(triggered), proposed).all():
            raise ValueError(f"the proposals miss representatives of {inputs.seq}: they are stale")
        clusters = motion_clusters(inputs.odometry, cluster_size_m=cluster_size_m)

        def admit(gated: pd.DataFrame, _: SequenceInputs, clusters: np.ndarray = clusters) -> tuple[pd.DataFrame, int]:
            accepts = gated["passed"].to_numpy() if gate_on else np.ones(len(gated), dtype=bool)
            evaluated, inserted = suppressed_insertion(
                gated["segment_id"].to_numpy(), clusters[keyframe_pairs(gated)], accepts, suppression_frames
            )
            return gated[inserted], int(evaluated.sum())

        parts.append(sequence_factors(inputs, triggered[list(PROPOSAL_COLUMNS)], gate_config, admit))
    return FactorSet.concat(parts)


def suppressed_insertion(
    anchor: np.ndarray, cluster_pair: np.ndarray, accepts: np.ndarray, suppression_frames: int
) -> tuple[np.ndarray, np.ndarray]:
    """(evaluated, inserted) masks of triggered representative pairs in processing order.

    ``anchor`` (R,) is each pair's anchor query (non-decreasing), ``cluster_pair``
    (R, 2) its unordered motion-cluster pair, ``accepts`` (R,) whether the gate
    would accept it. A pair is suppressed (neither evaluated nor inserted) when
    a factor on the same cluster pair was inserted at an anchor a with
    0 <= anchor - a <= ``suppression_frames``.
    """
    anchor = np.asarray(anchor, dtype=np.int64)
    if (np.diff(anchor) < 0).any():
        raise ValueError("representative pairs must be ordered by anchor query")
    evaluated = np.zeros(len(anchor), dtype=bool)
    inserted = np.zeros(len(anchor), dtype=bool)
    suppression = Suppression(suppression_frames)
    for r, (a, pair) in enumerate(zip(anchor.tolist(), np.asarray(cluster_pair, dtype=np.int64).tolist())):
        if suppression.suppresses(a, pair):
            continue
        evaluated[r] = True
        if accepts[r]:
            inserted[r] = True
            suppression.record(a, pair)
    return evaluated, inserted


class Suppression:
    """The state of :func:`suppressed_insertion` between pairs: the last anchor query at which a factor was
    inserted on each unordered motion-cluster pair (the streaming admitter, :mod:`qcsa.online`, steps it
    one pair at a time)."""

    def __init__(self, suppression_frames: int):
        self.suppression_frames = suppression_frames
        self._last_insert: dict[tuple[int, int], int] = {}

    def suppresses(self, anchor: int, cluster_pair: list[int] | tuple[int, int]) -> bool:
        """Whether a pair of this anchor and (c_q, c_t) is suppressed: neither evaluated nor inserted."""
        previous = self._last_insert.get((min(cluster_pair), max(cluster_pair)))
        return previous is not None and anchor - previous <= self.suppression_frames

    def record(self, anchor: int, cluster_pair: list[int] | tuple[int, int]) -> None:
        """Note a factor inserted at ``anchor`` on (c_q, c_t)."""
        self._last_insert[(min(cluster_pair), max(cluster_pair))] = anchor
