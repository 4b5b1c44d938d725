"""The metrics record of one (policy, descriptor) over the evaluation sequences, and its JSON file.

A :class:`MetricsRecord` holds per sequence the loop-factor counts and the measurement check
(:mod:`qcsa.metrics.counts`), the harmful and correctly measured factors (:mod:`qcsa.metrics.harm`), ATE
(:mod:`qcsa.metrics.trajectory`) and the optimiser's effort; :attr:`MetricsRecord.pooled` pools them over
sequences and :func:`aggregate` over descriptor families (the paper's aggregate rows). One record is one file
(``metrics/{policy}/{descriptor}.json``, ``metrics/odometry.json``, ``llr_stages/{stage}/{descriptor}.json``),
written and read by :func:`write_metrics` / :func:`read_metrics`; NaN rates are stored as null.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from qcsa.io.atomic import atomic_write
from qcsa.metrics.counts import FactorCounts, MeasurementCheck
from qcsa.metrics.harm import HarmCounts
from qcsa.metrics.trajectory import ate_summary


@dataclass(frozen=True)
class PgoStats:
    """What the optimiser did on one sequence's graph (see :class:`qcsa.pgo.graph.PgoResult`)."""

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
