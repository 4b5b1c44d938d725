"""SeqSLAM on descriptor score matrices (Milford & Wyeth 2012; paper Sec. V-B), as a loop-closure baseline.

Facts from OpenSeqSLAM (``docs/reference_implementations.md``), made causal for
online loop closure:

1. **Local contrast enhancement** along the database axis: entry ``[q, t]``
   becomes ``(D[q, t] - mean) / std`` over the valid entries
   ``D[q, t - R//2 .. t + R//2]`` of the same query (sample std, ddof = 1),
   then the whole matrix is shifted so that its minimum is 0. Invalid entries
   (NaN: recent frames within the exclusion, or no past) stay invalid and so
   never enter a window, a trajectory or a match.
2. **Sequence matching**: the query window is the ``d_s`` keyframes ending at
   the current query ``q`` (``q - d_s + 1 .. q``); a trajectory with integer
   speed ``m`` (velocity ``v = m / d_s``, every ``m`` with ``v_min <= v <= v_max``)
   visits database keyframes ``t - off(d_s - 1) + off(j)`` at step ``j``,
   ``off(j) = floor(j * m / d_s)``, so it ends at database keyframe ``t``. Its
   cost is the sum of the enhanced scores it visits, +inf when any of them is
   invalid. The cost of ending at ``t`` is the minimum over velocities.
3. **Match**: per query, the end ``t*`` of least cost; its SeqSLAM score is
   ``cost(t*) / cost2`` with ``cost2`` the least cost ending more than
   ``uniqueness_window // 2`` keyframes from ``t*`` (OpenSeqSLAM's ratio, in
   [0, 1], lower is a more distinctive match; 1, the least distinctive,
   when no trajectory ends outside that window or both costs are 0). The loop
   candidate is (q, t*): the pair at the query end of the best trajectory.

Each matched query becomes one proposal for the shared gate (role
``seqslam``, ``score`` = the SeqSLAM score, ``yaw`` = the descriptor's yaw
estimate of the pair, so a pair Top1 also proposed is registered once).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.ndimage import maximum_filter1d, minimum_filter1d

from qcsa.admission.proposals import validate_proposals
from qcsa.config import SeqSlamConfig
from qcsa.scores import ScoreFile

ROLE = "seqslam"


def contrast_enhance(scores: np.ndarray, window: int) -> np.ndarray:
    """(Nq, Nd) float64 locally contrast-enhanced scores, shifted to a minimum of 0; NaN stays NaN.

    Each valid entry is standardised by the mean and sample std of the valid
    entries of its row within ``window // 2`` columns either side (itself
    included). An entry whose window holds fewer than two valid values becomes
    NaN; one whose window is flat (all valid values equal) becomes 0, its
    distance from the local mean.
    """
    scores = np.asarray(scores, dtype=np.float64)
    if scores.ndim != 2:
        raise ValueError(f"scores must be an (Nq, Nd) matrix, got shape {scores.shape}")
    half = window // 2
    if half < 1:
        raise ValueError(f"the contrast window must span at least 2 frames, got {window}")
    valid = ~np.isnan(scores)
    values = np.where(valid, scores, 0.0)
    n_db = scores.shape[1]
    lo = np.maximum(np.arange(n_db) - half, 0)
    hi = np.minimum(np.arange(n_db) + half, n_db - 1) + 1

    def window_sum(array: np.ndarray) -> np.ndarray:
        cumulative = np.concatenate([np.zeros((len(array), 1)), np.cumsum(array, axis=1)], axis=1)
        return cumulative[:, hi] - cumulative[:, lo]

    # Sums about each row's valid mean keep the windowed variance free of cancellation.
    row_mean = values.sum(axis=1, keepdims=True) / np.maximum(valid.sum(axis=1, keepdims=True), 1)
    centred = np.where(valid, scores - row_mean, 0.0)
    count, total, squares = window_sum(valid.astype(np.float64)), window_sum(centred), window_sum(centred**2)
    # Flat windows are found exactly (windowed max == min), not from a variance that is only roundoff.
    size = 2 * half + 1
    flat = maximum_filter1d(np.where(valid, scores, -np.inf), size, axis=1, mode="constant", cval=-np.inf) == (
        minimum_filter1d(np.where(valid, scores, np.inf), size, axis=1, mode="constant", cval=np.inf)
    )
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = total / count
        variance = (squares - total * mean) / (count - 1)
        enhanced = np.where(flat, 0.0, (centred - mean) / np.sqrt(np.maximum(variance, 0.0)))
    usable = valid & (count >= 2)
    enhanced = np.where(usable, enhanced, np.nan)
    if usable.any():
        enhanced -= np.nanmin(enhanced)
    return enhanced


def velocity_steps(sequence_length: int, v_min: float, v_max: float) -> list[int]:
    """Integer speeds m (database keyframes per ``sequence_length`` query keyframes) with v_min <= m / d_s <= v_max."""
    steps = [
        m
        for m in range(int(np.floor(v_min * sequence_length)), int(np.floor(v_max * sequence_length)) + 1)
        if v_min <= m / sequence_length <= v_max
    ]
    if not steps:
        raise ValueError(
            f"seqslam: no velocity m / {sequence_length} lies in [v_min, v_max] = [{v_min}, {v_max}]"
        )
    return steps


def trajectory_costs(enhanced: np.ndarray, sequence_length: int, steps: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """(Nq, Nd) least trajectory cost ending at (q, t) over the speeds ``steps``, and the (Nq, Nd) speed m
    that attains it (0 where the cost is +inf). NaN entries of ``enhanced`` make a trajectory +inf."""
    n_q, n_db = enhanced.shape
    cost_matrix = np.where(np.isnan(enhanced), np.inf, enhanced)
    best = np.full((n_q, n_db), np.inf)
    best_step = np.zeros((n_q, n_db), dtype=np.int64)
    n_ends = n_q - sequence_length + 1  # queries with a full window: q >= d_s - 1
    for m in steps:
        offsets = (np.arange(sequence_length) * m) // sequence_length
        span = int(offsets[-1])
        if n_ends <= 0 or span >= n_db:
            continue
        cost = np.zeros((n_ends, n_db - span))
        for j, offset in enumerate(offsets):
            cost += cost_matrix[j : j + n_ends, offset : offset + n_db - span]
        region = best[sequence_length - 1 :, span:]
        better = cost < region
        region[better] = cost[better]
        best_step[sequence_length - 1 :, span:][better] = m
    return best, best_step


@dataclass(frozen=True)
class SeqSlamMatches:
    """The best SeqSLAM match of every query that has one: keyframe pairs (q, t) and their scores."""

    q: np.ndarray  # (K,) int64 query keyframes (window ends)
    t: np.ndarray  # (K,) int64 database keyframes at the query end of the best trajectory
    score: np.ndarray  # (K,) SeqSLAM score cost / cost2 in [0, 1], lower is better
    cost: np.ndarray  # (K,) trajectory cost of the match (enhanced-score units)
    velocity: np.ndarray  # (K,) velocity of the best trajectory, database keyframes per query keyframe


def seqslam_matches(scores: np.ndarray, config: SeqSlamConfig) -> SeqSlamMatches:
    """SeqSLAM's best match per query of an (Nq, Nd) score matrix (lower is better, NaN = invalid)."""
    steps = velocity_steps(config.sequence_length, config.v_min, config.v_max)
    enhanced = contrast_enhance(scores, config.contrast_window)
    cost, step = trajectory_costs(enhanced, config.sequence_length, steps)
    t_best = np.argmin(cost, axis=1)
    best = cost[np.arange(len(cost)), t_best]
    q = np.flatnonzero(np.isfinite(best))
    t_best, best = t_best[q], best[q]
    far = np.abs(np.arange(cost.shape[1])[None, :] - t_best[:, None]) > config.uniqueness_window // 2
    second = np.where(far, cost[q], np.inf).min(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(np.isfinite(second) & (second > 0), best / second, 1.0)
    return SeqSlamMatches(
        q=q.astype(np.int64),
        t=t_best.astype(np.int64),
        score=ratio,
        cost=best,
        velocity=step[q, t_best] / config.sequence_length,
    )


def seqslam_proposals(score_file: ScoreFile, config: SeqSlamConfig) -> pd.DataFrame:
    """The proposal table of one within-sequence score file: SeqSLAM's best match per query."""
    if score_file.is_cross_sequence:
        raise ValueError(
            f"{score_file.descriptor}: SeqSLAM proposals need a within-sequence score file, "
            f"got {score_file.query_seq} against {score_file.database_seq}"
        )
    scores, yaw = score_file.dense_matrices("SeqSLAM (its contrast normalisation and trajectory search)")
    matches = seqslam_matches(scores, config)
    if (matches.t > matches.q - score_file.exclusion).any():
        raise ValueError(
            f"{score_file.descriptor}/{score_file.query_seq}: a SeqSLAM match lies within the "
            f"{score_file.exclusion}-frame exclusion"
        )
    table = pd.DataFrame(
        {
            "seq": score_file.query_seq,
            "q": matches.q,
            "t": matches.t,
            "rank": np.int64(1),
            "score": matches.score,
            "yaw": yaw[matches.q, matches.t].astype(np.float64),
            "segment_id": np.int64(-1),
            "role": ROLE,
        }
    )
    return validate_proposals(table, f"seqslam proposals of {score_file.descriptor}/{score_file.query_seq}")
