"""Factor tables: the loop factors a policy inserts (``factors/{policy}/{descriptor}.parquet``).

One row per inserted factor, in the proposal's columns (see
:mod:`qcsa.admission.proposals`) followed by

* ``fitness``, ``inlier_rmse`` (m) and ``passed`` (the precision gate's
  decision) of the pair's registration;
* ``meas_x``, ``meas_y`` (m), ``meas_yaw`` (rad): the measurement, the G-ICP
  transform projected to SE(2): the pose of t in the frame of q, as in
  ``BetweenFactorPose2(q, t, meas)``;
* ``ref_x``, ``ref_y`` (m), ``ref_yaw`` (rad): the same relative pose from the
  reference trajectory;
* ``error_m`` and ``error_deg``: the measurement's translation (m) and
  rotation (deg) error against the reference relative pose;
* ``c_q``, ``c_t``: the keyframes' motion clusters and ``reference_positive``:
  whether that cluster pair is a reference loop.

Counters (one row per sequence, ``seq, n_query_groups, n_gate_evaluations``)
travel in the file's metadata: a query group is a keyframe with at least one
retrieval candidate (paper Sec. IV-B), a gate evaluation one registration the
policy asked for.

Every policy builds its factors with the same per-sequence step
(:func:`sequence_factors`): join its candidate pairs to the gate results, let
the policy's :data:`Admission` pick the inserted rows and count its gate
evaluations, add the reference columns and the counters row.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from qcsa.admission.proposals import PROPOSAL_COLUMNS, as_dtypes, validate_proposals
from qcsa.admission.storage import TableFormatError, read_parquet, require_columns, write_parquet
from qcsa.config import GateConfig
from qcsa.gate.table import gate_transforms, lookup, passes_gate, read_gate_table
from qcsa.io.sequence import planar_poses, read_keyframes
from qcsa.labels import ReferenceLabels
from qcsa.metrics.counts import factor_is_true, query_groups
from qcsa.poses import reference_relative_poses, relative_pose_error, transform_to_se2
from qcsa.scores.storage import ScoreFile

log = logging.getLogger(__name__)

GATE_RESULT_COLUMNS = ("fitness", "inlier_rmse", "passed", "meas_x", "meas_y", "meas_yaw")
REFERENCE_COLUMNS = ("ref_x", "ref_y", "ref_yaw", "error_m", "error_deg", "c_q", "c_t", "reference_positive")
FACTOR_COLUMNS = (*PROPOSAL_COLUMNS, *GATE_RESULT_COLUMNS, *REFERENCE_COLUMNS)
COUNTER_COLUMNS = ("seq", "n_query_groups", "n_gate_evaluations")


def keyframe_pairs(table: pd.DataFrame) -> np.ndarray:
    """(M, 2) int64 keyframe pairs (q, t) of a table's rows."""
    return np.column_stack([table["q"].to_numpy(dtype=np.int64), table["t"].to_numpy(dtype=np.int64)])


def pairs_among(pairs: np.ndarray, among: np.ndarray) -> np.ndarray:
    """(M,) whether each of the (M, 2) non-negative keyframe pairs (q, t) is one of the (K, 2) pairs ``among``."""
    pairs, among = (np.asarray(p, dtype=np.int64).reshape(-1, 2) for p in (pairs, among))
    width = int(max(pairs.max(initial=0), among.max(initial=0))) + 1  # q * width + t is one number per pair
    return np.isin(pairs[:, 0] * width + pairs[:, 1], among[:, 0] * width + among[:, 1])


def join_gate_results(proposals: pd.DataFrame, gate_table: pd.DataFrame, config: GateConfig) -> pd.DataFrame:
    """One sequence's proposals with their registration (GATE_RESULT_COLUMNS appended), in proposal order.

    Every proposal must have been gated with the same initial yaw; the gate
    decision is taken with ``config``'s thresholds.
    """
    proposals = validate_proposals(proposals, "proposals")
    if proposals["seq"].nunique() > 1:
        raise ValueError(f"join one sequence at a time, got {sorted(proposals['seq'].unique())}")
    rows = lookup(gate_table, keyframe_pairs(proposals))
    yaw, gated_yaw = proposals["yaw"].to_numpy(), rows["init_yaw"].to_numpy()
    if not ((yaw == gated_yaw) | (np.isnan(yaw) & np.isnan(gated_yaw))).all():
        raise ValueError("a proposal was gated with another initial yaw: the gate table is stale")
    measurement = transform_to_se2(gate_transforms(rows))
    fitness, inlier_rmse = rows["fitness"].to_numpy(), rows["inlier_rmse"].to_numpy()
    results = {
        "fitness": fitness,
        "inlier_rmse": inlier_rmse,
        "passed": passes_gate(fitness, inlier_rmse, config),
        "meas_x": measurement[:, 0],
        "meas_y": measurement[:, 1],
        "meas_yaw": measurement[:, 2],
    }
    return pd.concat([proposals, pd.DataFrame(results, index=proposals.index)], axis=1)


def factor_rows(
    inserted: pd.DataFrame, reference_poses: np.ndarray, labels: ReferenceLabels
) -> pd.DataFrame:
    """Inserted gated proposals of one sequence with the reference columns; FACTOR_COLUMNS order.

    ``reference_poses`` are the sequence's (N, 3) reference planar poses
    (x, y in m, yaw in rad); ``labels`` its reference labels.
    """
    if len(reference_poses) != labels.n_keyframes:
        raise ValueError(f"{len(reference_poses)} reference poses but labels of {labels.n_keyframes} keyframes")
    pairs = keyframe_pairs(inserted)
    reference = reference_relative_poses(reference_poses, pairs)
    measurement = np.column_stack([inserted[c].to_numpy() for c in ("meas_x", "meas_y", "meas_yaw")])
    error_m, error_deg = relative_pose_error(measurement, reference)
    clusters = labels.clusters_of(pairs)
    columns = {c: inserted[c] for c in (*PROPOSAL_COLUMNS, *GATE_RESULT_COLUMNS)} | {
        "ref_x": reference[:, 0],
        "ref_y": reference[:, 1],
        "ref_yaw": reference[:, 2],
        "error_m": error_m,
        "error_deg": error_deg,
        "c_q": clusters[:, 0],
        "c_t": clusters[:, 1],
        "reference_positive": factor_is_true(labels, pairs),
    }
    return pd.DataFrame(columns, index=inserted.index)


@dataclass(frozen=True, eq=False)
class SequenceInputs:
    """What a factor policy reads of one (descriptor, sequence): keyframes, labels, score file, gate table."""

    seq: str
    keyframes: pd.DataFrame
    labels: ReferenceLabels
    score_file: ScoreFile
    gate_table: pd.DataFrame

    @property
    def odometry(self) -> np.ndarray:
        """(N, 3) odometry positions (m) of the keyframes, the trajectory a robot has online."""
        return np.column_stack([self.keyframes[c].to_numpy(dtype=np.float64) for c in ("odo_x", "odo_y", "odo_z")])

    @classmethod
    def load(cls, seq: str, *, keyframes: str | Path, labels: str | Path, scores: str | Path, gate: str | Path):
        """Read the four files of one sequence."""
        score_file = ScoreFile.load(scores)
        if score_file.query_seq != seq:
            raise ValueError(f"{scores}: score file of {score_file.query_seq}, expected {seq}")
        return cls(seq, read_keyframes(keyframes), ReferenceLabels.load(labels), score_file, read_gate_table(gate))

    @classmethod
    def load_all(cls, sequences: list[str], *, keyframes: list, labels: list, scores: list, gate: list):
        """Read every sequence's files; each list is in ``sequences`` order."""
        files = zip(sequences, keyframes, labels, scores, gate, strict=True)
        return [cls.load(seq, keyframes=kf, labels=lab, scores=sc, gate=gt) for seq, kf, lab, sc, gt in files]


#: A policy's decision on one sequence: (its gated candidates, the sequence) -> (inserted rows, gate evaluations).
Admission = Callable[[pd.DataFrame, SequenceInputs], tuple[pd.DataFrame, int]]


def sequence_factors(
    inputs: SequenceInputs, candidates: pd.DataFrame, config: GateConfig, admit: Admission
) -> tuple[pd.DataFrame, dict]:
    """The factor rows (FACTOR_COLUMNS) and the counters row of one sequence.

    ``candidates`` are the proposal rows the policy asks the gate about on this
    sequence; ``admit`` picks the inserted ones among them once joined to the
    gate results (decided with ``config``'s thresholds).
    """
    gated = join_gate_results(candidates, inputs.gate_table, config)
    inserted, n_gate_evaluations = admit(gated, inputs)
    rows = factor_rows(inserted.reset_index(drop=True), planar_poses(inputs.keyframes, "ref"), inputs.labels)
    n_query_groups = query_groups(inputs.score_file)
    log.info(
        "%s: %d query groups, %d candidates, %d gate evaluations, %d passed, %d factors (%d reference-positive)",
        inputs.seq, n_query_groups, len(gated), n_gate_evaluations, int(gated["passed"].sum()), len(rows),
        int(rows["reference_positive"].sum()),
    )  # fmt: skip
    return rows, {"seq": inputs.seq, "n_query_groups": n_query_groups, "n_gate_evaluations": n_gate_evaluations}


def proposal_factors(
    proposals: pd.DataFrame, sequences: list[SequenceInputs], config: GateConfig, admit: Admission
) -> "FactorSet":
    """The factor set of a policy that picks among its own proposals: each sequence's rows go to ``admit``."""
    return FactorSet.concat(
        [sequence_factors(s, proposals[proposals["seq"] == s.seq], config, admit) for s in sequences]
    )


@dataclass(frozen=True, eq=False)
class FactorSet:
    """The factors of one (policy, descriptor) over all sequences and the per-sequence counters."""

    factors: pd.DataFrame  # FACTOR_COLUMNS
    counters: pd.DataFrame  # COUNTER_COLUMNS, one row per sequence, in sequence order

    @classmethod
    def concat(cls, parts: list[tuple[pd.DataFrame, dict]]) -> "FactorSet":
        """The set of per-sequence (factor rows, counters row) parts, in sequence order."""
        return cls(pd.concat([rows for rows, _ in parts], ignore_index=True), pd.DataFrame([c for _, c in parts]))

    @property
    def sequences(self) -> list[str]:
        return self.counters["seq"].tolist()

    def rows_of(self, seq: str) -> np.ndarray:
        """(len(factors),) bool: which factor rows are of one sequence."""
        return (self.factors["seq"] == seq).to_numpy(dtype=bool)

    def of(self, seq: str) -> pd.DataFrame:
        """The factors of one sequence."""
        return self.factors[self.rows_of(seq)].reset_index(drop=True)

    def counter(self, seq: str) -> tuple[int, int]:
        """(query groups, gate evaluations) of one sequence."""
        row = np.flatnonzero((self.counters["seq"] == seq).to_numpy(dtype=bool))
        if len(row) != 1:
            raise KeyError(f"no counters for sequence {seq!r}")
        return int(self.counters["n_query_groups"].iat[row[0]]), int(self.counters["n_gate_evaluations"].iat[row[0]])

    def save(self, path: str | Path) -> None:
        """Write the factors to parquet atomically, the counters into its metadata."""
        factors, counters = _validate(self.factors, self.counters, path)
        write_parquet(factors, path, {"counters": counters.to_dict(orient="list")})

    @classmethod
    def load(cls, path: str | Path) -> "FactorSet":
        """Read and validate ``factors/{policy}/{descriptor}.parquet``."""
        factors, metadata = read_parquet(path, "factor table")
        if metadata is None or "counters" not in metadata:
            raise TableFormatError(f"{path}: no per-sequence counters in the file's metadata")
        return cls(*_validate(factors, pd.DataFrame(metadata["counters"]), path))


def _validate(factors: pd.DataFrame, counters: pd.DataFrame, source: str | Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    factors = require_columns(factors, FACTOR_COLUMNS, source)
    counters = require_columns(counters, COUNTER_COLUMNS, f"{source} (counters)")
    counters = as_dtypes(counters, {"seq": str, "n_query_groups": np.int64, "n_gate_evaluations": np.int64})
    if counters["seq"].duplicated().any():
        raise TableFormatError(f"{source}: a sequence has two counter rows")
    if any((counters[c].to_numpy() < 0).any() for c in ("n_query_groups", "n_gate_evaluations")):
        raise TableFormatError(f"{source}: negative counter")
    unknown = sorted(set(factors["seq"]) - set(counters["seq"]))
    if unknown:
        raise TableFormatError(f"{source}: factors of sequences {unknown} without counters")
    numeric = ("meas_x", "meas_y", "meas_yaw", "ref_x", "ref_y", "ref_yaw", "error_m", "error_deg")
    if not all(np.isfinite(factors[c].to_numpy(dtype=np.float64)).all() for c in numeric):
        raise TableFormatError(f"{source}: non-finite measurement or reference pose")
    factors = as_dtypes(factors, {"passed": bool, "reference_positive": bool, "c_q": np.int64, "c_t": np.int64})
    return factors, counters
