"""From factors to outcomes: SE(2) pose graphs per sequence and the paper's metrics (Sec. IV-B).

A policy's factors of one sequence go into :func:`qcsa.pgo.optimize_pose_graph`
with the odometry and the reference's first pose as the anchor; with no
factors the graph returns the odometry itself (the odometry-only run).
Trajectories are stored as ``pgo/{policy}/{descriptor}.parquet`` (columns
TRAJECTORY_COLUMNS: ``seq, k, x, y, yaw``; metres, radians).

Metrics (``metrics/{policy}/{descriptor}.json``) follow :mod:`qcsa.metrics`:
repeated factors on one motion-cluster pair count once in TP/FP, P, R and
FA/1k, while ``n_factors`` counts the graph's edges; counts pool over
sequences by summation; ATE is the XY RMSE per sequence, summarised as the
mean and the worst sequence. Each factor's measurement is also checked
against the reference relative pose: a reference-positive factor whose
measurement is off by at least the tolerance that defines a reference loop
(``labels.loop_max_distance_m`` in translation or more than
``labels.loop_max_rotation_deg`` in rotation) counts as a wrong measurement:
the factor links the right places but tells the graph a pose that would not
even pass as the same place, typically a registration that converged 180 deg
off in an aisle that looks alike both ways.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from qcsa.admission.storage import read_parquet, require_columns, write_parquet
from qcsa.config import PgoConfig
from qcsa.io.atomic import atomic_write
from qcsa.labels import ReferenceLabels
from qcsa.metrics import FactorCounts, ate_summary, ate_xy_rmse, factor_counts, max_xy_error
from qcsa.pgo import PgoResult, optimize_pose_graph

TRAJECTORY_COLUMNS = ("seq", "k", "x", "y", "yaw")


def optimise_sequence(
    factors: pd.DataFrame | None, odometry: np.ndarray, reference: np.ndarray, config: PgoConfig
) -> PgoResult:
    """The pose graph of one sequence: (N, 3) odometry plus the factors' SE(2) measurements (None: no
    loop factors, the odometry-only run), anchored at the first of the (N, 3) reference poses."""
    if factors is None:
        pairs, measurements = np.zeros((0, 2), dtype=np.int64), np.zeros((0, 3))
    else:
        pairs = factors[["q", "t"]].to_numpy(dtype=np.int64)
        measurements = factors[["meas_x", "meas_y", "meas_yaw"]].to_numpy(dtype=np.float64)
    return optimize_pose_graph(odometry, pairs, measurements, anchor=reference[0], config=config)


def trajectory_rows(seq: str, poses: np.ndarray) -> pd.DataFrame:
    """TRAJECTORY_COLUMNS rows of one sequence's (N, 3) poses."""
    x, y, yaw = np.asarray(poses, dtype=np.float64).T
    return pd.DataFrame({"seq": seq, "k": np.arange(len(x)), "x": x, "y": y, "yaw": yaw})


def write_trajectories(table: pd.DataFrame, path: str | Path) -> None:
    """Write a trajectory table atomically."""
    write_parquet(require_columns(table, TRAJECTORY_COLUMNS, path), path)


def read_trajectories(path: str | Path) -> dict[str, np.ndarray]:
    """``pgo/...parquet`` as {seq: (N, 3) poses}, in file order."""
    table, _ = read_parquet(path, "trajectory table")
    table = require_columns(table, TRAJECTORY_COLUMNS, path)
    return {
        str(seq): group.sort_values("k")[["x", "y", "yaw"]].to_numpy(dtype=np.float64)
        for seq, group in table.groupby("seq", sort=False)
    }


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
        return self.wrong_measurements / self.true_factors if self.true_factors else float("nan")


def measurement_check(factors: pd.DataFrame, max_error_m: float, max_error_deg: float) -> MeasurementCheck:
    """Counts of reference-positive factors and of those whose measurement error reaches ``max_error_m``
    (translation, metres) or exceeds ``max_error_deg`` (rotation, degrees)."""
    true = factors[factors["reference_positive"]]
    wrong = (true["error_m"] >= max_error_m) | (true["error_deg"] > max_error_deg)
    return MeasurementCheck(len(true), int(wrong.sum()))


def _counts_dict(counts: FactorCounts, check: MeasurementCheck) -> dict:
    return {
        **asdict(counts),
        "precision": counts.precision,
        "recall": counts.recall,
        "fa_per_1k": counts.fa_per_1k,
        "accepted_per_query": counts.accepted_per_query,
        "gicp_per_query": counts.gicp_per_query,
        **asdict(check),
        "wrong_measurement_share": check.wrong_share,
    }


def sequence_metrics(
    factors: pd.DataFrame,
    counters: tuple[int, int],
    labels: ReferenceLabels,
    reference: np.ndarray,
    result: PgoResult,
    *,
    max_error_m: float,
    max_error_deg: float,
) -> tuple[FactorCounts, MeasurementCheck, dict]:
    """Counts, measurement check and the JSON entry of one sequence.

    ``counters`` are (query groups, gate evaluations); ``reference`` the (N, 3)
    reference poses; ``result`` the sequence's optimised graph; the error
    thresholds (m, deg) go to :func:`measurement_check`.
    """
    n_query_groups, n_gate_evaluations = counters
    counts = factor_counts(
        labels,
        factors[["q", "t"]].to_numpy(dtype=np.int64),
        n_query_groups=n_query_groups,
        n_gate_evaluations=n_gate_evaluations,
    )
    check = measurement_check(factors, max_error_m, max_error_deg)
    entry = {
        **_counts_dict(counts, check),
        "ate_m": ate_xy_rmse(reference[:, :2], result.poses[:, :2]),
        "max_error_m": max_xy_error(reference[:, :2], result.poses[:, :2]),
        "pgo_evaluations": result.evaluations,
        "pgo_iterations": result.iterations,
        "pgo_budget_exhausted": result.budget_exhausted,
        "pgo_initial_error": result.initial_error,
        "pgo_final_error": result.final_error,
    }
    return counts, check, entry


def pooled_metrics(counts: list[FactorCounts], checks: list[MeasurementCheck], ate_m: list[float]) -> dict:
    """Counts and rates pooled over sequences (ratios of sums) and the ATE mean and worst, metres."""
    if not counts:
        raise ValueError("pooling needs at least one sequence")
    total_counts, total_check = counts[0], checks[0]
    for more_counts, more_check in zip(counts[1:], checks[1:]):
        total_counts, total_check = total_counts + more_counts, total_check + more_check
    ate_mean, ate_max = ate_summary(np.asarray(ate_m))
    return {**_counts_dict(total_counts, total_check), "ate_mean_m": ate_mean, "ate_max_m": ate_max}


def odometry_metrics(reference: dict[str, np.ndarray], odometry: dict[str, np.ndarray]) -> dict:
    """ATE and worst error per sequence of the odometry-only trajectories, and their mean and worst ATE."""
    sequences = {
        seq: {
            "ate_m": ate_xy_rmse(reference[seq][:, :2], odometry[seq][:, :2]),
            "max_error_m": max_xy_error(reference[seq][:, :2], odometry[seq][:, :2]),
        }
        for seq in reference
    }
    ate_mean, ate_max = ate_summary(np.array([entry["ate_m"] for entry in sequences.values()]))
    return {"policy": "odometry", "sequences": sequences, "pooled": {"ate_mean_m": ate_mean, "ate_max_m": ate_max}}


def _json_safe(value: Any) -> Any:
    """NaN floats (undefined rates) become null: standard JSON has no NaN."""
    if isinstance(value, dict):
        return {key: _json_safe(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(item) for item in value]
    if isinstance(value, float) and math.isnan(value):
        return None
    return value


def write_metrics(metrics: dict, path: str | Path) -> None:
    """Write a metrics file atomically, NaN as null."""
    text = json.dumps(_json_safe(metrics), indent=2, allow_nan=False) + "\n"
    with atomic_write(path) as handle:
        handle.write(text.encode())


def read_metrics(path: str | Path) -> dict:
    """Read ``metrics/...json``; errors name the file."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: metrics file not found")
    try:
        metrics = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON ({exc})") from None
    if "pooled" not in metrics or "sequences" not in metrics:
        raise ValueError(f"{path}: needs the keys 'sequences' and 'pooled'")
    return metrics


def pooled_counts(metrics: dict) -> tuple[FactorCounts, MeasurementCheck]:
    """The pooled factor counts and measurement check of a metrics file's contents."""
    pooled = metrics["pooled"]
    counts = FactorCounts(**{f.name: int(pooled[f.name]) for f in fields(FactorCounts)})
    check = MeasurementCheck(**{f.name: int(pooled[f.name]) for f in fields(MeasurementCheck)})
    return counts, check
