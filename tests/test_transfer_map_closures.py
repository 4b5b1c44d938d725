"""MapClosures on the fixed transfer (Table VI, qcsa.transfer.map_closures): closures to anchor outcomes on a
hand-built pair of sessions whose every count is worked out below, the table's new rows, and the worker across
two synthetic sessions whose right database map is known."""

import numpy as np
import pandas as pd

from qcsa.admission.map_closures import odometry_matrices, split_local_maps
from qcsa.admission.proposals import read_proposals, write_proposals
from qcsa.config import AnchorConfig, GateConfig, LlrTestConfig, MapClosuresConfig
from qcsa.metrics.counts import FactorCounts, HardNegativeCounts
from qcsa.policies import label, table_policies
from qcsa.report.helipr_fixed import AGGREGATE, helipr_caption, helipr_rows, write_helipr
from qcsa.transfer import map_closures as tmc
from qcsa.transfer.anchors import transfer_anchors
from qcsa.transfer.evaluation import TRANSFER_POLICIES, PolicyOutcome, TransferOutcome
from tests.test_map_closures import apply, box_scene, matrix, needs_venv, write_sequence

ANCHORS = AnchorConfig(trajectory_spacing_m=1.0, query_spacing_m=10.0, database_spacing_m=5.0, positive_max_m=7.5,
                       hard_negative_min_m=20.0)  # fmt: skip
GATE = GateConfig(backend="small_gicp", fitness_min=0.7, rmse_max_m=0.15, voxel_m=0.3, max_correspondence_m=1.0,
                  max_iterations=30)  # fmt: skip
N_QUERY, N_DATABASE = 30, 40
# Reference poses (x, y, yaw): the query drives x = k at y = 0 heading 0; the database x = i - 5 at y = 3 (another
# lane), its sensor turned by 0.1 rad. Query place x is database keyframe x + 5.
QUERY_REF = np.column_stack([np.arange(N_QUERY, dtype=float), np.zeros(N_QUERY), np.zeros(N_QUERY)])
DATABASE_REF = np.column_stack([np.arange(N_DATABASE) - 5.0, np.full(N_DATABASE, 3.0), np.full(N_DATABASE, 0.1)])
# Each session's odometry is its reference in a frame of its own (a rigid change the placement must cancel).
QUERY_FRAME, DATABASE_FRAME = matrix(100.0, -40.0, 1.2), matrix(-7.0, 12.0, -2.3)


def poses(planar: np.ndarray, frame: np.ndarray | None = None) -> np.ndarray:
    """(N, 4, 4) poses of (N, 3) planar poses, in ``frame`` (world by default)."""
    frame = np.eye(4) if frame is None else frame
    return np.stack([frame @ matrix(x, y, yaw) for x, y, yaw in planar])


def hand_closures() -> tmc.CrossSessionClosures:
    """10 m maps: query maps 0-9, 10-19, 20-29 (anchors 4, 14, 24), database maps 0-9, ..., 30-39 (anchors 4, 14,
    24, 34). Closures (query map -> database map, inliers): 0 -> 3 (4, wrong pose), 1 -> 2 (12, right pose),
    1 -> 1 (8, right pose), 1 -> 3 (4, wrong pose), 2 -> 0 (9, wrong pose). A right pose is the reference pose of
    the database map's anchor in the query map's anchor frame; a wrong one is the identity (the two anchors
    taken for one place)."""
    query_start, query_stop, query_anchor = split_local_maps(np.column_stack([QUERY_REF[:, :2], np.zeros(N_QUERY)]), 10)
    database_start, database_stop, database_anchor = split_local_maps(
        np.column_stack([np.arange(N_DATABASE, dtype=float), np.zeros((N_DATABASE, 2))]), 10
    )
    assert query_anchor.tolist() == [4, 14, 24] and database_anchor.tolist() == [4, 14, 24, 34]
    query_world, database_world = poses(QUERY_REF), poses(DATABASE_REF)

    def right(j, i):
        return np.linalg.inv(query_world[query_anchor[j]]) @ database_world[database_anchor[i]]

    closures = [(0, 3, np.eye(4), 4), (1, 2, right(1, 2), 12), (1, 1, right(1, 1), 8), (1, 3, np.eye(4), 4),
                (2, 0, np.eye(4), 9)]  # fmt: skip
    return tmc.CrossSessionClosures(
        query_start=query_start, query_stop=query_stop, query_anchor=query_anchor, database_start=database_start,
        database_stop=database_stop, database_anchor=database_anchor,
        query_map=np.array([c[0] for c in closures]), reference_map=np.array([c[1] for c in closures]),
        pose=np.stack([c[2] for c in closures]), inliers=np.array([c[3] for c in closures]),
        integration_ms=1.0, closure_ms=2.0, query_seq="q", database_seq="d", local_map_length_m=10.0,
        density_map_resolution_m=0.2, inlier_threshold=5, map_closures_version="2.2.0",
    )  # fmt: skip


def hand_case(top_m=3):
    anchors = transfer_anchors(QUERY_REF[:, :2], DATABASE_REF[:, :2], ANCHORS)
    assert anchors.query_anchors.tolist() == [0, 10, 20] and anchors.database_anchors.tolist() == list(range(0, 40, 5))
    closures = hand_closures()
    placements = tmc.place_query_anchors(
        closures, poses(QUERY_REF, QUERY_FRAME), poses(DATABASE_REF, DATABASE_FRAME), anchors, top_m
    )
    return closures, anchors, placements


def gate_table(pairs, passing) -> pd.DataFrame:
    """Gate rows of ``pairs`` (q, t); those with ``passing`` True pass the gate."""
    return pd.DataFrame({"q": [q for q, _ in pairs], "t": [t for _, t in pairs],
                         "fitness": [0.9 if ok else 0.2 for ok in passing], "inlier_rmse": 0.05})  # fmt: skip


def test_a_closure_places_each_query_anchor_of_its_map_at_the_database_anchor_it_implies():
    # Query anchor 0 (map 0): only the wrong 4-inlier closure to map 3; the identity puts the query map's anchor
    # (x 4) on database anchor keyframe 34 (x 29, y 3), so anchor 0 (4 m behind it) lands at x ~25: database
    # anchor keyframe 30 (column 6), 25.2 m from x 0 (a hard negative).
    # Query anchor 10 (map 1): rank 1 the right 12-inlier closure to map 2, at x 10: database keyframe 15 (column
    # 3, 3 m away, positive); rank 2 the right closure to map 1 lands on the same anchor, so is not retrieved
    # again; rank 3 the wrong one to map 3 at x ~25, column 6 (15.3 m away: neither label).
    # Query anchor 20 (map 2): the wrong 9-inlier closure to map 0 puts it at x ~-5, column 0 (25.2 m, a hard
    # negative).
    _, anchors, placements = hand_case()
    assert placements.column.tolist() == [[6, -1, -1], [3, -1, 6], [0, -1, -1]]
    assert placements.candidate.tolist() == [[30, -1, -1], [15, -1, 30], [0, -1, -1]]
    assert placements.inliers.tolist() == [[4, 0, 0], [12, 0, 4], [9, 0, 0]]
    # The closure's yaw of the database anchor in the query anchor's frame: the database sensor's 0.1 rad for the
    # right closure; the wrong ones (identity) take the database anchor frame for the query's, so 0.
    np.testing.assert_allclose(placements.yaw[:, 0], [0.0, 0.1, 0.0], atol=1e-12)
    # Only the best M candidates of a map count: with M = 1 the third rank of anchor 10 is not retrieved.
    assert tmc.place_query_anchors(
        hand_closures(), poses(QUERY_REF, QUERY_FRAME), poses(DATABASE_REF, DATABASE_FRAME), anchors, 1
    ).column.tolist() == [[6], [3], [0]]


def test_map_closures_accepts_the_best_closure_above_the_threshold_and_counts_as_table_vi():
    closures, anchors, placements = hand_case()
    accepted = tmc.accepted_closures(placements, closures.inlier_threshold)
    assert accepted.tolist() == [[False] * 3, [True, False, False], [True, False, False]]
    outcome = tmc.anchor_outcome(placements, anchors, accepted)
    # Positive anchor pairs: each query anchor (x 0, 10, 20; y 0) with the database anchors at x - 5, x, x + 5 (y 3).
    assert outcome.counts == FactorCounts(n_factors=2, tp=1, fp=1, n_positive=9, n_query_groups=3,
                                          n_gate_evaluations=0)  # fmt: skip
    # Retrieved hard negatives: anchor 0's (not accepted, 4 inliers) and anchor 20's (accepted).
    assert outcome.hard_negatives == HardNegativeCounts(n_hard_negative=2, n_accepted=1)
    assert (outcome.counts.precision, outcome.counts.fa_per_1k, outcome.hard_negatives.rate) == (0.5, 1000 / 3, 0.5)


def test_map_closures_gicp_registers_the_accepted_pairs_and_keeps_those_that_pass():
    closures, anchors, placements = hand_case()
    requests = tmc.gate_requests(placements, anchors, closures.inlier_threshold, "q", N_QUERY)
    # t is offset by the query's keyframe count (the transfer gate's scan store).
    assert requests[["q", "t", "segment_id", "rank"]].to_numpy().tolist() == [[10, 45, 1, 1], [20, 30, 2, 1]]
    np.testing.assert_allclose(requests["yaw"], [0.1, 0.0], atol=1e-12)
    assert requests["score"].tolist() == [-12.0, -9.0]
    table = gate_table([(10, 45), (20, 30)], [True, False])
    outcomes = tmc.map_closures_outcomes(placements, anchors, closures.inlier_threshold, requests, table, GATE)
    assert list(outcomes) == list(tmc.MAP_CLOSURES_TRANSFER_POLICIES) == ["map_closures", "map_closures_gicp"]
    gicp = outcomes["map_closures_gicp"]
    assert gicp.counts == FactorCounts(n_factors=1, tp=1, fp=0, n_positive=9, n_query_groups=3, n_gate_evaluations=2)
    assert gicp.hard_negatives == HardNegativeCounts(n_hard_negative=2, n_accepted=0)
    assert outcomes["map_closures"].counts.tp == 1 and outcomes["map_closures"].counts.fp == 1


def test_the_worker_sees_the_database_maps_then_the_query_maps_after_the_gap():
    closures = hand_closures()
    assert tmc.SESSION_GAP == 3  # map_closures' no_of_local_maps_to_skip: ids below query - 3 are compared
    database = tmc.LocalMaps(
        start=closures.database_start, stop=closures.database_stop, anchor=closures.database_anchor,
        anchor_pose=poses(DATABASE_REF)[closures.database_anchor], points=np.ones((8, 3), np.float32),
        offsets=np.array([0, 2, 4, 6, 8]), integration_ms=np.ones(4),
    )  # fmt: skip
    query = tmc.LocalMaps(
        start=closures.query_start, stop=closures.query_stop, anchor=closures.query_anchor,
        anchor_pose=poses(QUERY_REF)[closures.query_anchor], points=np.zeros((3, 3), np.float32),
        offsets=np.array([0, 1, 2, 3]), integration_ms=np.ones(3),
    )  # fmt: skip
    joined = tmc.session_maps(database, query)
    assert len(joined) == 10 and np.diff(joined.offsets).tolist() == [2, 2, 2, 2, 0, 0, 0, 1, 1, 1]
    assert joined.points[8:].tolist() == [[0.0] * 3] * 3 and joined.anchor_pose.shape == (10, 4, 4)


def test_a_cross_session_file_round_trips(tmp_path):
    closures = hand_closures()
    closures.save(tmp_path / "c.npz")
    loaded = tmc.CrossSessionClosures.load(tmp_path / "c.npz")
    assert loaded.query_seq == "q" and loaded.inlier_threshold == 5 and loaded.closure_ms == 2.0
    np.testing.assert_array_equal(loaded.pose, closures.pose)
    np.testing.assert_array_equal(loaded.database_anchor, closures.database_anchor)


# --------------------------------------------------------------------------- Table VI's new rows


def outcome(tp, fp, positive, groups, gate, hn, hn_acc) -> PolicyOutcome:
    return PolicyOutcome(FactorCounts(tp + fp, tp, fp, positive, groups, gate), HardNegativeCounts(hn, hn_acc))


def family_outcomes(descriptor, query, scale):
    return TransferOutcome(descriptor, query, "d", {p: outcome(scale, 1, 10, 4, 0, 2, 1) for p in TRANSFER_POLICIES})


def test_table_vi_adds_the_map_closures_rows_after_the_families_and_keeps_their_rows(tmp_path):
    families = [family_outcomes(f, q, s) for f, s in (("a", 1), ("b", 2)) for q in ("q1", "q2")]
    mapclosures = [
        TransferOutcome("map_closures", "q1", "d", {"map_closures": outcome(3, 2, 10, 4, 0, 6, 2),
                                                    "map_closures_gicp": outcome(2, 0, 10, 4, 5, 6, 0)}),
        TransferOutcome("map_closures", "q2", "d", {"map_closures": outcome(1, 4, 12, 5, 0, 4, 3),
                                                    "map_closures_gicp": outcome(1, 1, 12, 5, 5, 4, 1)}),
    ]  # fmt: skip
    old_family, old_total = helipr_rows(families)
    family, total = helipr_rows(families + mapclosures)
    assert list(total["policy"]) == table_policies("helipr_fixed") == [*TRANSFER_POLICIES, "map_closures",
                                                                      "map_closures_gicp"]  # fmt: skip
    pd.testing.assert_frame_equal(total.iloc[:5], old_total)
    pd.testing.assert_frame_equal(family[family["descriptor"] != "map_closures"].reset_index(drop=True), old_family)
    rows = total.set_index("policy")
    # map_closures over both evaluations: TP 4, FP 6, 22 positive pairs, 9 query groups, HN 5 of 10.
    own = rows.loc["map_closures"]
    assert (own["label"], own["acc"], own["tp_fp"], own["descriptor"]) == ("MapClosures", 10, "4/6", AGGREGATE)
    assert own["P"] == 0.4 and own["R"] == 4 / 22 and own["FA_1k"] == 6000 / 9 and own["hn_acc"] == 0.5
    gicp = rows.loc["map_closures_gicp"]
    assert (gicp["label"], gicp["acc"], gicp["tp_fp"]) == (label("map_closures_gicp", "helipr_fixed"), 4, "3/1")
    assert gicp["gicp_q"] == 10 / 9 and gicp["hn_acc"] == 0.1 and gicp["FA_1k"] == 1000 / 9
    # One family row per evaluation and one over them for each MapClosures policy.
    assert len(family) == len(old_family) + 2 * 3
    tests = LlrTestConfig(accept_llr=6.0, reject_llr=-3.0, pair_quantile_gamma=0.99, generic_null_max_samples=10,
                          seed=0)  # fmt: skip
    kwargs = dict(dataset="x", pairs=[["q1", "d"]], n_descriptors=2, delta=0.3, horizon=[5, 11],
                  segment_steps="keyframes", tests=tests, gate=GATE)  # fmt: skip
    config = MapClosuresConfig(local_map_length_m=30.0, density_map_resolution_m=0.2, inlier_threshold=5)
    caption = helipr_caption(**kwargs, map_closures=config)
    assert caption.startswith(helipr_caption(**kwargs)) and "30\\,m of odometry" in caption
    write_helipr(old_family, old_total, tmp_path / "old.tex", tmp_path / "old.csv", helipr_caption(**kwargs))
    write_helipr(family, total, tmp_path / "new.tex", tmp_path / "new.csv", caption)
    old, new = ((tmp_path / f"{n}.tex").read_text().splitlines() for n in ("old", "new"))
    added = [line for line in new if line not in old]
    assert [line.split(" & ")[0] for line in added[1:]] == ["MapClosures", "MapClosures+G-ICP"]
    assert [line for line in new if line in old] == [line for line in old if not line.startswith("\\caption")]


# --------------------------------------------------------------------------- the worker across two sessions


@needs_venv
def test_the_query_session_closes_on_the_database_map_of_its_place(tmp_path):
    # Database session: places A, B, C, D of the box scene, one keyframe (one 10 m map) each. Query session: C
    # again 0.8 m off and turned by 25 deg, then a place of the scene no database map shows. The query's first map
    # must close on database map 2 (C) only, and its anchor land on database anchor 2.
    world = box_scene(seed=3)
    database_ref = np.array([[5, 5, 0.3], [30, 10, 1.0], [55, 5, -0.5], [80, 15, 2.0]])
    query_ref = np.array([[55.7, 5.4, -0.5 + np.deg2rad(25)], [100.0, 25.0, 0.0]])

    def session(folder, reference):
        scans = []
        for x, y, yaw in reference:
            local = apply(np.linalg.inv(matrix(x, y, yaw, 0.8)), world)
            scans.append(local[np.hypot(local[:, 0], local[:, 1]) < 30.0])
        folder.mkdir()
        return write_sequence(folder, reference, reference, scans)

    query, database = session(tmp_path / "q", query_ref), session(tmp_path / "d", database_ref)
    config = MapClosuresConfig(local_map_length_m=10.0, density_map_resolution_m=0.5, inlier_threshold=5)
    closures = tmc.cross_session_closures("q", "d", query, database, config)
    assert closures.database_anchor.tolist() == [0, 1, 2, 3] and closures.query_anchor.tolist() == [0, 1]
    passed = closures.inliers > config.inlier_threshold
    assert closures.query_map[passed].tolist() == [0] and closures.reference_map[passed].tolist() == [2], closures
    anchors = transfer_anchors(query_ref[:, :2], database_ref[:, :2], ANCHORS)
    assert anchors.query_anchors.tolist() == [0, 1] and anchors.database_anchors.tolist() == [0, 1, 2, 3]
    placements = tmc.place_query_anchors(
        closures, odometry_matrices(query[0]), odometry_matrices(database[0]), anchors, 4
    )
    assert placements.column[0, 0] == 2
    accepted = tmc.accepted_closures(placements, config.inlier_threshold)
    counts = tmc.anchor_outcome(placements, anchors, accepted).counts
    assert (counts.tp, counts.fp, counts.n_query_groups) == (1, 0, 2)
    # The closure's yaw of database C in the query's frame: -25 deg.
    assert abs(np.rad2deg(placements.yaw[0, 0]) + 25.0) < 2.0


def test_an_evaluation_without_closures_counts_its_query_anchors_and_accepts_nothing(tmp_path):
    # The default bridge at 0.2 m cells: MapClosures finds no cross-session candidate at all.
    closures = hand_closures()
    empty = tmc.CrossSessionClosures(**{**closures.__dict__, "query_map": np.zeros(0, np.int64),
                                        "reference_map": np.zeros(0, np.int64), "pose": np.zeros((0, 4, 4)),
                                        "inliers": np.zeros(0, np.int64)})  # fmt: skip
    anchors = transfer_anchors(QUERY_REF[:, :2], DATABASE_REF[:, :2], ANCHORS)
    placements = tmc.place_query_anchors(empty, poses(QUERY_REF), poses(DATABASE_REF), anchors, 4)
    requests = tmc.gate_requests(placements, anchors, 5, "q", N_QUERY)
    assert len(requests) == 0
    write_proposals(requests, tmp_path / "p.parquet")
    outcomes = tmc.map_closures_outcomes(placements, anchors, 5, read_proposals(tmp_path / "p.parquet"),
                                         gate_table([], []), GATE)  # fmt: skip
    for outcome in outcomes.values():
        assert outcome.counts == FactorCounts(0, 0, 0, 9, 3, 0) and outcome.hard_negatives.n_hard_negative == 0
