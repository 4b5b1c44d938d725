"""The LLR ablation stages of Table V (paper Sec. V-C), pair-level admission before any geometry.

Every retrieved candidate pair (q, t_m) is tested on its own (several per
query may be admitted):

* Stages 1 and 2, the fixed-boundary LLR test: a Wald SPRT along each of the
  pair's direction paths {(q + i, t_m + s i)}: the cumulative clipped LLR
  accepts at the first i where it reaches ``accept_llr`` and rejects where it
  falls to ``reject_llr``; a path that ends (at n_max pairs, or where it leaves
  the valid past) undecided rejects (truncated SPRT). The pair is admitted when
  some direction accepts. Stage 1 uses the generic non-loop null, Stage 2 the
  hard-negative null.
* Stage 3, the pair-level quantile: the pair's statistic is its best segment
  score T over directions and horizons (the evidence QCSA uses), admitted at
  or above the fold's finite-sample gamma quantile of the calibration
  hard-negative pair statistics.

Stage 4 is QCSA itself (query-level boundary, representatives, the gate).
"""

from __future__ import annotations

import logging

import numpy as np

from qcsa.calibration import FoldCalibration
from qcsa.config import LlrTestConfig
from qcsa.labels import ReferenceLabels
from qcsa.metrics.counts import factor_counts, query_groups
from qcsa.metrics.record import MetricsRecord, SequenceMetrics
from qcsa.scores.storage import ScoreFile
from qcsa.segments import SegmentPaths, pair_values, path_scores, segment_paths

#: The stages in table order; Stage 1 tests against the generic null, the others against the hard-negative one.
LLR_STAGES = ("llr_vanilla", "llr_hardneg", "llr_pair_quantile")

log = logging.getLogger(__name__)


def sprt_admissions(paths: SegmentPaths, pair_llr: np.ndarray, *, accept_llr: float, reject_llr: float) -> np.ndarray:
    """(N, M) bool: candidate pairs some direction of which the truncated SPRT accepts."""
    if not reject_llr < 0 < accept_llr:
        raise ValueError(f"need reject_llr < 0 < accept_llr, got {reject_llr} / {accept_llr}")
    cumulative = np.cumsum(np.where(paths.exists, pair_llr, 0.0), axis=-1)
    n_max = cumulative.shape[-1]
    first_accept = np.where((cumulative >= accept_llr) & paths.exists, np.arange(n_max), n_max).min(axis=-1)
    first_reject = np.where((cumulative <= reject_llr) & paths.exists, np.arange(n_max), n_max).min(axis=-1)
    accepted = first_accept < first_reject  # (N, M, S)
    return accepted.any(axis=-1)


def quantile_admissions(pair_statistic: np.ndarray, boundary: float) -> np.ndarray:
    """(N, M) bool: candidate pairs whose statistic reaches the pair-level boundary."""
    return np.isfinite(pair_statistic) & (pair_statistic >= boundary)


def stage_admissions(
    stage: str,
    score_file: ScoreFile,
    fold: FoldCalibration,
    tests: LlrTestConfig,
    *,
    directions: list[int],
    horizon: tuple[int, int],
) -> tuple[np.ndarray, float]:
    """(K, 2) admitted keyframe pairs (q, t) of one test sequence under ``stage`` and the stage's boundary."""
    if stage not in LLR_STAGES:
        raise ValueError(f"unknown LLR stage {stage!r} (expected one of {list(LLR_STAGES)})")
    paths = segment_paths(score_file.topm_idx, directions, tuple(horizon), score_file.exclusion)
    llr_map = fold.generic_llr if stage == "llr_vanilla" else fold.hard_negative_llr
    pair_llr = llr_map(pair_values(paths, score_file.values))
    if stage == "llr_pair_quantile":
        statistic = path_scores(paths, pair_llr).reshape(*paths.exists.shape[:2], -1).max(axis=2)
        boundary = fold.pair_boundary(tests.pair_quantile_gamma)
        admitted = quantile_admissions(statistic, boundary)
    else:
        boundary = tests.accept_llr
        admitted = sprt_admissions(paths, pair_llr, accept_llr=tests.accept_llr, reject_llr=tests.reject_llr)
        admitted &= llr_map.valid  # an invalid map gives no evidence
    q, m = np.nonzero(admitted)
    return np.column_stack([q, score_file.topm_idx[q, m]]), float(boundary)


def llr_stage_record(
    stage: str,
    descriptor: str,
    sequences: list[tuple[ScoreFile, FoldCalibration, ReferenceLabels]],
    tests: LlrTestConfig,
    *,
    directions: list[int],
    horizon: tuple[int, int],
) -> MetricsRecord:
    """The metrics record of one stage and descriptor: admitted cluster-pair counts and the boundary per
    sequence (no gate evaluations: the stages stop before geometry)."""
    entries = {}
    for score_file, fold, labels in sequences:
        pairs, boundary = stage_admissions(stage, score_file, fold, tests, directions=directions, horizon=horizon)
        counts = factor_counts(labels, pairs, n_query_groups=query_groups(score_file), n_gate_evaluations=0)
        entries[score_file.query_seq] = SequenceMetrics(counts, boundary=boundary)
        log.info("%s/%s: boundary %.3f, %d admitted pairs, TP %d, FP %d", descriptor, score_file.query_seq,
                 boundary, len(pairs), counts.tp, counts.fp)  # fmt: skip
    return MetricsRecord(stage, descriptor, entries)
