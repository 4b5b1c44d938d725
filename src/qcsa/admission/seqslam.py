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

The search runs over the rows of the score matrix in query order, block by
block (:class:`SeqSlamSearch`: one block and the ``d_s - 1`` rows before it in
memory), inside the score job for either score storage (the "paths" storage
never holds the matrix); the global shift of step 1 moves every trajectory
cost by ``d_s`` times the least enhanced score, so it is applied to the costs
once the last block is in.

Each matched query becomes one proposal for the shared gate (role
``seqslam``, ``score`` = the SeqSLAM score, ``yaw`` = the descriptor's yaw
estimate of the pair, so a pair Top1 also proposed is registered once).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.ndimage import maximum_filter1d, minimum_filter1d

from qcsa.admission.proposals import validate_proposals
from qcsa.config import SeqSlamConfig
from qcsa.scores.compute import QUERY_BLOCK

ROLE = "seqslam"


def enhance_rows(scores: np.ndarray, window: int) -> np.ndarray:
    """(Nq, Nd) float64 locally contrast-enhanced scores before SeqSLAM's global shift; NaN stays NaN.

    Each valid entry is standardised by the mean and sample std of the valid
    entries of its row within ``window // 2`` columns either side (itself
    included). An entry whose window holds fewer than two valid values becomes
    NaN; one whose window is flat (all valid values equal) becomes 0, its
    distance from the local mean. Rows are independent, so a matrix can be
    enhanced block by block.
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
    return np.where(valid & (count >= 2), enhanced, np.nan)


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
    yaw: np.ndarray  # (K,) the descriptor's yaw estimate of (q, t), radians (NaN without one)


class SeqSlamSearch:
    """SeqSLAM over the rows of an (Nq, ``n_database``) score matrix fed in query order, block by block.

    Memory: one block and the ``sequence_length - 1`` enhanced rows before it,
    never the matrix. A block's matches are final once it is added except for
    the global shift of step 1, which moves every trajectory cost by the same
    ``sequence_length`` x (least enhanced score): :meth:`matches` applies it
    when the last block is in. (Costs are summed before the shift, not after:
    the same numbers up to float rounding.) ``seconds`` is the wall time spent
    in :meth:`add_rows`.
    """

    def __init__(self, n_database: int, config: SeqSlamConfig):
        self.config = config
        self.n_database = n_database
        self.steps = velocity_steps(config.sequence_length, config.v_min, config.v_max)
        self._previous = np.zeros((0, n_database))  # enhanced rows before the next block
        self._next_row = 0
        self._least = np.inf
        self._found: list[tuple[np.ndarray, ...]] = []
        self.seconds = 0.0

    def add_rows(self, start: int, scores: np.ndarray, yaw: np.ndarray | None = None) -> None:
        """Add score rows ``start`` .. ``start + len(scores) - 1`` (their first P <= n_database columns; the
        rest are invalid) and their yaw estimates (same shape, or None: no estimate). Rows between the previous
        block and ``start`` are taken as wholly invalid."""
        tic = time.perf_counter()
        if start < self._next_row:
            raise ValueError(f"SeqSLAM rows must come in order: row {start} after row {self._next_row - 1}")
        if start > self._next_row:  # rows skipped as wholly invalid (no valid past): invalid in the windows too
            skipped = np.full((start - self._next_row, self.n_database), np.nan)
            self._previous = np.concatenate([self._previous, skipped])[-(self.config.sequence_length - 1) :]
        rows, columns = scores.shape
        if columns > self.n_database:
            raise ValueError(f"{columns} score columns for a database of {self.n_database} keyframes")
        padded = np.full((rows, self.n_database), np.nan)
        padded[:, :columns] = scores
        enhanced = enhance_rows(padded, self.config.contrast_window)
        if np.isfinite(enhanced).any():
            self._least = min(self._least, float(np.nanmin(enhanced)))
        window = np.concatenate([self._previous, enhanced])  # rows start - len(previous) .. start + rows - 1
        cost, step = trajectory_costs(window, self.config.sequence_length, self.steps)
        cost, step = cost[-rows:], step[-rows:]
        t_best = np.argmin(cost, axis=1)
        best = cost[np.arange(rows), t_best]
        found = np.flatnonzero(np.isfinite(best))
        t_best, best = t_best[found], best[found]
        far = np.abs(np.arange(self.n_database)[None, :] - t_best[:, None]) > self.config.uniqueness_window // 2
        second = np.where(far, cost[found], np.inf).min(axis=1)
        # A finite trajectory ends on a valid entry, so t_best < columns.
        match_yaw = np.full(len(found), np.nan) if yaw is None else np.asarray(yaw, np.float64)[found, t_best]
        velocity = step[found, t_best] / self.config.sequence_length
        self._found.append((start + found, t_best, best, second, velocity, match_yaw))
        self._previous = window[-(self.config.sequence_length - 1) :]  # d_s >= 2: the last d_s - 1 rows
        self._next_row = start + rows
        self.seconds += time.perf_counter() - tic

    def matches(self) -> SeqSlamMatches:
        """Every match so far, with the shifted costs and their scores cost / cost2 (1 when no cost2 or both 0)."""
        parts = [np.concatenate(column) for column in zip(*self._found)] if self._found else [np.zeros(0)] * 6
        q, t, raw_best, raw_second, velocity, yaw = parts
        shift = self.config.sequence_length * self._least if np.isfinite(self._least) else 0.0
        best, second = raw_best - shift, raw_second - shift
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = np.where(np.isfinite(second) & (second > 0), best / second, 1.0)
        return SeqSlamMatches(
            q=q.astype(np.int64), t=t.astype(np.int64), score=ratio, cost=best, velocity=velocity, yaw=yaw
        )


def seqslam_matches(
    scores: np.ndarray, config: SeqSlamConfig, yaw: np.ndarray | None = None, block: int = QUERY_BLOCK
) -> SeqSlamMatches:
    """SeqSLAM's best match per query of an (Nq, Nd) score matrix (lower is better, NaN = invalid) and its yaw
    (same shape, or None), through :class:`SeqSlamSearch` ``block`` rows at a time."""
    search = SeqSlamSearch(scores.shape[1], config)
    for start in range(0, len(scores), block):
        search.add_rows(start, scores[start : start + block], None if yaw is None else yaw[start : start + block])
    return search.matches()


def seqslam_proposals(matches: SeqSlamMatches, seq: str, exclusion: int, source: str) -> pd.DataFrame:
    """The proposal table of one sequence's SeqSLAM matches (``source`` names them in messages)."""
    if (matches.t > matches.q - exclusion).any():
        raise ValueError(f"{source}: a SeqSLAM match lies within the {exclusion}-frame exclusion")
    table = pd.DataFrame(
        {
            "seq": seq,
            "q": matches.q,
            "t": matches.t,
            "rank": np.int64(1),
            "score": matches.score,
            "yaw": matches.yaw.astype(np.float64),
            "segment_id": np.int64(-1),
            "role": ROLE,
        }
    )
    return validate_proposals(table, f"seqslam proposals of {source}")
