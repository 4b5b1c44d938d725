"""From factors to outcomes: SE(2) pose graphs per sequence and their metrics (paper Sec. IV-B).

A policy's factors of one sequence go into :func:`qcsa.pgo.graph.optimize_pose_graph`
with the odometry and the reference's first pose as the anchor; with no
factors the graph returns the odometry itself (the odometry-only run). The
trajectories become a trajectory table (:mod:`qcsa.pgo.trajectories`), the
metrics one :class:`qcsa.metrics.record.MetricsRecord`: counts of the factors,
their measurement check against the reference-loop tolerance
(``labels.loop_max_distance_m`` in translation, ``labels.loop_max_rotation_deg``
in rotation), the harmful and correctly measured factors
(:mod:`qcsa.metrics.harm`), ATE and the optimiser's effort, per sequence.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import pandas as pd

from qcsa.admission.factors import FactorSet, keyframe_pairs
from qcsa.config import DiagnosticsConfig, LabelsConfig, PgoConfig
from qcsa.io.sequence import planar_poses
from qcsa.labels import ReferenceLabels
from qcsa.metrics.counts import factor_counts, measurement_check
from qcsa.metrics.harm import harm_counts
from qcsa.metrics.record import MetricsRecord, PgoStats, SequenceMetrics
from qcsa.metrics.trajectory import ate_xy_rmse, max_xy_error
from qcsa.pgo.graph import PgoResult, optimize_pose_graph
from qcsa.pgo.trajectories import trajectory_rows

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class EvaluationSequence:
    """One evaluation sequence: its keyframe table (reference and odometry poses) and reference labels."""

    seq: str
    keyframes: pd.DataFrame
    labels: ReferenceLabels | None = None  # not needed by the odometry-only run


def optimise_sequence(
    factors: pd.DataFrame | None, odometry: np.ndarray, reference: np.ndarray, config: PgoConfig
) -> PgoResult:
    """The pose graph of one sequence: (N, 3) odometry plus the factors' SE(2) measurements (None: no
    loop factors, the odometry-only run), anchored at the first of the (N, 3) reference poses."""
    if factors is None:
        pairs, measurements = np.zeros((0, 2), dtype=np.int64), np.zeros((0, 3))
    else:
        pairs, measurements = loop_arrays(factors)
    return optimize_pose_graph(odometry, pairs, measurements, anchor=reference[0], config=config)


def loop_arrays(factors: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """(M, 2) int64 keyframe pairs (q, t) and (M, 3) measurements (pose of t in the frame of q: x, y metres, yaw
    radians) of a factor table."""
    measurements = [factors[column].to_numpy(dtype=np.float64) for column in ("meas_x", "meas_y", "meas_yaw")]
    return keyframe_pairs(factors), np.column_stack(measurements).reshape(-1, 3)


def _trajectory_metrics(reference: np.ndarray, result: PgoResult) -> dict:
    return {
        "ate_m": ate_xy_rmse(reference[:, :2], result.poses[:, :2]),
        "max_error_m": max_xy_error(reference[:, :2], result.poses[:, :2]),
    }


def evaluate_policy(
    policy: str,
    descriptor: str,
    factor_set: FactorSet,
    sequences: list[EvaluationSequence],
    pgo_config: PgoConfig,
    labels_config: LabelsConfig,
    diagnostics_config: DiagnosticsConfig,
) -> tuple[pd.DataFrame, MetricsRecord]:
    """The optimised trajectories (trajectory table) and the metrics record of one (policy, descriptor).

    ``diagnostics_config`` needs the harmful-factor thresholds only (``harmful_error_m``, ``harmful_error_deg``).
    """
    trajectories, entries = [], {}
    for sequence in sequences:
        reference, odometry = planar_poses(sequence.keyframes, "ref"), planar_poses(sequence.keyframes, "odo")
        factors = factor_set.of(sequence.seq)
        n_query_groups, n_gate_evaluations = factor_set.counter(sequence.seq)
        result = optimise_sequence(factors, odometry, reference, pgo_config)
        counts = factor_counts(
            sequence.labels,
            keyframe_pairs(factors),
            n_query_groups=n_query_groups,
            n_gate_evaluations=n_gate_evaluations,
        )
        check = measurement_check(
            factors["reference_positive"].to_numpy(),
            factors["error_m"].to_numpy(),
            factors["error_deg"].to_numpy(),
            labels_config.loop_max_distance_m,
            labels_config.loop_max_rotation_deg,
        )
        stats = PgoStats(
            result.evaluations, result.iterations, result.budget_exhausted, result.initial_error, result.final_error
        )
        harm = harm_counts(factors, diagnostics_config, labels_config)
        entries[sequence.seq] = SequenceMetrics(
            counts, check, **_trajectory_metrics(reference, result), pgo=stats, harm=harm
        )
        trajectories.append(trajectory_rows(sequence.seq, result.poses))
        log.info(
            "%s/%s: %d factors, TP %d, FP %d, ATE %.3f m, %d evaluations%s",
            descriptor, sequence.seq, counts.n_factors, counts.tp, counts.fp, entries[sequence.seq].ate_m,
            result.evaluations, " (budget exhausted)" if result.budget_exhausted else "",
        )  # fmt: skip
    return pd.concat(trajectories, ignore_index=True), MetricsRecord(policy, descriptor, entries)


def evaluate_odometry(sequences: list[EvaluationSequence], config: PgoConfig) -> tuple[pd.DataFrame, MetricsRecord]:
    """The odometry-only trajectories (graphs without loop factors) and their ATE record."""
    trajectories, entries = [], {}
    for sequence in sequences:
        reference, odometry = planar_poses(sequence.keyframes, "ref"), planar_poses(sequence.keyframes, "odo")
        result = optimise_sequence(None, odometry, reference, config)
        entries[sequence.seq] = SequenceMetrics(**_trajectory_metrics(reference, result))
        trajectories.append(trajectory_rows(sequence.seq, result.poses))
    return pd.concat(trajectories, ignore_index=True), MetricsRecord("odometry", None, entries)
