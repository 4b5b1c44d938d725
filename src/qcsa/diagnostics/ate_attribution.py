"""Where a run's ATE comes from: the pose graph of one sequence rebuilt without its worst factors.

A run is one (policy, descriptor, sequence): its factors (a factor table's rows, see
:mod:`qcsa.admission.factors`), the odometry and the reference. Every graph below is the run's graph
(:func:`qcsa.pgo.graph.optimize_pose_graph`, anchored at the reference's first pose) with the same optimiser
configuration, the paper's evaluation cap included, except where stated:

* ``ate_all_m``: all factors (the run as the pipeline optimises it); whether the cap stopped it
  (``budget_exhausted``) and its evaluation count;
* ``ate_minus_<k>_m`` for each k of ``diagnostics.removal_counts``: the k factors of largest measurement
  error removed (all of them when the run has k or fewer);
* ``ate_harmful_removed_m``: every harmful factor removed (:func:`qcsa.metrics.factor_quality.harmful`);
* ``ate_converged_m``: all factors, the cap raised to ``diagnostics.converged_max_evaluations``; ``converged``
  says whether it stopped by convergence within that budget;
* ``ate_odometry_m``: no factors (the odometry-only run of the sequence).

Ranking by measurement error. A factor's error has a translation part ``error_m`` (m) and a rotation part
``error_deg`` (deg); they are combined into one translation-equivalent error, metres,
``error_m + error_deg * loop_max_distance_m / loop_max_rotation_deg``: the reference-loop tolerance sets
the exchange rate (by default 0.5 m for 12 deg, so a 180 deg flip counts as 7.5 m). Factors are removed
largest first; ties keep the factor table's order. Removing factors never reorders the others, so a graph
without the k worst factors is exactly the graph built from the remaining rows.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from qcsa.config import DiagnosticsConfig, LabelsConfig, PgoConfig
from qcsa.io.atomic import atomic_write
from qcsa.io.files import read_csv
from qcsa.metrics.factor_quality import harmful
from qcsa.metrics.harm import HarmCounts, harm_counts
from qcsa.metrics.trajectory import ate_xy_rmse
from qcsa.pgo.evaluation import optimise_sequence
from qcsa.pgo.graph import PgoResult


def measurement_error_score(factors: pd.DataFrame, labels: LabelsConfig) -> np.ndarray:
    """(F,) translation-equivalent measurement error, metres (see the module docstring)."""
    metres_per_degree = labels.loop_max_distance_m / labels.loop_max_rotation_deg
    return (factors["error_m"] + factors["error_deg"] * metres_per_degree).to_numpy(dtype=np.float64)


def worst_factor_order(factors: pd.DataFrame, labels: LabelsConfig) -> np.ndarray:
    """(F,) row positions of ``factors``, largest translation-equivalent error first, ties in table order."""
    return np.argsort(-measurement_error_score(factors, labels), kind="stable")


def ate_minus_column(k: int) -> str:
    """CSV column of the ATE with the k worst factors removed."""
    return f"ate_minus_{k}_m"


@dataclass(frozen=True)
class WorstFactor:
    """One of a run's worst factors: keyframes (q, t), measurement error (m, deg) and its label."""

    q: int
    t: int
    error_m: float
    error_deg: float
    reference_positive: bool

    def compact(self) -> str:
        """``q-t:<error_m>m/<error_deg>deg/<T|F>`` (T: reference-positive factor)."""
        label = "T" if self.reference_positive else "F"
        return f"{self.q}-{self.t}:{self.error_m:.3f}m/{self.error_deg:.1f}deg/{label}"


@dataclass(frozen=True, eq=False)
class AteAttribution:
    """The ATE attribution of one run (module docstring); ATE values in metres."""

    seq: str
    harm: HarmCounts
    n_false: int  # reference-negative factors
    ate_odometry_m: float
    ate_all_m: float
    evaluations: int  # of the capped run with all factors
    budget_exhausted: bool
    ate_minus_m: dict[int, float]  # k -> ATE with the k worst factors removed
    ate_harmful_removed_m: float
    ate_converged_m: float
    converged_evaluations: int
    converged: bool
    worst_factors: tuple[WorstFactor, ...]  # the max(k) worst factors, worst first

    def row(self) -> dict:
        """One CSV row; ``worst_factors`` as space-separated :meth:`WorstFactor.compact` entries."""
        return {
            "seq": self.seq,
            "n_factors": self.harm.n_factors,
            "n_false": self.n_false,
            "n_harmful": self.harm.n_harmful,
            "n_correct_measurement": self.harm.n_correct_measurement,
            "ate_odometry_m": self.ate_odometry_m,
            "ate_all_m": self.ate_all_m,
            **{ate_minus_column(k): ate for k, ate in self.ate_minus_m.items()},
            "ate_harmful_removed_m": self.ate_harmful_removed_m,
            "ate_converged_m": self.ate_converged_m,
            "budget_exhausted": self.budget_exhausted,
            "evaluations": self.evaluations,
            "converged": self.converged,
            "converged_evaluations": self.converged_evaluations,
            "worst_factors": " ".join(factor.compact() for factor in self.worst_factors),
        }


class _GraphRuns:
    """The optimised graphs of one run, each distinct one optimised once.

    A graph is given by the factor rows it keeps (in table order) and its evaluation cap. Graphs that keep the
    same rows are one graph (the odometry-only graph, "minus k" for k at least the factor count, "harmful
    removed" with no harmful factor). A graph that stopped by convergence under a cap is the same run under any
    larger cap (LM's path does not depend on the cap until it binds), so the converged run reuses it.
    """

    def __init__(self, factors: pd.DataFrame, odometry: np.ndarray, reference: np.ndarray, config: PgoConfig):
        self.factors, self.odometry, self.reference, self.config = factors, odometry, reference, config
        self.runs: dict[tuple[tuple[int, ...], int], tuple[PgoResult, float]] = {}

    def keeping(self, rows: np.ndarray, max_evaluations: int) -> tuple[PgoResult, float]:
        """The graph of the factor rows ``rows`` (ascending positions) under the cap, and its ATE (m)."""
        rows = tuple(int(row) for row in rows)
        for (kept, cap), (result, ate) in self.runs.items():
            if kept == rows and cap <= max_evaluations and not result.budget_exhausted:
                return result, ate
        key = (rows, max_evaluations)
        if key not in self.runs:
            config = self.config.model_copy(update={"max_evaluations": max_evaluations})
            result = optimise_sequence(self.factors.iloc[list(rows)], self.odometry, self.reference, config)
            self.runs[key] = result, ate_xy_rmse(self.reference[:, :2], result.poses[:, :2])
        return self.runs[key]

    def without(self, removed: np.ndarray) -> float:
        """The ATE (m) of the graph without the factor rows ``removed``, under the configured cap."""
        keep = np.ones(len(self.factors), dtype=bool)
        keep[removed] = False
        return self.keeping(np.flatnonzero(keep), self.config.max_evaluations)[1]


def attribute_ate(
    seq: str,
    factors: pd.DataFrame,
    odometry: np.ndarray,
    reference: np.ndarray,
    *,
    pgo: PgoConfig,
    diagnostics: DiagnosticsConfig,
    labels: LabelsConfig,
) -> AteAttribution:
    """The ATE attribution of one run: its factor rows, (N, 3) odometry and reference poses (m, rad)."""
    factors = factors.reset_index(drop=True)
    order = worst_factor_order(factors, labels)
    graphs = _GraphRuns(factors, odometry, reference, pgo)
    every_row = np.arange(len(factors))
    capped, ate_all = graphs.keeping(every_row, pgo.max_evaluations)
    converged, ate_converged = graphs.keeping(every_row, diagnostics.converged_max_evaluations)
    is_harmful = harmful(factors, diagnostics.harmful_error_m, diagnostics.harmful_error_deg)
    worst = factors.iloc[order[: max(diagnostics.removal_counts)]]
    return AteAttribution(
        seq=seq,
        harm=harm_counts(factors, diagnostics, labels),
        n_false=int((~factors["reference_positive"].to_numpy(dtype=bool)).sum()),
        ate_odometry_m=graphs.without(every_row),
        ate_all_m=ate_all,
        evaluations=capped.evaluations,
        budget_exhausted=capped.budget_exhausted,
        ate_minus_m={k: graphs.without(order[:k]) for k in diagnostics.removal_counts},
        ate_harmful_removed_m=graphs.without(np.flatnonzero(is_harmful)),
        ate_converged_m=ate_converged,
        converged_evaluations=converged.evaluations,
        converged=not converged.budget_exhausted,
        worst_factors=tuple(
            WorstFactor(int(row.q), int(row.t), float(row.error_m), float(row.error_deg), bool(row.reference_positive))
            for row in worst.itertuples()
        ),
    )


def attribution_columns(removal_counts: list[int]) -> list[str]:
    """The per-run CSV's columns for the configured removal counts, in file order."""
    return [
        "seq", "n_factors", "n_false", "n_harmful", "n_correct_measurement", "ate_odometry_m", "ate_all_m",
        *(ate_minus_column(k) for k in removal_counts), "ate_harmful_removed_m", "ate_converged_m",
        "budget_exhausted", "evaluations", "converged", "converged_evaluations", "worst_factors",
    ]  # fmt: skip


def write_attribution(records: list[AteAttribution], path: str | Path) -> None:
    """Write one run's records (one row per sequence) as CSV atomically."""
    table = pd.DataFrame([record.row() for record in records])
    with atomic_write(path) as handle:
        handle.write(table.to_csv(index=False).encode())


def read_attribution(path: str | Path, removal_counts: list[int]) -> pd.DataFrame:
    """Read a per-run CSV written by :func:`write_attribution`; errors name the file."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: ATE attribution file not found")
    table = read_csv(path, "ATE attribution file", keep_default_na=False, na_values=[""],
                     dtype={"seq": str, "worst_factors": str})  # fmt: skip
    missing = [column for column in attribution_columns(removal_counts) if column not in table.columns]
    if missing:
        raise ValueError(f"{path}: missing columns {missing} (removal counts {removal_counts})")
    return table.astype({"budget_exhausted": bool, "converged": bool}).fillna({"worst_factors": ""})
