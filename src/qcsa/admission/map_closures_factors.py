"""MapClosures' closures as two loop-closure policies (issue 34): ``map_closures`` and ``map_closures_gicp``.

MapClosures uses no descriptor, so each of its policies has one result per sequence, not one per descriptor family.
Its files take the pseudo-family :data:`qcsa.policies.MAP_CLOSURES_FAMILY` (``map_closures``) in the descriptor
slot of every path: ``proposals/map_closures/map_closures.parquet``, ``gate/map_closures/<seq>.parquet``,
``factors/<policy>/map_closures.parquet``, ``pgo/``, ``metrics/``, ``diagnostics/ate_attribution/<policy>/
map_closures.csv`` and the robust back ends' ``descriptor`` column. The factor file is a
:class:`qcsa.admission.factors.FactorSet` like every policy's, so the same SE(2) PGO, metrics record (P, R, FA/1k
over motion-cluster pairs, Harm.), ATE attribution and robust back ends read it unchanged (their scripts run with
``descriptors = [map_closures]``).

* **Proposals** (:func:`closure_proposals`): one row per closure MapClosures reports (more inliers than
  ``map_closures.inlier_threshold``: ``passed`` of the closures file), ``q, t`` its two local maps' anchor
  keyframes (q the later), ``rank`` 1, 2, ... within the query map by inliers (most first, then the earlier
  reference map), ``score`` minus the inliers (lower is better, as a descriptor's), ``yaw`` MapClosures' measured
  yaw (the gate's initial rotation; as for every proposal the gate starts from zero translation),
  ``segment_id`` -1, ``role`` ``map_closure``.
* **map_closures** (:func:`map_closures_factor_set` without gate tables): every proposal is a factor with
  MapClosures' own measurement (``meas_*`` of the closures file); its inlier test is the admission, so
  ``passed`` is True and ``fitness``, ``inlier_rmse`` are NaN (no registration), no gate evaluation.
* **map_closures_gicp** (with gate tables): each proposal's anchor pair registered by the shared G-ICP gate
  (``gate/map_closures/<seq>.parquet``, written by the gate script with its cache under
  ``gate_cache/map_closures/<seq>/``), inserted when it passes the gate's fitness/RMSE test, with the gate's
  measurement; one gate evaluation per proposal.
* **Query groups**: the keyframes ``q >= retrieval.exclusion_frames`` (:func:`exclusion_query_groups`), the
  keyframes every descriptor family queries (a score file's top-M ranks the keyframes at least ``exclusion``
  earlier, :func:`qcsa.metrics.counts.query_groups`), so FA/1k and G-ICP/q count per the same keyframes as the
  other policies' rows although MapClosures queries once per local map.
"""

from __future__ import annotations

import logging

import numpy as np
import pandas as pd

from qcsa.admission.factors import FactorSet, factor_rows, join_gate_results
from qcsa.admission.map_closures import MapClosuresResult
from qcsa.admission.proposals import PROPOSAL_COLUMNS, validate_proposals
from qcsa.config import GateConfig
from qcsa.io.sequence import planar_poses
from qcsa.labels import ReferenceLabels

log = logging.getLogger(__name__)

#: The role of a MapClosures proposal.
ROLE = "map_closure"


def closure_proposals(result: MapClosuresResult) -> pd.DataFrame:
    """The proposal rows (PROPOSAL_COLUMNS) of one sequence's closures above the inlier threshold (module
    docstring), sorted by (q, t)."""
    passed = np.asarray(result.passed, dtype=bool)
    table = pd.DataFrame(
        {
            "seq": result.seq,
            "q": np.asarray(result.q, dtype=np.int64)[passed],
            "t": np.asarray(result.t, dtype=np.int64)[passed],
            "query_map": np.asarray(result.query_map, dtype=np.int64)[passed],
            "reference_map": np.asarray(result.reference_map, dtype=np.int64)[passed],
            "inliers": np.asarray(result.inliers, dtype=np.int64)[passed],
            "yaw": np.asarray(result.meas_yaw, dtype=np.float64)[passed],
        }
    )
    table = table.sort_values(["query_map", "inliers", "reference_map"], ascending=[True, False, True])
    table["rank"] = table.groupby("query_map").cumcount().astype(np.int64) + 1
    table["score"] = -table["inliers"].astype(np.float64)
    table["segment_id"] = np.int64(-1)
    table["role"] = ROLE
    table = table.sort_values(["q", "t"], ignore_index=True)
    return validate_proposals(table[list(PROPOSAL_COLUMNS)], f"MapClosures proposals of {result.seq}")


def proposals_of(results: list[MapClosuresResult]) -> pd.DataFrame:
    """The proposal table of every sequence's closures, in the order of ``results``."""
    parts = [closure_proposals(result) for result in results]
    return validate_proposals(pd.concat(parts, ignore_index=True), "MapClosures proposals")


def exclusion_query_groups(n_keyframes: int, exclusion: int) -> int:
    """Query groups of a sequence of ``n_keyframes`` for a policy without a score file: the keyframes
    ``q >= exclusion`` (module docstring)."""
    if n_keyframes < 0 or exclusion < 0:
        raise ValueError(f"n_keyframes {n_keyframes} and exclusion {exclusion} must be non-negative")
    return max(0, n_keyframes - exclusion)


def _own_measurement(proposals: pd.DataFrame, result: MapClosuresResult) -> pd.DataFrame:
    """``proposals`` with MapClosures' measurement and no registration (GATE_RESULT_COLUMNS: NaN fitness and RMSE,
    passed: MapClosures' inlier test)."""
    keys = ("q", "t", "meas_x", "meas_y", "meas_yaw")
    closures = pd.DataFrame({key: np.asarray(getattr(result, key)) for key in keys})
    joined = proposals.merge(closures, on=["q", "t"], how="left", validate="one_to_one")
    if joined[["meas_x", "meas_y", "meas_yaw"]].isna().any().any():
        raise ValueError(f"{result.seq}: a proposal is not among the sequence's closures")
    joined["fitness"] = np.nan
    joined["inlier_rmse"] = np.nan
    joined["passed"] = True
    return joined


def sequence_factors(
    result: MapClosuresResult,
    keyframes: pd.DataFrame,
    labels: ReferenceLabels,
    exclusion: int,
    gate_table: pd.DataFrame | None = None,
    gate_config: GateConfig | None = None,
) -> tuple[pd.DataFrame, dict]:
    """The factor rows (FACTOR_COLUMNS) and counters row of one sequence: MapClosures' own factors without a gate
    table, the gate-passing ones with the gate's measurement with it (``map_closures_gicp``)."""
    n_keyframes = len(keyframes)
    if len(result.map_stop) and int(result.map_stop[-1]) != n_keyframes:
        raise ValueError(f"{result.seq}: closures of {int(result.map_stop[-1])} keyframes, {n_keyframes} in the table")
    proposals = closure_proposals(result)
    if gate_table is None:
        inserted, evaluations = _own_measurement(proposals, result), 0
    else:
        if gate_config is None:
            raise ValueError("a gate table needs the gate settings")
        gated = join_gate_results(proposals, gate_table, gate_config)
        inserted, evaluations = gated[gated["passed"]], len(gated)
    rows = factor_rows(inserted.reset_index(drop=True), planar_poses(keyframes, "ref"), labels)
    counters = {"seq": result.seq, "n_query_groups": exclusion_query_groups(n_keyframes, exclusion),
                "n_gate_evaluations": evaluations}  # fmt: skip
    log.info(
        "%s: %d closures, %d gate evaluations, %d factors (%d reference-positive)",
        result.seq, len(proposals), evaluations, len(rows), int(rows["reference_positive"].sum()),
    )  # fmt: skip
    return rows, counters


def map_closures_factor_set(
    results: list[MapClosuresResult],
    keyframes: list[pd.DataFrame],
    labels: list[ReferenceLabels],
    exclusion: int,
    gate_tables: list[pd.DataFrame] | None = None,
    gate_config: GateConfig | None = None,
) -> FactorSet:
    """The factor set of ``map_closures`` (``gate_tables`` None) or ``map_closures_gicp`` over every sequence;
    the lists are in one sequence order."""
    tables = gate_tables if gate_tables is not None else [None] * len(results)
    parts = zip(results, keyframes, labels, tables, strict=True)
    return FactorSet.concat(
        [sequence_factors(r, kf, lab, exclusion, gate, gate_config) for r, kf, lab, gate in parts]
    )
