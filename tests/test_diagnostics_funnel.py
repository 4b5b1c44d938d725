"""The admission funnel: stage counts on hand-built tables and the checks against factor files."""

import numpy as np
import pandas as pd
import pytest

from qcsa.admission.factors import FACTOR_COLUMNS, FactorSet, SequenceInputs
from qcsa.admission.qcsa import SegmentSettings, qcsa_factors, triggered_representatives
from qcsa.admission.same_budget import seqslam_factors
from qcsa.admission.seqslam import seqslam_matches, seqslam_proposals
from qcsa.admission.top1 import top1_factors, top1_proposals
from qcsa.calibration import FoldCalibration, LlrMap
from qcsa.config import GateConfig, SeqSlamConfig
from qcsa.diagnostics.funnel import (
    KIND_COLUMNS,
    POOLED,
    FunnelMismatchError,
    FunnelSettings,
    MapClosuresSequence,
    check_against_factors,
    check_budget,
    descriptor_funnels,
    funnel_row,
    funnel_table,
    map_closures_funnel_rows,
    qcsa_sequence_funnel,
    single_pair_sequence_funnel,
)
from qcsa.gate.table import GATE_COLUMNS, TRANSFORM_COLUMNS
from qcsa.labels import ReferenceLabels
from qcsa.scores.storage import ScoreFile

N = 300
TOLERANCES = dict(loop_max_distance_m=0.5, loop_max_rotation_deg=12.0, near_miss_m=2.0)


def _labels() -> ReferenceLabels:
    """One cluster per keyframe; the cluster pairs (10, 1) and (200, 2) are reference loops."""
    pairs = np.array([[10, 1], [200, 2]])
    return ReferenceLabels(np.arange(N), pairs, pairs, np.array([0, 1]), np.zeros(2, dtype=np.int8))


def _kinds():
    kinds = np.full(N, "hard_negative", dtype=object)
    kinds[[10, 200]] = "positive"
    kinds[5] = "ambiguous"
    kinds[:3] = "no_path"
    return kinds, np.arange(N) >= 1  # keyframe 0 has no retrieval candidate


def _factors(seq, pairs, *, ref_xy_yaw, positive):
    """Factor rows of (q, t) pairs with the given reference relative poses; measurements equal the reference."""
    pairs = np.asarray(pairs).reshape(-1, 2)
    ref = np.asarray(ref_xy_yaw, dtype=np.float64).reshape(-1, 3)
    table = pd.DataFrame({column: np.zeros(len(pairs)) for column in FACTOR_COLUMNS})
    table["seq"], table["q"], table["t"], table["role"] = seq, pairs[:, 0], pairs[:, 1], "first"
    table[["ref_x", "ref_y", "ref_yaw"]] = ref
    table[["meas_x", "meas_y", "meas_yaw"]] = ref
    table["passed"], table["reference_positive"] = True, positive
    return table[list(FACTOR_COLUMNS)]


def _qcsa_funnel():
    """Six triggered representatives at anchors 3, 3, 3, 5, 5, 200 and a 120-frame suppression."""
    reps = pd.DataFrame(
        {
            "q": [3, 4, 5, 5, 6, 200],
            "t": [1, 1, 2, 2, 1, 2],
            "segment_id": [3, 3, 3, 5, 5, 200],
            "passed": [True, True, False, True, True, True],
        }
    )
    clusters = np.array([[1, 10], [1, 10], [2, 11], [2, 11], [10, 1], [1, 10]])
    kinds, has_candidate = _kinds()
    return qcsa_sequence_funnel("s1", kinds, has_candidate, reps, clusters, suppression_frames=120)


def test_qcsa_funnel_hand_computed_suppression():
    funnel = _qcsa_funnel()
    # (3,1) inserted; (4,1) same cluster pair at the same anchor: suppressed; (5,2) fails the gate;
    # (5,2) at anchor 5 passes: inserted; (6,1) on the reversed pair (10, 1) = (1, 10): suppressed;
    # (200,2) on (1, 10) again but 197 > 120 frames after anchor 3: evaluated and inserted.
    assert funnel.triggered.nonzero()[0].tolist() == [3, 5, 200]
    assert (funnel.n_representatives, funnel.n_suppressed, len(funnel.evaluated)) == (6, 2, 4)
    assert funnel.evaluated.tolist() == [[3, 1], [5, 2], [5, 2], [200, 2]]
    assert funnel.passed.tolist() == [True, False, True, True]
    assert funnel.inserted.tolist() == [[3, 1], [5, 2], [200, 2]]


def test_funnel_row_counts_stages_kinds_and_false_factor_kinds():
    funnel = _qcsa_funnel()
    factors = _factors(
        "s1",
        funnel.inserted,
        # (3,1): 0.3 m apart, heading 180 deg: reverse revisit; (5,2): 1.5 m: near miss; (200,2): true.
        ref_xy_yaw=[[0.3, 0.0, np.pi], [1.5, 0.0, 0.0], [0.1, 0.0, 0.0]],
        positive=[False, False, True],
    )
    row = funnel_row("qcsa", "d", [funnel], factors, **TOLERANCES)
    assert row["queries"] == N - 1 and row["queries_no_path"] == 2 and row["queries_positive"] == 2
    # Triggered anchors 3 (clear hard negative), 5 (ambiguous), 200 (positive).
    assert (row["triggered"], row["triggered_hard_negative"], row["triggered_ambiguous"]) == (3, 1, 1)
    assert row["triggered_positive"] == 1
    assert (row["representatives"], row["suppressed"], row["gate_evaluations"], row["passed"]) == (6, 2, 4, 3)
    assert (row["factors"], row["tp"], row["fp"]) == (3, 1, 2)
    assert (row["fp_reverse_revisit"], row["fp_near_miss"], row["fp_wrong"]) == (1, 1, 0)


def _top1(seq="s1"):
    gated = pd.DataFrame({"q": [10, 50, 200], "t": [1, 20, 2], "passed": [True, False, True]})
    kinds, has_candidate = _kinds()
    return single_pair_sequence_funnel(seq, kinds, has_candidate, gated)


def _factor_set(factors, n_query_groups, n_gate_evaluations, seq="s1"):
    counters = {"seq": [seq], "n_query_groups": [n_query_groups], "n_gate_evaluations": [n_gate_evaluations]}
    return FactorSet(factors, pd.DataFrame(counters))


def test_single_pair_funnel_and_agreement_with_its_factor_file():
    funnel = _top1()
    assert funnel.triggered.sum() == 3 and funnel.n_suppressed == 0 and funnel.inserted.tolist() == [[10, 1], [200, 2]]
    good = _factors("s1", [[200, 2], [10, 1]], ref_xy_yaw=np.zeros((2, 3)), positive=[True, True])
    check_against_factors(funnel, _factor_set(good, N - 1, 3), _labels(), budget_cut=False, source="top1")
    mismatches = [
        (_factor_set(good, N - 1, 4), "gate evaluations"),
        (_factor_set(good, N, 3), "query groups"),
        (_factor_set(good.iloc[:1], N - 1, 3), "recomputed factors"),
        (_factor_set(good.assign(reference_positive=[True, False]), N - 1, 3), "reference-positive"),
    ]
    for factor_set, message in mismatches:
        with pytest.raises(FunnelMismatchError, match=message):
            check_against_factors(funnel, factor_set, _labels(), budget_cut=False, source="top1")


def test_budget_cut_factors_must_be_passing_evaluations():
    funnel = _top1()
    kept = _factors("s1", [[200, 2]], ref_xy_yaw=np.zeros((1, 3)), positive=[True])
    check_against_factors(funnel, _factor_set(kept, N - 1, 3), _labels(), budget_cut=True, source="seqslam")
    failing = _factors("s1", [[50, 20]], ref_xy_yaw=np.zeros((1, 3)), positive=[False])
    with pytest.raises(FunnelMismatchError, match="not a passing gate evaluation"):
        check_against_factors(funnel, _factor_set(failing, N - 1, 3), _labels(), budget_cut=True, source="seqslam")
    check_budget(1, 2, 1, "seqslam")
    check_budget(2, 2, 5, "seqslam")  # fewer passing matches than the budget: all kept
    with pytest.raises(FunnelMismatchError, match="budget"):
        check_budget(1, 2, 5, "seqslam")


def test_funnel_table_appends_a_pooled_row_per_policy():
    funnel = _top1()
    factors = _factors("s1", funnel.inserted, ref_xy_yaw=np.zeros((2, 3)), positive=[True, True])
    rows = [
        funnel_row(policy, d, [funnel], factors, **TOLERANCES)
        for policy in ("top1", "seqslam")
        for d in ("a", "b")
    ]
    table = funnel_table(rows)
    assert list(zip(table["policy"], table["descriptor"])) == [
        ("top1", "a"), ("top1", "b"), ("top1", POOLED), ("seqslam", "a"), ("seqslam", "b"), ("seqslam", POOLED)
    ]  # fmt: skip
    pooled = table.set_index(["policy", "descriptor"]).loc[("top1", POOLED)]
    assert (pooled["queries"], pooled["gate_evaluations"], pooled["factors"], pooled["tp"]) == (2 * (N - 1), 6, 4, 4)


def _world(n=70, exclusion=5, seed=5):
    """A synthetic sequence: score file with a true loop (40+i, 5+i) and a look-alike (50+i, 25+i), labels,
    keyframes, a gate table registering every valid pair, and a fold with an identity-like LLR map."""
    rng = np.random.default_rng(seed)
    q, t = np.indices((n, n))
    scores = rng.uniform(1.0, 2.0, (n, n)).astype(np.float32)
    yaw = rng.uniform(-0.2, 0.2, (n, n)).astype(np.float32)
    for i in range(10):
        scores[40 + i, 5 + i] = -2.0
        scores[50 + i, 25 + i] = -1.5
    scores[t > q - exclusion], yaw[t > q - exclusion] = np.nan, np.nan
    score_file = ScoreFile.from_matrix("d", "s1", "s1", exclusion, scores, yaw, m=2)
    positives = np.array([[40 + i, 5 + i] for i in range(10)])
    segment_id, direction = np.zeros(10, dtype=np.int64), np.ones(1, dtype=np.int8)
    labels = ReferenceLabels(np.arange(n), positives, positives, segment_id, direction)
    keyframes = pd.DataFrame({"k": np.arange(n), "frame_id": np.arange(n), "stamp": np.arange(n, dtype=float)})
    straight_line = np.column_stack([np.arange(n) * 0.5, np.zeros(n), np.zeros(n)])
    for prefix in ("ref", "odo"):
        keyframes[[f"{prefix}_x", f"{prefix}_y", f"{prefix}_z"]] = straight_line
        keyframes[[f"{prefix}_q{a}" for a in "wxyz"]] = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    valid_q, valid_t = np.nonzero(np.isfinite(scores))
    gate = pd.DataFrame({"q": valid_q, "t": valid_t, "init_yaw": yaw[valid_q, valid_t].astype(np.float64)})
    gate["fitness"], gate["inlier_rmse"] = rng.uniform(0.5, 1.0, len(gate)), rng.uniform(0.05, 0.2, len(gate))
    for i, name in enumerate(TRANSFORM_COLUMNS):
        gate[name] = np.eye(4).ravel()[i]
    gate = gate.assign(runtime_ms=1.0, backend="small_gicp", voxel_m=0.25, max_correspondence_m=1.0, max_iterations=30)
    grid = np.linspace(-10.0, 10.0, 201)
    llr_map = LlrMap(grid, np.clip(-grid, -4, 4), grid * 0, grid * 0, 100, 100, valid=True)
    fold = FoldCalibration("s1", ("s0",), (5, 7), llr_map, llr_map, np.linspace(-40, 10, 50), np.zeros(0), ())
    return SequenceInputs("s1", keyframes, labels, score_file, gate[list(GATE_COLUMNS)]), fold


def test_descriptor_funnels_reproduce_the_factor_jobs():
    inputs, fold = _world()
    gate = GateConfig(backend="small_gicp", fitness_min=0.7, rmse_max_m=0.15, voxel_m=0.25,
                      max_correspondence_m=1.0, max_iterations=30)  # fmt: skip
    segments, delta = SegmentSettings([1, -1], (5, 7), ["first", "middle", "last"]), 0.3
    triggered = triggered_representatives(inputs.score_file, fold, delta, segments).triggered
    qcsa = qcsa_factors(triggered, [inputs], [fold], delta=delta, gate_on=True, settings=segments,
                        suppression_frames=10, gate_config=gate, cluster_size_m=0.25)  # fmt: skip
    proposals = {
        "top1": top1_proposals(inputs.score_file),
        "seqslam": seqslam_proposals(seqslam_matches(inputs.score_file.scores, SeqSlamConfig(
            sequence_length=5, contrast_window=5, v_min=0.8, v_max=1.25, uniqueness_window=5),
            inputs.score_file.yaw), inputs.score_file.query_seq, inputs.score_file.exclusion, "toy"),
    }  # fmt: skip
    factor_sets = {
        "qcsa": qcsa,
        "top1": top1_factors(proposals["top1"], [inputs], gate, gate=True),
        "seqslam": seqslam_factors(proposals["seqslam"], [inputs], gate, len(qcsa.factors)).factor_set,
    }
    settings = FunnelSettings(segments, delta, 10, gate, 0.25, 5, 2, 0.5, 12.0, 2.0)
    rows = {r["policy"]: r for r in descriptor_funnels([inputs], [fold], proposals, factor_sets, settings, "d")}
    for policy, factor_set in factor_sets.items():
        n_query_groups, n_gate_evaluations = factor_set.counter("s1")
        assert rows[policy]["factors"] == len(factor_set.factors) and rows[policy]["queries"] == n_query_groups
        assert rows[policy]["gate_evaluations"] == n_gate_evaluations
        assert rows[policy]["tp"] == int(factor_set.factors["reference_positive"].sum())
    assert rows["qcsa"]["representatives"] == len(triggered) > 0
    assert rows["qcsa"]["representatives"] - rows["qcsa"]["suppressed"] == rows["qcsa"]["gate_evaluations"]
    assert rows["qcsa"]["triggered_positive"] > 0 and rows["qcsa"]["factors"] > 0
    assert rows["top1"]["triggered"] == rows["top1"]["queries"] == rows["top1"]["representatives"]
    # A factor file that lost one QCSA factor no longer matches the recomputation.
    qcsa_short = FactorSet(qcsa.factors.iloc[1:].reset_index(drop=True), qcsa.counters)
    with pytest.raises(FunnelMismatchError, match="qcsa"):
        descriptor_funnels([inputs], [fold], proposals, factor_sets | {"qcsa": qcsa_short}, settings, "d")


# --------------------------------------------------------------------------- MapClosures (no descriptor)


def _matrix(x: float, y: float, yaw: float = 0.0) -> np.ndarray:
    transform = np.eye(4)
    transform[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    transform[:2, 3] = x, y
    return transform


def _map_closures_sequence(n_keyframes=10):
    """Ten keyframes at (k, 0) heading 0, one local map each (anchor k); labels: clusters of two keyframes, positive
    cluster pairs (3, 0) and (4, 1). Closures (query map, reference map, inliers): (7, 1, 12) true, (9, 1, 7) false
    (8 m apart), (9, 2, 9) true, (8, 3, 3) below the threshold 5; their measurements are the reference's but the
    second's, off by 0.5 m."""
    from qcsa.admission import map_closures as mc
    from qcsa.io.sequence import keyframe_table
    from qcsa.poses import yaw_to_quaternion

    planar = np.column_stack([np.arange(float(n_keyframes)), np.zeros(n_keyframes), np.zeros(n_keyframes)])
    rows = np.column_stack([planar[:, :2], np.zeros(n_keyframes), yaw_to_quaternion(planar[:, 2])])
    keyframes = keyframe_table(np.arange(n_keyframes), np.arange(float(n_keyframes)), rows, rows)
    labels = ReferenceLabels(np.repeat(np.arange(5), 2), np.array([[6, 0], [8, 2]]), np.array([[3, 0], [4, 1]]),
                             np.zeros(2, dtype=np.int64), np.ones(1, dtype=np.int8))  # fmt: skip
    query, reference, inliers = np.array([7, 9, 9, 8]), np.array([1, 1, 2, 3]), np.array([12, 7, 9, 3])
    pose = np.stack([_matrix(-6, 0), _matrix(-8, 0.5), _matrix(-7, 0), _matrix(1, 2, 0.3)])
    factors = mc.closure_factors(query, reference, pose, np.arange(10))
    result = mc.MapClosuresResult(
        map_start=np.arange(10), map_stop=np.arange(1, 11), map_anchor=np.arange(10), map_points=np.full(10, 100),
        integration_ms=np.full(10, 2.0), closure_ms=np.full(10, 3.0), query_map=query, reference_map=reference,
        pose=pose, inliers=inliers, **{k: factors[k].to_numpy() for k in ("q", "t", "meas_x", "meas_y", "meas_yaw")},
        passed=inliers > 5, seq="s1", local_map_length_m=1.0, density_map_resolution_m=0.2, inlier_threshold=5,
        map_closures_version="2.2.0",
    )  # fmt: skip
    return result, keyframes, labels


def _map_closures_gate(gate_config):
    """A gate table of the three closures from yaw 0: fitness 0.9, 0.8, 0.3 (the last fails), identity poses."""
    table = pd.DataFrame({"q": [7, 9, 9], "t": [1, 1, 2], "init_yaw": 0.0, "fitness": [0.9, 0.8, 0.3],
                          "inlier_rmse": 0.05})  # fmt: skip
    for i, name in enumerate(TRANSFORM_COLUMNS):
        table[name] = np.eye(4).ravel()[i]
    return table.assign(runtime_ms=1.0, backend=gate_config.backend, voxel_m=gate_config.voxel_m,
                        max_correspondence_m=gate_config.max_correspondence_m,
                        max_iterations=gate_config.max_iterations)[list(GATE_COLUMNS)]  # fmt: skip


MC_GATE = GateConfig(backend="small_gicp", fitness_min=0.7, rmse_max_m=0.15, voxel_m=0.25, max_correspondence_m=1.0,
                     max_iterations=30)  # fmt: skip
MC_SETTINGS = FunnelSettings(SegmentSettings([1, -1], (5, 7), ["first"]), 0.3, 10, MC_GATE, 0.25, 5, 2, 1.0, 12.0, 2.0)


def _map_closures_rows():
    from qcsa.admission.map_closures_factors import map_closures_factor_set

    result, keyframes, labels = _map_closures_sequence()
    gate = _map_closures_gate(MC_GATE)
    factor_sets = {
        "map_closures": map_closures_factor_set([result], [keyframes], [labels], 3),
        "map_closures_gicp": map_closures_factor_set([result], [keyframes], [labels], 3, [gate], MC_GATE),
    }
    sequences = [MapClosuresSequence(result, len(keyframes), labels, gate)]
    rows = map_closures_funnel_rows(list(factor_sets), sequences, factor_sets, MC_SETTINGS, exclusion=3)
    return rows, sequences, factor_sets


def test_map_closures_funnel_hand_computed():
    rows = {row["policy"]: row for row in _map_closures_rows()[0]}
    own, gicp = rows["map_closures"], rows["map_closures_gicp"]
    assert own["descriptor"] == gicp["descriptor"] == "map_closures"
    # Keyframes 3..9 query; query maps 7 and 9 have closures above the threshold: (7, 1), (9, 1), (9, 2).
    for row in (own, gicp):
        assert (row["queries"], row["triggered"], row["representatives"], row["suppressed"]) == (7, 2, 3, 0)
        assert all(row[column] is pd.NA for column in KIND_COLUMNS)  # no descriptor, no query kinds
    # Without the gate every closure is a factor: (7, 1) and (9, 2) true, (9, 1) false, 8 m apart (a wrong place).
    assert own["gate_evaluations"] == 0 and own["passed"] is pd.NA
    assert (own["factors"], own["tp"], own["fp"], own["fp_wrong"], own["fp_near_miss"]) == (3, 2, 1, 1, 0)
    # Through the gate: three evaluations, (9, 2) fails its fitness; (7, 1) true, (9, 1) false.
    assert (gicp["gate_evaluations"], gicp["passed"], gicp["factors"], gicp["tp"], gicp["fp"]) == (3, 2, 2, 1, 1)


def test_map_closures_funnel_is_checked_against_its_factor_files():
    _, sequences, factor_sets = _map_closures_rows()
    gicp = factor_sets["map_closures_gicp"]
    short = FactorSet(gicp.factors.iloc[1:].reset_index(drop=True), gicp.counters)
    with pytest.raises(FunnelMismatchError, match="map_closures map_closures_gicp.*recomputed factors"):
        map_closures_funnel_rows(["map_closures_gicp"], sequences, {"map_closures_gicp": short}, MC_SETTINGS, 3)
    # Another exclusion counts other query groups than the factor job did.
    with pytest.raises(FunnelMismatchError, match="query groups"):
        map_closures_funnel_rows(["map_closures"], sequences, factor_sets, MC_SETTINGS, exclusion=4)
    ungated = [MapClosuresSequence(s.result, s.n_keyframes, s.labels, None) for s in sequences]
    with pytest.raises(ValueError, match="gate table of s1 is needed"):
        map_closures_funnel_rows(["map_closures_gicp"], ungated, factor_sets, MC_SETTINGS, 3)


def test_map_closures_rows_leave_the_family_rows_of_the_files_unchanged(tmp_path):
    from qcsa.report.funnel import funnel_caption, write_funnel

    family = _top1()
    factors = _factors("s1", family.inserted, ref_xy_yaw=np.zeros((2, 3)), positive=[True, True])
    family_rows = [funnel_row(policy, "a", [family], factors, **TOLERANCES) for policy in ("top1", "seqslam")]
    files = {}
    for name, rows in (("families", family_rows), ("all", family_rows + _map_closures_rows()[0])):
        tex, csv = tmp_path / f"{name}.tex", tmp_path / f"{name}.csv"
        write_funnel(funnel_table(rows), tex, csv, funnel_caption("d", 0.3, 2.0, map_closures=name == "all"))
        files[name] = tex.read_text().splitlines(), csv.read_text().splitlines()
    (tex_families, csv_families), (tex_all, csv_all) = files["families"], files["all"]
    # Every family line (the caption apart) is in the table with MapClosures, and the CSV keeps its integer counts.
    assert [line for line in tex_families if not line.startswith(r"\caption")] == [
        line for line in tex_all if "MapClosures" not in line
    ]
    assert csv_all[: len(csv_families)] == csv_families
    # queries 299 (2 positive, 294 clear HN, 1 ambiguous, 2 no path), triggered 10, 50, 200 (2 positive, 1 HN), 3
    # registered, 2 passed and inserted, both true.
    assert csv_families[1] == "top1,a,299,2,294,1,2,3,2,1,0,0,3,0,3,2,2,2,0,0,0,0"
    # MapClosures' rows: no kinds (empty in the CSV, none in the triggered cell), no gate without G-ICP (--).
    assert r"MapClosures & 7 & 2 & 3 & 0 & 0 & -- & 3 & 2 & 1 (0/0/1) \\" in tex_all
    assert r"MapClosures+G-ICP & 7 & 2 & 3 & 0 & 3 & 2 & 2 & 1 & 1 (0/0/1) \\" in tex_all
    assert "map_closures,pooled,7,,,,,2,,,,,3,0,0,,3,2,1,0,0,1" in csv_all
