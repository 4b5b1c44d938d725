"""Evaluation metrics (paper Sec. IV-B, "Metrics"), each stating exactly what it computes.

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
paper's metrics, :class:`qcsa.diagnostics.harm.HarmCounts` counts every
factor (true or false) whose measurement is harmful (off by at least
``diagnostics.harmful_error_m`` / ``harmful_error_deg``) or correct (within
the reference-loop tolerance): what the graph is actually told.

The outcome of one (policy, descriptor) over the evaluation sequences is one
:class:`MetricsRecord` (``metrics/{policy}/{descriptor}.json``,
``metrics/odometry.json``, ``llr_stages/{stage}/{descriptor}.json``), written
and read by :func:`write_metrics` / :func:`read_metrics`.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from qcsa.diagnostics.harm import HarmCounts
from qcsa.io.atomic import atomic_write
from qcsa.labels import ReferenceLabels

if TYPE_CHECKING:
    from qcsa.scores import ScoreFile


def ate_xy_rmse(reference_xy: np.ndarray, estimate_xy: np.ndarray) -> float:
    """Absolute trajectory error: RMSE (metres) of the horizontal position error.

    Both (N, 2) trajectories are in the same world frame and start from the same
    anchored first pose (odometry is initialised at the reference's first pose
    and the pose graph fixes it there), so no alignment is applied. This equals
    evo's APE translation RMSE without alignment on the SE(2)-projected poses.
    """
    reference_xy, estimate_xy = _trajectories(reference_xy, estimate_xy)
    error = estimate_xy - reference_xy
    return float(np.sqrt(np.mean(np.sum(error**2, axis=1))))


def max_xy_error(reference_xy: np.ndarray, estimate_xy: np.ndarray) -> float:
    """Largest horizontal position error over the trajectory, metres."""
    reference_xy, estimate_xy = _trajectories(reference_xy, estimate_xy)
    return float(np.max(np.linalg.norm(estimate_xy - reference_xy, axis=1)))


def _trajectories(reference_xy: np.ndarray, estimate_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    reference_xy = np.asarray(reference_xy, dtype=np.float64)
    estimate_xy = np.asarray(estimate_xy, dtype=np.float64)
    if reference_xy.ndim != 2 or reference_xy.shape[1] != 2 or len(reference_xy) == 0:
        raise ValueError(f"trajectories must be non-empty (N, 2) positions, got {reference_xy.shape}")
    if estimate_xy.shape != reference_xy.shape:
        raise ValueError(
            f"estimate {estimate_xy.shape} and reference {reference_xy.shape} differ in shape"
        )
    return reference_xy, estimate_xy


def ate_summary(per_sequence_ate: np.ndarray) -> tuple[float, float]:
    """(mean, worst) of per-sequence ATE values, metres (the paper's ATE mu/max)."""
    values = np.asarray(per_sequence_ate, dtype=np.float64)
    if values.ndim != 1 or len(values) == 0:
        raise ValueError(f"need a non-empty (S,) array of per-sequence ATE, got shape {values.shape}")
    return float(values.mean()), float(values.max())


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


@dataclass(frozen=True)
class PgoStats:
    """What the optimiser did on one sequence's graph (see :class:`qcsa.pgo.PgoResult`)."""

    evaluations: int
    iterations: int
    budget_exhausted: bool
    initial_error: float
    final_error: float


@dataclass(frozen=True)
class SequenceMetrics:
    """Metrics of one (policy, descriptor, sequence); a part is None when the stage has none of it."""

    counts: FactorCounts | None = None  # loop-factor counts (None: the odometry-only run)
    check: MeasurementCheck | None = None  # measurement check (None: pair-level stages without measurements)
    ate_m: float | None = None  # XY RMSE of the optimised trajectory, metres (None: no pose graph)
    max_error_m: float | None = None  # worst XY error, metres
    pgo: PgoStats | None = None
    boundary: float | None = None  # the admission boundary of an LLR stage (+inf: nothing admitted)
    harm: HarmCounts | None = None  # harmful / correctly measured factors (None: no measurements)


@dataclass(frozen=True)
class Summary:
    """Metrics pooled over sequences (or over descriptors): summed counts, ATE mean and worst (metres)."""

    counts: FactorCounts | None
    check: MeasurementCheck | None
    ate_mean_m: float | None
    ate_max_m: float | None
    harm: HarmCounts | None = None


def _total(parts: list) -> Any:
    if any(part is None for part in parts):
        return None
    total = parts[0]
    for part in parts[1:]:
        total = total + part
    return total


@dataclass(frozen=True)
class MetricsRecord:
    """The metrics of one policy (and descriptor) on every evaluation sequence, in sequence order."""

    policy: str  # factor policy, LLR stage, or "odometry"
    descriptor: str | None  # None for the odometry-only run
    sequences: dict[str, SequenceMetrics] = field(default_factory=dict)

    @property
    def pooled(self) -> Summary:
        """Counts summed over sequences (rates are ratios of sums), ATE mean and worst over sequences."""
        entries = list(self.sequences.values())
        if not entries:
            raise ValueError(f"{self.policy}: pooling needs at least one sequence")
        ate = [e.ate_m for e in entries]
        ate_mean, ate_max = (None, None) if None in ate else ate_summary(np.asarray(ate))
        return Summary(
            _total([e.counts for e in entries]),
            _total([e.check for e in entries]),
            ate_mean,
            ate_max,
            _total([e.harm for e in entries]),
        )


def by_policy(records: list[MetricsRecord]) -> dict[str, list[MetricsRecord]]:
    """Records grouped by policy, in order of first appearance; each (policy, descriptor) once."""
    unique = {(record.policy, record.descriptor): record for record in records}
    groups: dict[str, list[MetricsRecord]] = {}
    for (policy, _), record in unique.items():
        groups.setdefault(policy, []).append(record)
    return groups


def aggregate(summaries: list[Summary]) -> Summary:
    """The paper's aggregate over descriptor families: counts summed, ATE mean the mean of the families'
    mean ATE and ATE max the worst sequence of any family (metres)."""
    if not summaries:
        raise ValueError("the aggregate needs at least one descriptor")
    ate_mean = [s.ate_mean_m for s in summaries]
    has_ate = None not in ate_mean
    return Summary(
        _total([s.counts for s in summaries]),
        _total([s.check for s in summaries]),
        float(np.mean(ate_mean)) if has_ate else None,
        float(np.max([s.ate_max_m for s in summaries])) if has_ate else None,
        _total([s.harm for s in summaries]),
    )


def _summary_json(
    counts: FactorCounts | None, check: MeasurementCheck | None, harm: HarmCounts | None
) -> dict[str, Any]:
    entry: dict[str, Any] = {}
    if counts is not None:
        entry |= asdict(counts) | {
            "accepted": counts.accepted,
            "precision": counts.precision,
            "recall": counts.recall,
            "fa_per_1k": counts.fa_per_1k,
            "accepted_per_query": counts.accepted_per_query,
            "gicp_per_query": counts.gicp_per_query,
        }
    if check is not None:
        entry |= asdict(check) | {"wrong_measurement_share": check.wrong_share}
    if harm is not None:
        entry |= harm.as_dict()
    return entry


def _sequence_json(metrics: SequenceMetrics) -> dict[str, Any]:
    entry = _summary_json(metrics.counts, metrics.check, metrics.harm)
    if metrics.ate_m is not None:
        entry |= {"ate_m": metrics.ate_m, "max_error_m": metrics.max_error_m}
    if metrics.pgo is not None:
        entry |= {f"pgo_{key}": value for key, value in asdict(metrics.pgo).items()}
    if metrics.boundary is not None:
        entry["boundary"] = metrics.boundary if math.isfinite(metrics.boundary) else None
    return entry


def record_json(record: MetricsRecord) -> dict[str, Any]:
    """The JSON document of a record: per-sequence entries and the pooled summary (rates included)."""
    pooled = record.pooled
    summary = _summary_json(pooled.counts, pooled.check, pooled.harm)
    if pooled.ate_mean_m is not None:
        summary |= {"ate_mean_m": pooled.ate_mean_m, "ate_max_m": pooled.ate_max_m}
    head = {"policy": record.policy} | ({} if record.descriptor is None else {"descriptor": record.descriptor})
    return head | {"sequences": {s: _sequence_json(m) for s, m in record.sequences.items()}, "pooled": summary}


def _json_safe(value: Any) -> Any:
    """NaN floats (undefined rates) become null: standard JSON has no NaN."""
    if isinstance(value, dict):
        return {key: _json_safe(item) for key, item in value.items()}
    if isinstance(value, float) and math.isnan(value):
        return None
    return value


def write_metrics(record: MetricsRecord, path: str | Path) -> None:
    """Write a record's JSON atomically, NaN rates as null."""
    text = json.dumps(_json_safe(record_json(record)), indent=2, allow_nan=False) + "\n"
    with atomic_write(path) as handle:
        handle.write(text.encode())


def _parts(entry: dict[str, Any], cls: type) -> Any:
    names = [f.name for f in fields(cls)]
    return cls(**{name: entry[name] for name in names}) if names[0] in entry else None


def _sequence_from_json(entry: dict[str, Any]) -> SequenceMetrics:
    pgo = {f.name: entry[f"pgo_{f.name}"] for f in fields(PgoStats)} if "pgo_evaluations" in entry else None
    boundary = entry.get("boundary", None)
    return SequenceMetrics(
        counts=_parts(entry, FactorCounts),
        check=_parts(entry, MeasurementCheck),
        ate_m=entry.get("ate_m"),
        max_error_m=entry.get("max_error_m"),
        pgo=None if pgo is None else PgoStats(**pgo),
        boundary=(math.inf if boundary is None else float(boundary)) if "boundary" in entry else None,
        harm=HarmCounts(entry["n_factors"], entry["n_harmful"], entry["n_correct_measurement"])
        if "n_harmful" in entry
        else None,
    )


def read_metrics(path: str | Path) -> MetricsRecord:
    """Read a metrics JSON file into its record; errors name the file."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: metrics file not found")
    try:
        document = json.loads(path.read_text())
        return MetricsRecord(
            document["policy"],
            document.get("descriptor"),
            {seq: _sequence_from_json(entry) for seq, entry in document["sequences"].items()},
        )
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON ({exc})") from None
    except (KeyError, TypeError) as exc:
        raise ValueError(f"{path}: not a metrics record (missing or malformed {exc})") from None
