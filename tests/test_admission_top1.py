"""Top1+G-ICP on hand-made inputs: proposals, the cached gate job, factors, metrics and the tables."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from qcsa.admission.factors import FACTOR_COLUMNS, FactorSet, factor_rows, join_gate_results, pairs_among
from qcsa.admission.proposals import PROPOSAL_COLUMNS, read_proposals, validate_proposals, write_proposals
from qcsa.admission.storage import TableFormatError
from qcsa.admission.top1 import top1_proposals, top1_selection
from qcsa.config import PgoConfig
from qcsa.gate.cache import cache_key, gate_requests, run_gate, scans_digest
from qcsa.gate.table import GATE_COLUMNS, TRANSFORM_COLUMNS, read_gate_table
from qcsa.labels import ReferenceLabels
from qcsa.metrics.counts import FactorCounts, MeasurementCheck, factor_counts, measurement_check, query_groups
from qcsa.metrics.harm import HarmCounts
from qcsa.metrics.record import MetricsRecord, SequenceMetrics, read_metrics, write_metrics
from qcsa.metrics.trajectory import ate_xy_rmse
from qcsa.pgo.evaluation import optimise_sequence
from qcsa.pgo.trajectories import read_trajectories, trajectory_rows, write_trajectories
from qcsa.poses import reference_relative_poses, se2_integrate
from qcsa.report.icp_dependence import audit_row, icp_dependence_rows
from qcsa.report.lib_sparse import (
    EDGES,
    PRECISION,
    PolicyBlock,
    lib_sparse_latex,
    lib_sparse_rows,
    policy_block,
)
from qcsa.scores.storage import ScoreFile
from tests.metric_records import ate_values, record
from tests.test_gate import ListScans, gate_config, library_scene, scan_at

NAN = np.nan


def hand_score_file(exclusion: int = 2) -> ScoreFile:
    """Six keyframes; valid entries t <= q - 2. Query 2 has one candidate, queries 3-5 several."""
    scores = np.full((6, 6), NAN, dtype=np.float32)
    yaw = np.full((6, 6), NAN, dtype=np.float32)
    scores[2, 0] = 0.7
    scores[3, :2] = [0.4, 0.2]  # best: t = 1
    scores[4, :3] = [0.3, 0.3, 0.9]  # tie: the lower index, t = 0
    scores[5, :4] = [0.8, 0.6, 0.1, 0.5]  # best: t = 2
    yaw[2, 0], yaw[3, 1], yaw[4, 0], yaw[5, 2] = 0.5, -1.0, 3.0, NAN
    return ScoreFile.from_matrix("toy", "s1", "s1", exclusion, scores, yaw, m=2)


def test_top1_proposals_take_the_rank_one_candidate_of_every_query():
    score_file = hand_score_file()
    table = top1_proposals(score_file)
    assert list(table.columns) == list(PROPOSAL_COLUMNS)
    assert table[["q", "t"]].to_numpy().tolist() == [[2, 0], [3, 1], [4, 0], [5, 2]]
    np.testing.assert_allclose(table["score"], [0.7, 0.2, 0.3, 0.1], rtol=1e-6)
    np.testing.assert_allclose(table["yaw"], [0.5, -1.0, 3.0, NAN], rtol=1e-6)
    assert (table["rank"] == 1).all() and (table["segment_id"] == -1).all() and (table["role"] == "top1").all()
    assert (table["seq"] == "s1").all()
    assert query_groups(score_file) == 4  # keyframes 0 and 1 have no valid past


def test_top1_proposals_refuse_cross_sequence_files_and_excluded_candidates():
    good = hand_score_file()
    cross = ScoreFile("toy", "s1", "s2", -1, good.scores, good.yaw, good.topm_idx, good.topm_score, good.topm_yaw)
    with pytest.raises(ValueError, match="within-sequence"):
        top1_proposals(cross)
    topm_idx = good.topm_idx.copy()
    topm_idx[3, 0] = 2  # t = q - 1 violates the 2-frame exclusion
    bad = ScoreFile("toy", "s1", "s1", 2, good.scores, good.yaw, topm_idx, good.topm_score, good.topm_yaw)
    with pytest.raises(ValueError, match="exclusion"):
        top1_proposals(bad)


def test_proposal_table_round_trip_and_contract(tmp_path):
    table = top1_proposals(hand_score_file())
    path = tmp_path / "proposals" / "top1" / "toy.parquet"
    write_proposals(table, path)
    pd.testing.assert_frame_equal(read_proposals(path), table)
    with pytest.raises(TableFormatError, match="missing columns"):
        write_proposals(table.drop(columns="yaw"), path)
    with pytest.raises(TableFormatError, match="two different"):
        write_proposals(table.assign(t=table["q"]), path)
    with pytest.raises(TableFormatError, match="rank"):
        write_proposals(table.assign(rank=0), path)


def test_validate_proposals_fixes_loose_dtypes_and_rejects_non_integer_indices():
    table = validate_proposals(top1_proposals(hand_score_file()), "top1")
    loose = table.astype({"q": np.int32, "t": np.uint16, "rank": np.int8, "yaw": np.float32, "seq": object})
    fixed = validate_proposals(loose[list(reversed(PROPOSAL_COLUMNS))].assign(extra=1.0), "loose")
    pd.testing.assert_frame_equal(fixed, table.assign(yaw=table["yaw"].astype(np.float32).astype(np.float64)))
    pd.testing.assert_frame_equal(validate_proposals(table, "again"), table)
    with pytest.raises(TableFormatError, match="'segment_id' must be integer"):
        validate_proposals(table.assign(segment_id=-1.0), "floats")


def test_pairs_among_compares_whole_pairs():
    among = np.array([[5, 1], [7, 2]])
    assert pairs_among(np.array([[5, 1], [1, 5], [7, 1], [7, 2]]), among).tolist() == [True, False, False, True]
    assert pairs_among(np.zeros((0, 2), dtype=np.int64), among).shape == (0,)
    assert not pairs_among(np.array([[5, 1]]), np.zeros((0, 2), dtype=np.int64)).any()


def proposals(seq: str, pairs: list[list[int]], yaw: list[float], role: str = "top1") -> pd.DataFrame:
    pairs = np.asarray(pairs, dtype=np.int64)
    return pd.DataFrame(
        {
            "seq": seq, "q": pairs[:, 0], "t": pairs[:, 1], "rank": np.int64(1),
            "score": np.linspace(0.1, 0.2, len(pairs)), "yaw": np.asarray(yaw, dtype=np.float64),
            "segment_id": np.int64(-1), "role": role,
        }
    )  # fmt: skip


def test_gate_requests_are_the_union_of_all_policies_for_one_sequence():
    top1 = pd.concat([proposals("s1", [[5, 1], [3, 0]], [0.1, NAN]), proposals("s2", [[9, 2]], [0.0])])
    other = proposals("s1", [[3, 0], [6, 2]], [NAN, 0.4], role="first")
    pairs, yaw = gate_requests([top1, other], "s1")
    assert pairs.tolist() == [[3, 0], [5, 1], [6, 2]]
    np.testing.assert_array_equal(yaw, [NAN, 0.1, 0.4])
    with pytest.raises(ValueError, match="two different initial yaws"):
        gate_requests([top1, proposals("s1", [[5, 1]], [0.2])], "s1")


@pytest.fixture(scope="module")
def corridor():
    """Six scans 0.2 m apart along a shelf corridor and their reference poses."""
    world = library_scene()
    poses = np.array([[8.0 + 0.2 * k, 0.05 * k, 0.05 * k] for k in range(6)])
    return ListScans([scan_at(world, pose, k) for k, pose in enumerate(poses)]), poses


def test_gate_job_registers_each_pair_once_through_the_cache(corridor, tmp_path):
    scans, poses = corridor
    config = gate_config("small_gicp")
    cache = tmp_path / "gate_cache" / "toy" / "s1" / "key.parquet"
    first = run_gate(cache, scans, np.array([[2, 0], [4, 1]]), np.array([0.1, -0.15]), config, progress=False)
    assert (first.n_requested, first.n_registered, first.n_reused, first.cache_size) == (2, 2, 0, 2)
    assert list(first.table.columns) == list(GATE_COLUMNS)

    # A second policy adds (5, 3): only that pair is registered; the others come back unchanged.
    scans.loads[:] = 0
    second = run_gate(
        cache, scans, np.array([[5, 3], [2, 0], [4, 1]]), np.array([-0.1, 0.1, -0.15]), config, progress=False
    )
    assert (second.n_registered, second.n_reused, second.cache_size) == (1, 2, 3)
    assert scans.loads.tolist() == [0, 0, 0, 1, 0, 1]
    assert second.table[["q", "t"]].to_numpy().tolist() == [[2, 0], [4, 1], [5, 3]]
    pd.testing.assert_frame_equal(second.table.iloc[:2].reset_index(drop=True), first.table)

    # The declared output holds the requested pairs only; the cache keeps everything.
    only = run_gate(cache, scans, np.array([[4, 1]]), np.array([-0.15]), config, progress=False)
    assert (only.n_registered, len(only.table), only.cache_size) == (0, 1, 3)

    # A changed yaw (the descriptor changed) makes that cached pair stale: it is registered again.
    changed = run_gate(cache, scans, np.array([[4, 1]]), np.array([0.3]), config, progress=False)
    assert (changed.n_stale, changed.n_registered, changed.cache_size) == (1, 1, 3)
    assert read_gate_table(cache).set_index(["q", "t"]).loc[(4, 1), "init_yaw"] == pytest.approx(0.3)
    with pytest.raises(ValueError, match="unique"):
        run_gate(cache, scans, np.array([[4, 1], [4, 1]]), np.array([0.3, 0.3]), config, progress=False)


def test_cache_key_follows_settings_and_scan_bytes(tmp_path):
    folder = tmp_path / "scans"
    folder.mkdir()
    (folder / "ranges.npy").write_bytes(b"\x00\x01")
    (folder / ".snakemake_timestamp").write_bytes(b"")
    digest = scans_digest(folder)
    (folder / ".snakemake_timestamp").write_bytes(b"touched")
    assert scans_digest(folder) == digest  # hidden files do not count
    base = gate_config("small_gicp")
    key = cache_key(digest, base)
    assert key == cache_key(digest, gate_config("small_gicp")) and len(key) == 16
    assert key != cache_key(digest, gate_config("small_gicp", voxel_m=0.1))
    assert key != cache_key(digest, gate_config("small_gicp", max_correspondence_m=0.5))
    assert key != cache_key(digest, gate_config("open3d"))
    assert key == cache_key(digest, base.model_copy(update={"rmse_max_m": 0.2}))  # thresholds are not registration
    (folder / "ranges.npy").write_bytes(b"\x00\x02")
    assert cache_key(scans_digest(folder), base) != key


def gate_table(pairs, yaw, fitness, rmse, poses) -> pd.DataFrame:
    """A hand-made gate table whose transforms are the given planar poses of t in the frame of q."""
    table = pd.DataFrame({"q": [p[0] for p in pairs], "t": [p[1] for p in pairs], "init_yaw": yaw})
    table["fitness"], table["inlier_rmse"] = fitness, rmse
    transforms = np.tile(np.eye(4), (len(pairs), 1, 1))
    for i, (x, y, theta) in enumerate(poses):
        transforms[i, :2, :2] = [[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]]
        transforms[i, :2, 3] = [x, y]
    for i, name in enumerate(TRANSFORM_COLUMNS):
        table[name] = transforms.reshape(-1, 16)[:, i]
    table["runtime_ms"] = 1.0
    settings = {"backend": "small_gicp", "voxel_m": 0.25, "max_correspondence_m": 1.0, "max_iterations": 30}
    table = table.assign(**settings)
    return table[list(GATE_COLUMNS)]


@pytest.fixture()
def labels() -> ReferenceLabels:
    """10 keyframes in 5 clusters (two each); positive cluster pairs (3, 0) and (4, 1)."""
    return ReferenceLabels(
        cluster_id=np.repeat(np.arange(5), 2),
        loop_pairs=np.array([[6, 0], [8, 2]]),
        positive_cluster_pairs=np.array([[3, 0], [4, 1]]),
        segment_id=np.array([0, 0]),
        segment_direction=np.array([1], dtype=np.int8),
    )


def test_factors_from_gate_results_gate_on_and_off(labels):
    # Reference: keyframe k at (k, 0) heading 0, except 6 and 7 which sit back at (0, 0) and (1, 0).
    reference = np.column_stack([np.arange(10.0), np.zeros(10), np.zeros(10)])
    reference[6:8, 0] = [0.0, 1.0]
    top1 = proposals("s1", [[6, 0], [7, 1], [9, 4]], [0.0, 0.0, 0.2])
    gated_table = gate_table(
        [[6, 0], [7, 1], [9, 4]],
        yaw=[0.0, 0.0, 0.2],
        fitness=[0.9, 0.7, 0.95],
        rmse=[0.05, 0.15, 0.2],  # (9, 4) fails on RMSE; (7, 1) passes exactly at both thresholds
        poses=[[0.1, 0.0, 0.0], [0.0, 0.0, np.pi], [5.0, 0.0, 0.0]],
    )
    config = gate_config("small_gicp")
    gated = join_gate_results(top1, gated_table, config)
    assert gated["passed"].tolist() == [True, True, False]
    np.testing.assert_allclose(gated[["meas_x", "meas_y", "meas_yaw"]].to_numpy()[1], [0.0, 0.0, np.pi], atol=1e-12)

    inserted, evaluations = top1_selection(gated, gate=True)
    assert inserted[["q", "t"]].to_numpy().tolist() == [[6, 0], [7, 1]] and evaluations == 3
    everything, evaluations_off = top1_selection(gated, gate=False)
    assert len(everything) == 3 and evaluations_off == 3

    factors = factor_rows(everything, reference, labels)
    assert list(factors.columns) == list(FACTOR_COLUMNS)
    # Reference pose of t in q's frame: (0,0)->(0,0) is 0; (1,0)->(1,0) is 0; (9,0)->(4,0) is (-5, 0).
    np.testing.assert_allclose(factors[["ref_x", "ref_y", "ref_yaw"]], [[0, 0, 0], [0, 0, 0], [-5, 0, 0]], atol=1e-12)
    np.testing.assert_allclose(factors["error_m"], [0.1, 0.0, 10.0], atol=1e-12)
    np.testing.assert_allclose(factors["error_deg"], [0.0, 180.0, 0.0], atol=1e-9)
    assert factors[["c_q", "c_t"]].to_numpy().tolist() == [[3, 0], [3, 0], [4, 2]]
    assert factors["reference_positive"].tolist() == [True, True, False]

    with pytest.raises(ValueError, match="stale"):
        join_gate_results(top1.assign(yaw=[0.0, 0.1, 0.2]), gated_table, config)
    with pytest.raises(KeyError, match="never gated"):
        join_gate_results(proposals("s1", [[8, 2]], [0.0]), gated_table, config)
    with pytest.raises(ValueError, match="own proposals"):
        top1_selection(gated.assign(role="first"), gate=True)


def factor_frame(seq: str, pairs, positive, error_m, error_deg) -> pd.DataFrame:
    """Factor rows with the columns the metrics read (the rest zero)."""
    frame = pd.DataFrame(0.0, index=range(len(pairs)), columns=list(FACTOR_COLUMNS))
    frame["seq"], frame["role"] = seq, "top1"
    frame[["q", "t"]] = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    frame = frame.astype({"q": np.int64, "t": np.int64, "rank": np.int64, "segment_id": np.int64,
                          "c_q": np.int64, "c_t": np.int64})  # fmt: skip
    frame["passed"] = True
    frame["reference_positive"] = np.asarray(positive, dtype=bool)
    frame["error_m"], frame["error_deg"] = error_m, error_deg
    return frame


def test_factor_set_round_trip_keeps_counters(tmp_path, labels):
    factors = factor_frame("s1", [[6, 0]], [True], [0.05], [1.0])
    counters = pd.DataFrame({"seq": ["s1", "s2"], "n_query_groups": [8, 3], "n_gate_evaluations": [8, 2]})
    path = tmp_path / "factors" / "top1" / "toy.parquet"
    FactorSet(factors, counters).save(path)
    loaded = FactorSet.load(path)
    pd.testing.assert_frame_equal(loaded.factors, factors)
    assert loaded.sequences == ["s1", "s2"] and loaded.counter("s2") == (3, 2) and len(loaded.of("s2")) == 0
    with pytest.raises(TableFormatError, match="without counters"):
        FactorSet(factors, counters.iloc[1:]).save(path)


def hand_metrics(labels, tmp_path) -> tuple[dict, dict, MetricsRecord, MetricsRecord]:
    """JSON entries of s1 and pooled, the record and its re-read, for two sequences with hand-computed counts."""
    # s1: (6,0)->(3,0) TP, (7,1)->(3,0) the same TP, (9,3)->(4,1) TP with a 180 deg measurement,
    # (8,4)->(4,2) FP. s2: (8,4) and (9,5) both on the FP pair (4,2).
    s1_pairs, s1_positive = [[6, 0], [7, 1], [9, 3], [8, 4]], [True, True, True, False]
    s1 = factor_frame("s1", s1_pairs, s1_positive, [0.1, 0.49, 0.1, 9.0], [2.0, 12.0, 179.0, 0.0])
    s2 = factor_frame("s2", [[8, 4], [9, 5]], [False, False], [9.0, 9.0], [0.0, 0.0])
    entries = {}
    for seq, factors, (groups, evaluations), ate in (("s1", s1, (8, 8), 0.2), ("s2", s2, (2, 3), 0.4)):
        pairs = factors[["q", "t"]].to_numpy(dtype=np.int64)
        counts = factor_counts(labels, pairs, n_query_groups=groups, n_gate_evaluations=evaluations)
        check = measurement_check(factors["reference_positive"], factors["error_m"], factors["error_deg"], 0.5, 12.0)
        entries[seq] = SequenceMetrics(counts, check, ate_m=ate, max_error_m=ate)
    written = MetricsRecord("top1", "toy", entries)
    write_metrics(written, tmp_path / "m.json")
    document = json.loads((tmp_path / "m.json").read_text())
    assert (document["policy"], document["descriptor"]) == ("top1", "toy")
    return document["sequences"]["s1"], document["pooled"], written, read_metrics(tmp_path / "m.json")


def test_metrics_hand_computed(labels, tmp_path):
    s1, pooled, written, read = hand_metrics(labels, tmp_path)
    assert read == written  # the file holds the whole record
    assert (s1["n_factors"], s1["tp"], s1["fp"], s1["n_positive"]) == (4, 2, 1, 2)
    assert s1["precision"] == pytest.approx(2 / 3) and s1["recall"] == pytest.approx(1.0)
    assert s1["fa_per_1k"] == pytest.approx(1000 / 8) and s1["gicp_per_query"] == pytest.approx(1.0)
    # 0.49 m / 12.0 deg is within the loop tolerance; the 179 deg one is wrong.
    assert (s1["true_factors"], s1["wrong_measurements"]) == (3, 1)
    assert s1["ate_m"] == 0.2
    # Pooled: TP 2, FP 2 (the FP pair of s1 and s2 count once per sequence), positives 2 + 2,
    # 10 query groups, 11 gate evaluations.
    assert (pooled["tp"], pooled["fp"], pooled["n_positive"], pooled["n_factors"]) == (2, 2, 4, 6)
    assert pooled["precision"] == pytest.approx(0.5) and pooled["recall"] == pytest.approx(0.5)
    assert pooled["fa_per_1k"] == pytest.approx(200.0) and pooled["gicp_per_query"] == pytest.approx(1.1)
    assert pooled["wrong_measurement_share"] == pytest.approx(1 / 3)
    assert (pooled["ate_mean_m"], pooled["ate_max_m"]) == (pytest.approx(0.3), pytest.approx(0.4))


def test_undefined_rates_are_stored_as_null(tmp_path):
    empty = SequenceMetrics(FactorCounts(0, 0, 0, 3, 10, 0), MeasurementCheck(0, 0), ate_m=0.5, max_error_m=0.9)
    write_metrics(MetricsRecord("top1", "toy", {"s1": empty}), tmp_path / "m.json")
    document = json.loads((tmp_path / "m.json").read_text())
    assert document["pooled"]["precision"] is None and document["sequences"]["s1"]["wrong_measurement_share"] is None
    assert read_metrics(tmp_path / "m.json").sequences["s1"] == empty


def metrics_file(policy, descriptor, tp, fp, n_factors, n_positive, queries, ate_mean, ate_max, true_factors=0,
                 wrong=0) -> MetricsRecord:  # fmt: skip
    counts = FactorCounts(n_factors, tp, fp, n_positive, queries, queries)
    return record(policy, descriptor, counts, MeasurementCheck(true_factors, wrong), ate_values(ate_mean, ate_max))


def test_lib_sparse_aggregate_and_a_second_policy_block():
    metrics = [
        metrics_file("top1", "lidar_iris", 30, 10, 45, 100, 400, 0.2, 0.5, 40, 4),
        metrics_file("top1", "ring_pp", 20, 40, 70, 100, 600, 0.4, 1.1, 25, 0),
        metrics_file("other", "lidar_iris", 9, 1, 10, 100, 400, 0.3, 0.6),
        metrics_file("other", "ring_pp", 0, 0, 0, 100, 600, 0.5, 0.9),
    ]
    odometry = record("odometry", None, None, None, ate_values(0.58, 2.1))
    rows = lib_sparse_rows(metrics, odometry)
    aggregate = rows[(rows["descriptor"] == "Aggregate") & (rows["policy"] == "top1")].iloc[0]
    assert (aggregate["edges"], aggregate["tp"], aggregate["fp"]) == (115, 50, 50)
    assert aggregate["P"] == pytest.approx(0.5) and aggregate["R"] == pytest.approx(50 / 200)
    assert aggregate["FA_1k"] == pytest.approx(1000 * 50 / 1000) and aggregate["gicp_q"] == pytest.approx(1.0)
    assert aggregate["ate_mean"] == pytest.approx(0.3) and aggregate["ate_max"] == pytest.approx(1.1)
    assert aggregate["wrong_meas_share"] == pytest.approx(4 / 65)
    other = rows[(rows["descriptor"] == "ring_pp") & (rows["policy"] == "other")].iloc[0]
    assert np.isnan(other["P"])  # no admissions
    odometry_row = rows[rows["policy"] == "odometry"].iloc[0]
    assert odometry_row["descriptor"] == "Aggregate"
    assert (odometry_row["ate_mean"], odometry_row["ate_max"]) == (pytest.approx(0.58), 2.1)

    blocks = [PolicyBlock("other", "Other", (EDGES, PRECISION)), policy_block("top1")]
    tex = lib_sparse_latex(rows, blocks, ["lidar_iris", "ring_pp"], "caption", "tab:lib_sparse")
    assert r"\begin{tabular}{l|rr|rrrrrrr}" in tex
    assert r"\multicolumn{2}{c|}{Other} & \multicolumn{7}{c}{Top1+G-ICP} \\" in tex
    # records without harm counts show -- in the Harm. column
    assert "LiDAR Iris & 10 & 0.900 & 45 & 0.750 & 0.300 & 25.0 & 0.200/0.500 & 0.100 & --" in tex
    assert "RING++ & 0 & -- & 70 & 0.333 & 0.200 & 66.7 & 0.400/1.100 & 0.000 & --" in tex
    assert r"\textbf{Aggregate} & \textbf{10} & \textbf{0.900} & \textbf{115}" in tex
    assert "ATE$_{\\mu/\\max}$ = 0.580 / 2.100 m." in tex


def test_harm_counts_pool_over_sequences_and_descriptors_and_survive_json(tmp_path):
    counts = FactorCounts(10, 3, 2, 8, 100, 100)
    first = record("top1", "d1", counts, MeasurementCheck(6, 1), [0.2, 0.4], HarmCounts(10, 2, 7))
    second = record("top1", "d2", counts, MeasurementCheck(6, 0), [0.3], HarmCounts(10, 1, 9))
    write_metrics(first, tmp_path / "m.json")
    document = json.loads((tmp_path / "m.json").read_text())
    assert (document["sequences"]["s0"]["n_harmful"], document["sequences"]["s1"]["n_harmful"]) == (2, 0)
    assert read_metrics(tmp_path / "m.json") == first
    odometry = record("odometry", None, None, None, ate_values(0.58, 2.1))
    rows = lib_sparse_rows([first, second], odometry).set_index(["policy", "descriptor"])
    assert (rows.loc[("top1", "d1"), "harmful"], rows.loc[("top1", "Aggregate"), "harmful"]) == (2, 3)
    assert rows.loc[("top1", "Aggregate"), "correct_meas"] == 16
    assert rows.loc[("top1", "Aggregate"), "meas_precision"] == pytest.approx(16 / 20)
    tex = lib_sparse_latex(rows.reset_index(), [policy_block("top1")], ["d1", "d2"], "caption", "tab:lib_sparse")
    assert r"\textbf{Aggregate} & \textbf{20} & \textbf{0.600}" in tex and r"\textbf{3} \\" in tex


def test_icp_dependence_rows_sum_over_descriptors():
    metrics = {
        "top1_gate_off": [
            metrics_file("top1_gate_off", "d1", 40, 360, 420, 100, 400, 1.0, 2.0),
            metrics_file("top1_gate_off", "d2", 30, 570, 600, 100, 600, 1.0, 2.0),
        ],
        "top1": [
            metrics_file("top1", "d1", 30, 10, 45, 100, 400, 0.2, 0.5, 40, 4),
            metrics_file("top1", "d2", 20, 40, 70, 100, 600, 0.4, 1.1, 25, 1),
        ],
    }
    rows = icp_dependence_rows([audit_row("top1_gate_off"), audit_row("top1")], metrics)
    assert rows[["method", "gate"]].to_numpy().tolist() == [["Top1", "off"], ["Top1", "on"]]
    assert rows[["adm", "tp", "fp", "factors", "wrong_meas"]].to_numpy().tolist() == [
        [1000, 70, 930, 1020, 0],
        [100, 50, 50, 115, 5],
    ]
    np.testing.assert_allclose(rows["P"], [0.07, 0.5])


def test_factor_measurements_enter_the_graph_as_pose_of_t_in_q(tmp_path):
    # A 5 x 5 m square driven twice (40 keyframes); the odometry drifts in yaw. True loop factors from
    # the second lap to the first, measured exactly, pull the estimate back onto the reference.
    side = np.repeat(np.arange(4), 5)
    heading = np.concatenate([np.pi / 2 * side] * 2)
    steps = np.column_stack([np.full(39, 1.0), np.zeros(39), np.diff(heading)])
    reference = se2_integrate(np.zeros(3), steps)
    odometry = se2_integrate(np.zeros(3), steps + [0.0, 0.0, np.deg2rad(1.5)])
    pairs = np.array([[20 + k, k + 2] for k in range(0, 18, 3)])  # t two metres ahead of q's place
    factors = factor_frame("s1", pairs, [True] * len(pairs), 0.0, 0.0)
    factors[["meas_x", "meas_y", "meas_yaw"]] = reference_relative_poses(reference, pairs)
    config = PgoConfig(odometry_sigma=[0.05, 2.0], loop_sigma=[0.1, 5.0], max_evaluations=30)
    drifted = ate_xy_rmse(reference[:, :2], optimise_sequence(None, odometry, reference, config).poses[:, :2])
    corrected = ate_xy_rmse(reference[:, :2], optimise_sequence(factors, odometry, reference, config).poses[:, :2])
    assert corrected < 0.25 * drifted
    # The same factors with the inverse measurement (pose of q in t) make it worse, not better.
    inverse = factors.copy()
    inverse[["meas_x", "meas_y", "meas_yaw"]] = reference_relative_poses(reference, pairs[:, ::-1])
    wrong = ate_xy_rmse(reference[:, :2], optimise_sequence(inverse, odometry, reference, config).poses[:, :2])
    assert wrong > 2 * corrected

    both = pd.concat([trajectory_rows("s1", reference), trajectory_rows("s2", odometry)])
    write_trajectories(both, tmp_path / "p.parquet")
    stored = read_trajectories(tmp_path / "p.parquet")
    assert list(stored) == ["s1", "s2"]
    np.testing.assert_array_equal(stored["s2"], odometry)
