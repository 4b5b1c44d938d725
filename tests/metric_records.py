"""Metrics records with hand-chosen pooled values, for the table tests."""

from __future__ import annotations

import math

from qcsa.metrics.counts import FactorCounts, MeasurementCheck
from qcsa.metrics.harm import HarmCounts
from qcsa.metrics.record import MetricsRecord, SequenceMetrics

ZERO_COUNTS = FactorCounts(0, 0, 0, 0, 0, 0)


def ate_values(mean: float, worst: float) -> list[float]:
    """Non-negative per-sequence ATE values whose mean is ``mean`` and maximum ``worst`` (metres)."""
    n = math.ceil(worst / mean) + 1
    rest = (n * mean - worst) / (n - 1)
    return [rest] * (n - 1) + [worst]


def record(policy: str, descriptor: str | None, counts: FactorCounts | None, check: MeasurementCheck | None,
           ate: list[float], harm: HarmCounts | None = None) -> MetricsRecord:  # fmt: skip
    """A record whose first sequence holds all of ``counts``, ``check`` and ``harm``, one sequence per ATE value."""
    entries = {}
    for i, ate_m in enumerate(ate):
        first = i == 0
        entries[f"s{i}"] = SequenceMetrics(
            None if counts is None else counts if first else ZERO_COUNTS,
            None if check is None else check if first else MeasurementCheck(0, 0),
            ate_m=ate_m,
            max_error_m=ate_m,
            harm=None if harm is None else harm if first else HarmCounts(0, 0, 0),
        )
    return MetricsRecord(policy, descriptor, entries)
