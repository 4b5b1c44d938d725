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

import numpy as np
import pandas as pd

from qcsa.admission.proposals import validate_proposals
from qcsa.calibration import LlrMap
from qcsa.scores import ScoreFile
from qcsa.segments import BestSegments, SegmentPaths, best_segments, pair_values, path_scores, segment_paths


def query_segments(
    score_file: ScoreFile, llr_map: LlrMap, *, directions: list[int], horizon: tuple[int, int]
) -> tuple[SegmentPaths, BestSegments]:
    """Candidate paths and best segment of every query of a within-sequence score file."""
    if score_file.is_cross_sequence:
        raise ValueError(f"{score_file.descriptor}: QCSA needs a within-sequence score file")
    paths = segment_paths(score_file.topm_idx, directions, horizon, score_file.exclusion)
    scores = path_scores(paths, llr_map(pair_values(paths, score_file.scores)))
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
    reps = best.representatives(paths, roles)
    q, t = reps["q"], reps["t"]
    table = pd.DataFrame(
        {
            "seq": score_file.query_seq,
            "q": q,
            "t": t,
            "rank": reps["rank"] + 1,
            "score": score_file.scores[q, t].astype(np.float64),
            "yaw": score_file.yaw[q, t].astype(np.float64),
            "segment_id": reps["anchor"],
            "role": reps["role"].astype(str),
        }
    )
    table = validate_proposals(table, f"QCSA representatives of {score_file.descriptor}/{score_file.query_seq}")
    table["z"] = best.z[reps["anchor"]]
    return table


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
    keys = np.sort(np.asarray(cluster_pair, dtype=np.int64), axis=1)
    evaluated = np.zeros(len(anchor), dtype=bool)
    inserted = np.zeros(len(anchor), dtype=bool)
    last_insert: dict[tuple[int, int], int] = {}
    for r, (a, key) in enumerate(zip(anchor.tolist(), map(tuple, keys.tolist()))):
        previous = last_insert.get(key)
        if previous is not None and a - previous <= suppression_frames:
            continue
        evaluated[r] = True
        if accepts[r]:
            inserted[r] = True
            last_insert[key] = a
    return evaluated, inserted
