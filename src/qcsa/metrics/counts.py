"""Loop-factor counts and rates (paper Sec. IV-B, "Metrics"), each stating exactly what it computes.

Loop-factor metrics count motion-cluster pairs. Each inserted keyframe-pair
factor (q, t) is mapped to its unordered 0.25 m motion-cluster pair
(c_q, c_t). Repeated factors on one cluster pair count once: the distinct
cluster pairs of a sequence's factors are the admitted pairs, an admitted pair
is a TP when it is reference-positive and an FP (a false admission) otherwise.
This keeps P and R in the same unit, bounds R by 1, and is the
double-counting the paper's clustering is there to avoid. ``n_factors``
still counts every inserted factor (the graph's edges).

* P = TP / (TP + FP); R = TP / number of reference-positive cluster pairs.
* FA/1k = 1000 * FP / query groups; Acc./q = (TP + FP) / query groups;
  G-ICP/q = gate evaluations / query groups. A query group is one anchor
  keyframe evaluated on one sequence with one descriptor family.
* HN-acc = accepted retrieved hard-negative candidates / retrieved
  hard-negative candidates.

Counts pool over sequences by summation (:meth:`FactorCounts.__add__`), so
pooled rates are ratios of sums. A rate whose denominator is zero is NaN.

Each factor's measurement is also checked against the reference relative
pose (:func:`measurement_check`): a reference-positive factor whose
measurement is off by at least the tolerance that defines a reference loop
counts as a wrong measurement: the factor links the right places but tells
the graph a pose that would not even pass as the same place. Beside the
paper's metrics, :class:`qcsa.metrics.harm.HarmCounts` counts every
factor (true or false) whose measurement is harmful (off by at least
``diagnostics.harmful_error_m`` / ``harmful_error_deg``) or correct (within
the reference-loop tolerance): what the graph is actually told.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import numpy as np

from qcsa.labels import ReferenceLabels

if TYPE_CHECKING:
    from qcsa.scores.storage import ScoreFile


def query_groups(score_file: "ScoreFile") -> int:
    """Query groups of one sequence and descriptor: keyframes with at least one retrieval candidate."""
    return int((score_file.topm_idx[:, 0] >= 0).sum())


def _ratio(numerator: float, denominator: float) -> float:
    return numerator / denominator if denominator else float("nan")


@dataclass(frozen=True)
class FactorCounts:
    """Loop-factor counts of one (policy, descriptor, sequence), or pooled over several."""

    n_factors: int  # inserted loop factors (graph edges)
    tp: int  # distinct reference-positive cluster pairs among the factors
    fp: int  # distinct reference-negative cluster pairs among the factors (false admissions)
    n_positive: int  # reference-positive cluster pairs
    n_query_groups: int
    n_gate_evaluations: int

    def __add__(self, other: "FactorCounts") -> "FactorCounts":
        return FactorCounts(*(getattr(self, f.name) + getattr(other, f.name) for f in fields(self)))

    @property
    def accepted(self) -> int:
        """Distinct admitted cluster pairs (TP + FP)."""
        return self.tp + self.fp

    @property
    def precision(self) -> float:
        return _ratio(self.tp, self.accepted)

    @property
    def recall(self) -> float:
        return _ratio(self.tp, self.n_positive)

    @property
    def fa_per_1k(self) -> float:
        """False admissions per 1000 query groups."""
        return _ratio(1000.0 * self.fp, self.n_query_groups)

    @property
    def accepted_per_query(self) -> float:
        """Acc./q: admitted cluster pairs per query group."""
        return _ratio(self.accepted, self.n_query_groups)

    @property
    def gicp_per_query(self) -> float:
        """G-ICP/q: gate evaluations per query group."""
        return _ratio(self.n_gate_evaluations, self.n_query_groups)


def factor_cluster_pairs(labels: ReferenceLabels, factor_pairs: np.ndarray) -> np.ndarray:
    """(M, 2) unordered motion-cluster pairs (larger id first) of (M, 2) keyframe-pair factors (q, t)."""
    factor_pairs = np.asarray(factor_pairs).reshape(-1, 2)
    if factor_pairs.size and factor_pairs.dtype.kind not in "iu":
        raise ValueError(f"factor pairs must be integer keyframe indices, got {factor_pairs.dtype}")
    clusters = labels.clusters_of(factor_pairs.astype(np.int64))
    return np.column_stack([clusters.max(axis=1), clusters.min(axis=1)])


def factor_is_true(labels: ReferenceLabels, factor_pairs: np.ndarray) -> np.ndarray:
    """(M,) bool: whether each keyframe-pair factor (q, t) falls on a reference-positive cluster pair."""
    clusters = factor_cluster_pairs(labels, factor_pairs)
    return labels.is_positive(clusters[:, 0], clusters[:, 1])


def factor_counts(
    labels: ReferenceLabels, factor_pairs: np.ndarray, *, n_query_groups: int, n_gate_evaluations: int
) -> FactorCounts:
    """Counts of one sequence's inserted (M, 2) factors (q, t); repeated cluster pairs count once."""
    if n_query_groups < 0 or n_gate_evaluations < 0:
        raise ValueError("n_query_groups and n_gate_evaluations must be non-negative")
    clusters = np.unique(factor_cluster_pairs(labels, factor_pairs), axis=0)
    positive = labels.is_positive(clusters[:, 0], clusters[:, 1])
    return FactorCounts(
        n_factors=len(np.asarray(factor_pairs).reshape(-1, 2)),
        tp=int(positive.sum()),
        fp=int((~positive).sum()),
        n_positive=len(labels.positive_cluster_pairs),
        n_query_groups=int(n_query_groups),
        n_gate_evaluations=int(n_gate_evaluations),
    )


@dataclass(frozen=True)
class HardNegativeCounts:
    """Retrieved hard-negative candidates and how many of them were accepted."""

    n_hard_negative: int
    n_accepted: int

    def __add__(self, other: "HardNegativeCounts") -> "HardNegativeCounts":
        return HardNegativeCounts(
            self.n_hard_negative + other.n_hard_negative, self.n_accepted + other.n_accepted
        )

    @property
    def rate(self) -> float:
        """HN-acc: the accepted share of retrieved hard negatives."""
        return _ratio(self.n_accepted, self.n_hard_negative)


def hard_negative_counts(is_hard_negative: np.ndarray, accepted: np.ndarray) -> HardNegativeCounts:
    """HN-acc counts from per-retrieved-candidate masks of equal shape (hard negative, accepted)."""
    is_hard_negative = np.asarray(is_hard_negative, dtype=bool)
    accepted = np.asarray(accepted, dtype=bool)
    if is_hard_negative.shape != accepted.shape:
        raise ValueError(f"masks differ in shape: {is_hard_negative.shape} vs {accepted.shape}")
    return HardNegativeCounts(int(is_hard_negative.sum()), int((is_hard_negative & accepted).sum()))


@dataclass(frozen=True)
class MeasurementCheck:
    """Measurement quality of the reference-positive factors of one sequence (or pooled)."""

    true_factors: int  # inserted reference-positive factors (each factor, not cluster pairs)
    wrong_measurements: int  # ... whose measurement is off by more than the thresholds

    def __add__(self, other: "MeasurementCheck") -> "MeasurementCheck":
        return MeasurementCheck(
            self.true_factors + other.true_factors, self.wrong_measurements + other.wrong_measurements
        )

    @property
    def wrong_share(self) -> float:
        """Share of the reference-positive factors with a wrong measurement (NaN without any)."""
        return _ratio(self.wrong_measurements, self.true_factors)


def measurement_check(
    reference_positive: np.ndarray, error_m: np.ndarray, error_deg: np.ndarray, max_error_m: float, max_error_deg: float
) -> MeasurementCheck:
    """Counts of reference-positive factors and of those whose measurement error reaches ``max_error_m``
    (translation, metres) or exceeds ``max_error_deg`` (rotation, degrees); one entry per factor."""
    true = np.asarray(reference_positive, dtype=bool)
    wrong = (np.asarray(error_m)[true] >= max_error_m) | (np.asarray(error_deg)[true] > max_error_deg)
    return MeasurementCheck(int(true.sum()), int(wrong.sum()))
