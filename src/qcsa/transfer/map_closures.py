"""MapClosures on the fixed-transfer evaluation (Table VI rows ``map_closures`` and ``map_closures_gicp``, issue 34).

Table VI evaluates a query sequence against a database sequence (``transfer.pairs``) on anchors
(:mod:`qcsa.transfer.anchors`: query anchors every 10 m, database anchors every 5 m, a pair positive below 7.5 m,
a hard negative above 20 m). MapClosures (:mod:`qcsa.admission.map_closures`) uses no descriptor, so it has one
run per evaluation, not one per family, and its counts enter the table as one more "family"
(:data:`qcsa.policies.MAP_CLOSURES_FAMILY` in the descriptor slot of its files).

**Two sessions in one engine** (:func:`cross_session_closures`). Both sequences are cut into local maps along
their own odometry exactly as the library rules cut one (``map_closures:`` of the config,
:func:`qcsa.admission.map_closures.integrate_local_maps`). The worker is given the database maps first (map ids
0 .. D-1), then :data:`SESSION_GAP` empty maps (never added, so their ids never close), then the query maps (ids
D + 3 + j). MapClosures 2.2.0 has no multi-session call: ``get_closures(id, map)`` adds the map to its HBST tree
and validates it against every id below id - 3 (``no_of_local_maps_to_skip``), so the gap makes every database
map a candidate of every query map, as a robot would see it driving the query session after the database
session in one run. The query maps join the tree as they are queried (as in the library rules); of their
closures only those to a database map are kept (the closures of a session with itself are dropped).

**Closures to anchor outcomes** (:func:`place_query_anchors`). A closure says where its query map lies in a
database map: ``pose`` maps reference-map points into the query map's frame. Every query anchor keyframe k of
the query map is placed through it into the database sequence: its odometry pose in the query map's anchor
frame, ``inv(pose)`` into the reference map's anchor frame, the database odometry pose of that anchor into the
database odometry frame. The database anchor nearest to that position (planar odometry distance, ties to the
lower index) is the anchor pair the closure proposes for k, and it is labelled by the evaluation's anchor labels
as every Table VI pair is. So every query anchor of a query map gets one candidate per closure candidate of its
map, and MapClosures is judged on where it puts each query place, not only on which database map it names (a
correct map with a wrong pose lands on a wrong anchor). The per-anchor reading keeps Table VI's unit, the query
anchor. A map-level reading (one pair per query map, its anchor keyframe to the database map's) was not taken: it
would count about a third of the query groups the same road has anchors (30 m maps, 10 m query anchors), and a
right closure between two maps that overlap by half would join anchors about 15 m apart, a false admission by
the 7.5 m positive radius.

**Retrieval and policies** (Table VI's definitions, :mod:`qcsa.transfer.evaluation`, unchanged):

* retrieved: the top-M (``retrieval.top_m``) closure candidates of the query anchor's map, by inliers (most
  first, ties to the lower database map), a candidate placing the anchor on the same database anchor as a
  better one dropped; a query map without a candidate retrieves nothing;
* ``map_closures``: the rank-1 candidate when it has more inliers than ``map_closures.inlier_threshold`` (the
  package's test, as in the library rules): its best closure above the threshold; no gate;
* ``map_closures_gicp``: each of those pairs (query keyframe k, database anchor t*) registered by the shared
  G-ICP gate (:mod:`qcsa.transfer.gate`, ``t`` offset by the query's keyframe count) from the closure's yaw of
  t* in k's frame (and zero translation, as every gate request), accepted when it passes; one gate evaluation
  per pair.

Counts (:class:`qcsa.transfer.evaluation.PolicyOutcome`): TP / FP the accepted reference-positive / other anchor
pairs, P = TP / Acc., R = TP / the evaluation's reference-positive anchor pairs, FA/1k = 1000 FP / query groups
(every query anchor: one group per anchor and evaluation), HN-acc = accepted / retrieved hard negatives, G-ICP/q
= gate evaluations / query groups.

File ``transfer/map_closures/<query>__<database>.npz`` (:class:`CrossSessionClosures`): both sessions' maps
(``query_start, query_stop, query_anchor``, ``database_*``; keyframes), the cross-session closure candidates
``query_map``, ``reference_map`` (map indices within their sessions), ``pose`` (C, 4, 4), ``inliers``; wall-clock
``integration_ms`` and ``closure_ms`` summed over both sessions' maps; scalars ``query_seq``, ``database_seq``,
``local_map_length_m``, ``density_map_resolution_m``, ``inlier_threshold``, ``map_closures_version``.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import pandas as pd

from qcsa.admission.map_closures import LocalMaps, integrate_local_maps, odometry_matrices, run_map_closures
from qcsa.admission.proposals import PROPOSAL_COLUMNS, validate_proposals
from qcsa.config import GateConfig, MapClosuresConfig
from qcsa.gate.table import lookup, passes_gate
from qcsa.io.atomic import atomic_write
from qcsa.io.errors import QcsaFormatError
from qcsa.io.files import read_npz
from qcsa.io.scans import ScanStore
from qcsa.linalg import rigid_inverses, stacked_matmul
from qcsa.metrics.counts import FactorCounts, hard_negative_counts
from qcsa.policies import MAP_CLOSURES_RULE, policy, table_policies
from qcsa.poses import transform_to_se2
from qcsa.transfer.anchors import TransferAnchors
from qcsa.transfer.evaluation import PolicyOutcome

#: Table VI's MapClosures rows (the catalogue's helipr_fixed policies written by the MapClosures rule), in order:
#: its own inlier test, then the shared G-ICP gate.
MAP_CLOSURES_TRANSFER_POLICIES = tuple(
    name for name in table_policies("helipr_fixed") if policy(name).factors_rule == MAP_CLOSURES_RULE
)
#: Empty maps between the database and the query session: MapClosures compares map id m with ids below m - 3.
SESSION_GAP = 3
#: The role of a MapClosures transfer gate request.
ROLE = "map_closure"


class CrossSessionFormatError(QcsaFormatError):
    """A cross-session closures file does not follow its format; the message names the file."""


@dataclass(frozen=True, eq=False)
class CrossSessionClosures:
    """MapClosures' closures from the query session's local maps to the database session's (module docstring)."""

    query_start: np.ndarray
    query_stop: np.ndarray
    query_anchor: np.ndarray
    database_start: np.ndarray
    database_stop: np.ndarray
    database_anchor: np.ndarray
    query_map: np.ndarray
    reference_map: np.ndarray
    pose: np.ndarray
    inliers: np.ndarray
    integration_ms: float
    closure_ms: float
    query_seq: str
    database_seq: str
    local_map_length_m: float
    density_map_resolution_m: float
    inlier_threshold: int
    map_closures_version: str

    def save(self, path: str | Path) -> None:
        """Write the file atomically."""
        with atomic_write(path) as handle:
            np.savez_compressed(handle, **{f.name: np.asarray(getattr(self, f.name)) for f in fields(self)})

    @classmethod
    def load(cls, path: str | Path) -> "CrossSessionClosures":
        """Read a file; errors name it."""
        names = [f.name for f in fields(cls)]
        arrays = read_npz(path, "MapClosures cross-session closures file", names, CrossSessionFormatError)
        n = len(arrays["query_map"])
        if any(arrays[k].shape != (n,) for k in ("reference_map", "inliers")) or arrays["pose"].shape != (n, 4, 4):
            raise CrossSessionFormatError(f"{path}: closure arrays do not match {n} closures")
        kinds = {"integration_ms": float, "closure_ms": float, "local_map_length_m": float,
                 "density_map_resolution_m": float, "inlier_threshold": int, "query_seq": str, "database_seq": str,
                 "map_closures_version": str}  # fmt: skip
        return cls(**{k: (kinds[k](arrays[k]) if k in kinds else arrays[k]) for k in names})


def session_maps(database: LocalMaps, query: LocalMaps, gap: int = SESSION_GAP) -> LocalMaps:
    """The maps the worker is given: the database session's, ``gap`` empty maps, the query session's (their
    ``start``/``stop``/``anchor`` are -1 in the gap; only points, offsets and anchor poses reach the worker)."""
    none = np.full(gap, -1, dtype=np.int64)
    points = np.concatenate([database.points, query.points]).astype(np.float32)
    sizes = np.concatenate([np.diff(database.offsets), np.zeros(gap, np.int64), np.diff(query.offsets)])
    return LocalMaps(
        start=np.concatenate([database.start, none, query.start]),
        stop=np.concatenate([database.stop, none, query.stop]),
        anchor=np.concatenate([database.anchor, none, query.anchor]),
        anchor_pose=np.concatenate([database.anchor_pose, np.tile(np.eye(4), (gap, 1, 1)), query.anchor_pose]),
        points=points,
        offsets=np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64),
        integration_ms=np.concatenate([database.integration_ms, np.zeros(gap), query.integration_ms]),
    )


def cross_session_closures(
    query_seq: str,
    database_seq: str,
    query: tuple[pd.DataFrame, ScanStore],
    database: tuple[pd.DataFrame, ScanStore],
    config: MapClosuresConfig,
    python: str | Path | None = None,
) -> CrossSessionClosures:
    """Local maps of both sequences (``(keyframes, scans)`` each), one MapClosures run with the database maps
    first, and its closures from a query map to a database map."""
    length, resolution = config.local_map_length_m, config.density_map_resolution_m
    query_maps, database_maps = (integrate_local_maps(kf, scans, length, resolution) for kf, scans in (query, database))
    raw = run_map_closures(session_maps(database_maps, query_maps), resolution, python)
    n_database, first_query = len(database_maps), len(database_maps) + SESSION_GAP
    keep = (raw["reference_map"] < n_database) & (raw["query_map"] >= first_query)
    return CrossSessionClosures(
        query_start=query_maps.start, query_stop=query_maps.stop, query_anchor=query_maps.anchor,
        database_start=database_maps.start, database_stop=database_maps.stop, database_anchor=database_maps.anchor,
        query_map=raw["query_map"][keep].astype(np.int64) - first_query,
        reference_map=raw["reference_map"][keep].astype(np.int64),
        pose=raw["pose"][keep].astype(np.float64).reshape(-1, 4, 4),
        inliers=raw["inliers"][keep].astype(np.int64),
        integration_ms=float(query_maps.integration_ms.sum() + database_maps.integration_ms.sum()),
        closure_ms=float(np.sum(raw["map_ms"])),
        query_seq=query_seq, database_seq=database_seq, local_map_length_m=float(length),
        density_map_resolution_m=float(resolution), inlier_threshold=int(config.inlier_threshold),
        map_closures_version=str(raw["map_closures_version"]),
    )  # fmt: skip


# --------------------------------------------------------------------------- closures -> anchor pairs


@dataclass(frozen=True, eq=False)
class AnchorPlacements:
    """MapClosures' top-M candidates of every query anchor (module docstring), all (Qa, M).

    ``column`` the database anchor (column of the anchor labels; -1 = none), ``candidate`` its keyframe (-1),
    ``inliers`` the closure's RANSAC inliers (0 = none), ``yaw`` the closure's yaw of the database anchor's frame
    in the query anchor's frame, radians (NaN = none).
    """

    column: np.ndarray
    candidate: np.ndarray
    inliers: np.ndarray
    yaw: np.ndarray

    @property
    def retrieved(self) -> np.ndarray:
        return self.column >= 0


def place_query_anchors(
    closures: CrossSessionClosures,
    query_odometry: np.ndarray,
    database_odometry: np.ndarray,
    anchors: TransferAnchors,
    top_m: int,
) -> AnchorPlacements:
    """Each query anchor placed in the database sequence by each of its map's top-M closure candidates.

    ``query_odometry`` (Nq, 4, 4) and ``database_odometry`` (Nd, 4, 4) odometry poses (world <- keyframe) of the
    two sequences' keyframes (:func:`qcsa.admission.map_closures.odometry_matrices`); metres, radians.
    """
    if top_m < 1:
        raise ValueError(f"top_m must be at least 1, got {top_m}")
    query_odometry, database_odometry = (np.asarray(p, dtype=np.float64) for p in (query_odometry, database_odometry))
    keyframes = anchors.query_anchors
    if keyframes.max(initial=-1) >= closures.query_stop[-1] or len(query_odometry) != closures.query_stop[-1]:
        raise ValueError(f"query anchors or odometry do not match the {closures.query_seq} maps")
    if len(database_odometry) != closures.database_stop[-1]:
        raise ValueError(f"database odometry does not match the {closures.database_seq} maps")
    n_anchors = len(keyframes)
    column = np.full((n_anchors, top_m), -1, dtype=np.int64)
    inliers = np.zeros((n_anchors, top_m), dtype=np.int64)
    yaw = np.full((n_anchors, top_m), np.nan)
    # The candidates of each query map, most inliers first, then the lower database map.
    order = np.lexsort((closures.reference_map, -closures.inliers, closures.query_map))
    sorted_maps, position = closures.query_map[order], np.arange(len(order))
    group_first = np.maximum.accumulate(np.where(np.r_[True, sorted_maps[1:] != sorted_maps[:-1]], position, 0))
    rank = np.empty(len(order), dtype=np.int64)
    rank[order] = position - group_first
    map_of = np.searchsorted(closures.query_start, keyframes, side="right") - 1
    database_xy = database_odometry[anchors.database_anchors][:, :2, 3]
    for c in np.flatnonzero(rank < top_m):
        rows = np.flatnonzero(map_of == closures.query_map[c])
        query_anchor_pose = query_odometry[closures.query_anchor[closures.query_map[c]]]
        in_query_map = stacked_matmul(rigid_inverses(query_anchor_pose)[None], query_odometry[keyframes[rows]])
        reference = database_odometry[closures.database_anchor[closures.reference_map[c]]]
        to_database = stacked_matmul(reference, rigid_inverses(closures.pose[c]))
        placed = stacked_matmul(np.broadcast_to(to_database, in_query_map.shape), in_query_map)
        distance = np.hypot(*(placed[:, None, :2, 3] - database_xy[None]).transpose(2, 0, 1))
        nearest = np.argmin(distance, axis=1)
        relative = stacked_matmul(rigid_inverses(placed), database_odometry[anchors.database_anchors[nearest]])
        column[rows, rank[c]] = nearest
        inliers[rows, rank[c]] = closures.inliers[c]
        yaw[rows, rank[c]] = transform_to_se2(relative)[:, 2]
    # A candidate on the same database anchor as a better one of the same query anchor is not retrieved again.
    for r in range(1, top_m):
        repeated = (column[:, r : r + 1] == column[:, :r]).any(axis=1) & (column[:, r] >= 0)
        column[repeated, r], inliers[repeated, r], yaw[repeated, r] = -1, 0, np.nan
    safe = np.maximum(column, 0)
    candidate = np.where(column >= 0, anchors.database_anchors[safe], -1)
    return AnchorPlacements(column, candidate, inliers, yaw)


def accepted_closures(placements: AnchorPlacements, inlier_threshold: int) -> np.ndarray:
    """(Qa, M) mask of ``map_closures``: the rank-1 candidate with more than ``inlier_threshold`` inliers."""
    accepted = np.zeros_like(placements.retrieved)
    accepted[:, 0] = placements.retrieved[:, 0] & (placements.inliers[:, 0] > inlier_threshold)
    return accepted


def gate_requests(
    placements: AnchorPlacements, anchors: TransferAnchors, inlier_threshold: int, query_seq: str, n_query: int
) -> pd.DataFrame:
    """The ``map_closures`` pairs as transfer gate requests (proposal columns): ``q`` the query anchor keyframe,
    ``t`` = ``n_query`` + the database anchor keyframe, ``yaw`` the closure's, ``segment_id`` the query anchor's
    row, ``rank`` 1, ``score`` minus the inliers, sorted by (q, t)."""
    rows = np.flatnonzero(accepted_closures(placements, inlier_threshold)[:, 0])
    table = pd.DataFrame(
        {
            "seq": query_seq,
            "q": anchors.query_anchors[rows].astype(np.int64),
            "t": (n_query + placements.candidate[rows, 0]).astype(np.int64),
            "rank": np.ones(len(rows), dtype=np.int64),
            "score": -placements.inliers[rows, 0].astype(np.float64),
            "yaw": placements.yaw[rows, 0],
            "segment_id": rows.astype(np.int64),
            "role": ROLE,
        }
    )
    return validate_proposals(table[list(PROPOSAL_COLUMNS)].sort_values(["q", "t"], ignore_index=True), query_seq)


def gated_closures(
    placements: AnchorPlacements, requests: pd.DataFrame, gate_table: pd.DataFrame, gate_config: GateConfig
) -> tuple[np.ndarray, int]:
    """(Qa, M) mask of ``map_closures_gicp`` and its gate evaluations: each request that passes the gate
    (``gate_table`` must hold every request)."""
    gated = lookup(gate_table, requests[["q", "t"]].to_numpy(dtype=np.int64))
    passed = passes_gate(gated["fitness"].to_numpy(), gated["inlier_rmse"].to_numpy(), gate_config)
    accepted = np.zeros_like(placements.retrieved)
    accepted[requests["segment_id"].to_numpy()[passed], 0] = True
    return accepted, len(requests)


def anchor_outcome(
    placements: AnchorPlacements, anchors: TransferAnchors, accepted: np.ndarray, n_gate_evaluations: int = 0
) -> PolicyOutcome:
    """Table VI's counts of a (Qa, M) mask of accepted MapClosures candidates (module docstring)."""
    retrieved = placements.retrieved
    accepted = np.asarray(accepted, dtype=bool) & retrieved
    safe = np.maximum(placements.column, 0)
    positive = retrieved & np.take_along_axis(anchors.positive, safe, axis=1)
    hard_negative = retrieved & np.take_along_axis(anchors.hard_negative, safe, axis=1)
    counts = FactorCounts(
        n_factors=int(accepted.sum()),
        tp=int((accepted & positive).sum()),
        fp=int((accepted & ~positive).sum()),
        n_positive=int(anchors.positive.sum()),
        n_query_groups=len(anchors.query_anchors),
        n_gate_evaluations=int(n_gate_evaluations),
    )
    return PolicyOutcome(counts, hard_negative_counts(hard_negative[retrieved], accepted[retrieved]))


def evaluation_placements(
    closures: CrossSessionClosures,
    query_keyframes: pd.DataFrame,
    database_keyframes: pd.DataFrame,
    anchors: TransferAnchors,
    top_m: int,
) -> AnchorPlacements:
    """:func:`place_query_anchors` from the two sequences' keyframe tables (their ``odo_*`` poses)."""
    odometry = [odometry_matrices(kf) for kf in (query_keyframes, database_keyframes)]
    return place_query_anchors(closures, *odometry, anchors, top_m)


def map_closures_outcomes(
    placements: AnchorPlacements,
    anchors: TransferAnchors,
    inlier_threshold: int,
    requests: pd.DataFrame,
    gate_table: pd.DataFrame,
    gate_config: GateConfig,
) -> dict[str, PolicyOutcome]:
    """Both MapClosures rows on one evaluation, in :data:`MAP_CLOSURES_TRANSFER_POLICIES` order."""
    masks = {False: (accepted_closures(placements, inlier_threshold), 0),
             True: gated_closures(placements, requests, gate_table, gate_config)}  # fmt: skip
    return {name: anchor_outcome(placements, anchors, *masks[policy(name).gate_on])
            for name in MAP_CLOSURES_TRANSFER_POLICIES}  # fmt: skip
