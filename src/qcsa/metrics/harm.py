"""Harmful factors and measurement precision: counts a table needs beside the paper's P/R/FA.

Both judge a factor by its measurement (``error_m``, ``error_deg`` of a factor table, see
:mod:`qcsa.admission.factors`), not by its motion-cluster label:

* ``n_harmful``: factors whose measurement is off the reference relative pose by at least
  ``diagnostics.harmful_error_m`` or ``diagnostics.harmful_error_deg``
  (:func:`qcsa.metrics.factor_quality.harmful`);
* ``n_correct_measurement``: factors, true or false, whose measurement lies within the tolerance that
  defines a reference loop (``labels.loop_max_distance_m``, ``labels.loop_max_rotation_deg``;
  :func:`qcsa.metrics.factor_quality.correct_measurement`). Measurement precision is their share of all
  factors.

Counts pool over sequences and descriptors by addition; rates are ratios of the pooled counts.
"""

from __future__ import annotations

from dataclasses import dataclass

import pandas as pd

from qcsa.config import DiagnosticsConfig, LabelsConfig
from qcsa.metrics.factor_quality import correct_measurement, harmful


@dataclass(frozen=True)
class HarmCounts:
    """Factor counts of one sequence (or pooled): all factors, harmful ones, correctly measured ones."""

    n_factors: int
    n_harmful: int
    n_correct_measurement: int

    def __add__(self, other: "HarmCounts") -> "HarmCounts":
        return HarmCounts(
            self.n_factors + other.n_factors,
            self.n_harmful + other.n_harmful,
            self.n_correct_measurement + other.n_correct_measurement,
        )

    @property
    def measurement_precision(self) -> float:
        """Share of all factors with a correct measurement (NaN without factors)."""
        return self.n_correct_measurement / self.n_factors if self.n_factors else float("nan")

    def as_dict(self) -> dict:
        """The columns a table or metrics entry adds: harmful and correct counts, measurement precision."""
        return {
            "n_harmful": self.n_harmful,
            "n_correct_measurement": self.n_correct_measurement,
            "measurement_precision": self.measurement_precision,
        }


def harm_counts(factors: pd.DataFrame, diagnostics: DiagnosticsConfig, labels: LabelsConfig) -> HarmCounts:
    """HarmCounts of a factor table's rows (any number of sequences) under the config's thresholds."""
    n_harmful = harmful(factors, diagnostics.harmful_error_m, diagnostics.harmful_error_deg).sum()
    n_correct = correct_measurement(factors, labels.loop_max_distance_m, labels.loop_max_rotation_deg).sum()
    return HarmCounts(len(factors), int(n_harmful), int(n_correct))
