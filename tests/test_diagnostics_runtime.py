"""The runtime table: the timed sequence, the timed admission (same results as the library's), the
expected-cost formula and pooling, and the CSV schema the claims read. Timings are never asserted."""

import numpy as np
import pandas as pd
import pytest

from qcsa.admission.factors import COUNTER_COLUMNS, FACTOR_COLUMNS, FactorSet, join_gate_results
from qcsa.admission.proposals import PROPOSAL_COLUMNS
from qcsa.admission.qcsa import SegmentSettings, suppressed_insertion, triggered_representatives
from qcsa.admission.top1 import top1_proposals
from qcsa.calibration import FoldCalibration, LlrMap
from qcsa.config import GateConfig
from qcsa.diagnostics.runtime import (
    AGGREGATE,
    QCSA,
    RUNTIME_CSV_COLUMNS,
    TOP1,
    AdmissionSettings,
    FamilyTiming,
    aliasing_heavy_sequence,
    expected_verifier_ms,
    machine_description,
    read_gate_timing,
    runtime_rows,
    time_family,
    time_gate_requests,
    time_qcsa_admission,
    time_registrations,
    write_gate_timing,
)
from qcsa.gate.table import GATE_COLUMNS, TRANSFORM_COLUMNS
from qcsa.labels import motion_clusters
from qcsa.report.claims import CLAIMS, claim_rows
from qcsa.report.runtime import runtime_caption, write_runtime_table
from qcsa.scores.storage import ScoreFile
from tests.synthetic_scans import pillars, rotated

# --------------------------------------------------------------------------- the timed sequence


def dataset_rows() -> pd.DataFrame:
    """A dataset table: the All row has the highest rate, lib03 and lib04 tie, lib05 has no revisit query."""
    return pd.DataFrame(
        {
            "seq": ["lib01", "lib02", "lib03", "lib04", "lib05", "All"],
            "alias_rate": [0.10, 0.25, 0.40, 0.40, np.nan, 0.90],
        }
    )


def test_the_aliasing_heavy_sequence_is_the_highest_wrong_far_rate():
    chosen = aliasing_heavy_sequence(dataset_rows(), ["lib01", "lib02", "lib03", "lib04", "lib05"])
    assert (chosen.name, chosen.alias_rate, chosen.configured) == ("lib03", 0.40, False)  # first of the tie
    # Only the evaluation sequences count, in their order.
    assert aliasing_heavy_sequence(dataset_rows(), ["lib04", "lib02", "lib03"]).name == "lib04"
    assert aliasing_heavy_sequence(dataset_rows(), ["lib05", "lib01"]).name == "lib01"  # NaN never chosen


def test_a_configured_sequence_overrides_the_choice():
    chosen = aliasing_heavy_sequence(dataset_rows(), ["lib01", "lib02", "lib03"], "lib02")
    assert (chosen.name, chosen.alias_rate, chosen.configured) == ("lib02", 0.25, True)
    with pytest.raises(ValueError, match="not an evaluation sequence"):
        aliasing_heavy_sequence(dataset_rows(), ["lib01", "lib02"], "lib03")
    with pytest.raises(ValueError, match="no rows for sequences"):
        aliasing_heavy_sequence(dataset_rows(), ["lib01", "lib09"])
    with pytest.raises(ValueError, match="no evaluation sequence has a wrong-far"):
        aliasing_heavy_sequence(dataset_rows(), ["lib05"])


# --------------------------------------------------------------------------- the timed admission

N, EXCLUSION, SEQ = 60, 5, "s"
GATE = GateConfig(backend="small_gicp", fitness_min=0.7, rmse_max_m=0.15, voxel_m=0.25, max_correspondence_m=1.0,
                  max_iterations=30)  # fmt: skip
SETTINGS = AdmissionSettings(0.3, SegmentSettings([1, -1], (5, 9), ["first", "middle", "last"]), 10, 0.25, GATE)


def synthetic_sequence() -> tuple[ScoreFile, FoldCalibration, pd.DataFrame, np.ndarray]:
    """A score file with two forward loops, a fold whose LLR is -score, a gate table of every representative
    (alternately passing and failing) and odometry along a line, 0.1 m per keyframe."""
    rng = np.random.default_rng(5)
    scores = rng.uniform(1.0, 2.0, (N, N)).astype(np.float32)
    yaw = rng.uniform(-3, 3, (N, N)).astype(np.float32)
    q, t = np.indices((N, N))
    scores[t > q - EXCLUSION], yaw[t > q - EXCLUSION] = np.nan, np.nan
    for start_q, start_t in ((20, 2), (40, 12)):
        for i in range(12):
            scores[start_q + i, start_t + i] = -3.0
    score_file = ScoreFile.from_matrix("d", SEQ, SEQ, EXCLUSION, scores, yaw, m=3)
    grid = np.linspace(-10.0, 10.0, 201)
    llr = LlrMap(grid, np.clip(-grid, -4, 4), grid * 0, grid * 0, 100, 100, valid=True)
    fold = FoldCalibration(SEQ, ("c",), (5, 9), llr, llr, np.linspace(-5.0, 20.0, 40), np.zeros(1), ())
    every = triggered_representatives(score_file, fold, 0.999, SETTINGS.segments).representatives
    pairs = every[["q", "t"]].drop_duplicates().to_numpy()
    gate = pd.DataFrame({"q": pairs[:, 0], "t": pairs[:, 1], "init_yaw": yaw[pairs[:, 0], pairs[:, 1]]})
    gate["fitness"] = np.where(np.arange(len(pairs)) % 2 == 0, 0.9, 0.3)
    gate["inlier_rmse"] = 0.05
    for name, value in zip(TRANSFORM_COLUMNS, np.eye(4).ravel()):
        gate[name] = value
    gate["runtime_ms"], gate["backend"], gate["voxel_m"] = 1.0, "small_gicp", 0.25
    gate["max_correspondence_m"], gate["max_iterations"] = 1.0, 30
    odometry = np.column_stack([0.1 * np.arange(N), np.zeros(N), np.zeros(N)])
    return score_file, fold, gate[list(GATE_COLUMNS)], odometry


def test_the_timed_admission_gives_the_library_admission():
    score_file, fold, gate, odometry = synthetic_sequence()
    timed = time_qcsa_admission(score_file, fold, gate, odometry, SETTINGS, repeats=2)
    expected = triggered_representatives(score_file, fold, SETTINGS.delta, SETTINGS.segments).triggered
    pd.testing.assert_frame_equal(timed.triggered, expected)
    assert expected["segment_id"].nunique() >= 2  # a non-trivial case: several triggered queries
    passed = join_gate_results(expected[list(PROPOSAL_COLUMNS)], gate, GATE)["passed"].to_numpy()
    clusters = motion_clusters(odometry, cluster_size_m=SETTINGS.cluster_size_m)
    evaluated, inserted = suppressed_insertion(expected["segment_id"].to_numpy(),
                                               clusters[expected[["q", "t"]].to_numpy()], passed, 10)  # fmt: skip
    assert timed.evaluated.tolist() == evaluated.tolist() and timed.inserted.tolist() == inserted.tolist()
    assert 0 < evaluated.sum() < len(evaluated)  # suppression removed some pairs
    assert timed.n_queries == int((score_file.topm_idx[:, 0] >= 0).sum())
    assert timed.ms_per_query.shape == (2,)
    assert timed.evaluated_pairs[["q", "t"]].values.tolist() == expected.loc[evaluated, ["q", "t"]].values.tolist()


class ListScans:
    """In-memory scans: keyframe k sees the same pillars rotated by 0.01 k rad."""

    def __init__(self, n: int):
        self.world, self.n = pillars(seed=1).astype(np.float32), n

    def __len__(self) -> int:
        return self.n

    def load(self, k: int) -> np.ndarray:
        return rotated(self.world, 0.01 * k).astype(np.float32)


def factor_set(evaluations: int, query_groups: int) -> FactorSet:
    counters = pd.DataFrame([[SEQ, query_groups, evaluations]], columns=list(COUNTER_COLUMNS))
    return FactorSet(pd.DataFrame(columns=list(FACTOR_COLUMNS)), counters)


def loosest_proposals(score_file: ScoreFile, fold: FoldCalibration) -> pd.DataFrame:
    """QCSA's representatives at a delta looser than SETTINGS.delta: the proposals the gate timing reads."""
    return triggered_representatives(score_file, fold, 0.999, SETTINGS.segments).triggered[list(PROPOSAL_COLUMNS)]


def test_the_family_times_the_union_of_both_policies_gated_pairs():
    score_file, fold, gate, odometry = synthetic_sequence()
    top1 = top1_proposals(score_file)
    timed = time_gate_requests(ListScans(N), [top1, loosest_proposals(score_file, fold)], SEQ, GATE)
    admission = time_qcsa_admission(score_file, fold, gate, odometry, SETTINGS, repeats=1)
    n_queries, n_qcsa = admission.n_queries, int(admission.evaluated.sum())
    factor_sets = {TOP1: factor_set(len(top1), n_queries), QCSA: factor_set(n_qcsa, n_queries)}
    timing = time_family(score_file, fold, gate, timed, odometry, top1, factor_sets, SETTINGS, repeats=3)
    union = pd.concat([top1[["q", "t"]], admission.evaluated_pairs[["q", "t"]]]).drop_duplicates()
    assert sorted(map(tuple, timing.registrations[["q", "t"]].values)) == sorted(map(tuple, union.values))
    assert len(union) < len(timed)  # the timing sample is a superset; only the gated pairs are counted
    selected = timed.set_index(["q", "t"]).loc[list(map(tuple, union.values))]
    assert sorted(timing.registrations["gate_ms"]) == sorted(selected["gate_ms"])
    assert timing.gate_evaluations == {TOP1: len(top1), QCSA: n_qcsa} and timing.overhead_ms_q.shape == (3,)
    # The registration alone is part of the pair's timed work (preprocessing of both scans, then registration).
    assert (timing.registrations["align_ms"] <= timing.registrations["gate_ms"]).all()


def test_a_gate_timing_without_a_gated_pair_is_refused():
    score_file, fold, gate, odometry = synthetic_sequence()
    top1 = top1_proposals(score_file)
    timed = time_gate_requests(ListScans(N), [loosest_proposals(score_file, fold)], SEQ, GATE)  # not Top1's pairs
    admission = time_qcsa_admission(score_file, fold, gate, odometry, SETTINGS, repeats=1)
    n = admission.n_queries
    factor_sets = {TOP1: factor_set(len(top1), n), QCSA: factor_set(int(admission.evaluated.sum()), n)}
    with pytest.raises(ValueError, match="timed from other proposals"):
        time_family(score_file, fold, gate, timed, odometry, top1, factor_sets, SETTINGS, repeats=1)


def test_the_gate_timing_file_keeps_each_family_and_checks_the_sequence(tmp_path):
    a = pd.DataFrame({"q": [5, 9], "t": [0, 1], "init_yaw": [0.1, 0.0], "gate_ms": [3.0, 4.0], "align_ms": [1.0, 2.0]})
    b = a.iloc[:1].assign(gate_ms=7.0)
    path = tmp_path / "gate_timing.parquet"
    write_gate_timing({"d1": a, "d2": b}, "lib04", path)
    timed = read_gate_timing(path, "lib04", ["d2", "d1"])
    assert list(timed) == ["d2", "d1"]
    pd.testing.assert_frame_equal(timed["d1"], a)
    pd.testing.assert_frame_equal(timed["d2"], b.reset_index(drop=True))
    with pytest.raises(ValueError, match="timed on .*lib04.* times lib02"):
        read_gate_timing(path, "lib02", ["d1"])
    with pytest.raises(ValueError, match="no timed pairs of d3"):
        read_gate_timing(path, "lib04", ["d1", "d3"])


def test_a_factor_file_of_other_settings_is_refused():
    score_file, fold, gate, odometry = synthetic_sequence()
    top1 = top1_proposals(score_file)
    timed = time_gate_requests(ListScans(N), [top1, loosest_proposals(score_file, fold)], SEQ, GATE)
    admission = time_qcsa_admission(score_file, fold, gate, odometry, SETTINGS, repeats=1)
    n = admission.n_queries
    stale = {TOP1: factor_set(len(top1), n), QCSA: factor_set(int(admission.evaluated.sum()) + 1, n)}
    with pytest.raises(ValueError, match="other settings"):
        time_family(score_file, fold, gate, timed, odometry, top1, stale, SETTINGS, repeats=1)
    other_groups = {TOP1: factor_set(len(top1), n + 1), QCSA: factor_set(int(admission.evaluated.sum()), n + 1)}
    with pytest.raises(ValueError, match="query groups"):
        time_family(score_file, fold, gate, timed, odometry, top1, other_groups, SETTINGS, repeats=1)


def test_registrations_are_timed_once_per_unique_pair():
    pairs = np.array([[9, 1], [5, 0], [9, 1]])
    table = time_registrations(ListScans(10), pairs, np.array([0.0, 0.1, 0.0]), GATE)
    assert table[["q", "t"]].values.tolist() == [[5, 0], [9, 1]]
    assert table["init_yaw"].tolist() == [0.1, 0.0]


# --------------------------------------------------------------------------- cost formula and pooling


def test_expected_cost_of_the_paper():
    # Paper Sec. V-F: 2.58 + 0.723 x 224.2 = 164.6 ms/query for QCSA, 224.2 ms/query for Top1+G-ICP.
    assert expected_verifier_ms(0.723, 224.2, 2.58) == pytest.approx(164.6766)
    assert expected_verifier_ms(1.0, 224.2) == pytest.approx(224.2)


def timing(descriptor: str, n_queries: int, overhead: list[float], evaluations: tuple[int, int], gate_ms: list[float]):
    registrations = pd.DataFrame({"gate_ms": gate_ms, "align_ms": np.asarray(gate_ms) / 2})
    return FamilyTiming(descriptor, "lib03", n_queries, np.array(overhead), dict(zip((TOP1, QCSA), evaluations)),
                        registrations)  # fmt: skip


def hand_rows() -> pd.DataFrame:
    return runtime_rows([
        timing("a", 100, [2.0, 3.0, 4.0], (100, 50), [100.0, 200.0, 300.0, 400.0]),
        timing("b", 300, [1.0, 1.0, 1.0], (300, 150), [100.0]),
    ])  # fmt: skip


def test_rows_per_family_and_pooled():
    rows = hand_rows().set_index(["descriptor", "policy"])
    a_qcsa, a_top1 = rows.loc[("a", QCSA)], rows.loc[("a", TOP1)]
    assert a_qcsa["gicp_q"] == 0.5 and a_top1["gicp_q"] == 1.0
    assert (a_qcsa["overhead_ms_q"], a_qcsa["overhead_min_ms_q"], a_qcsa["overhead_max_ms_q"]) == (3.0, 2.0, 4.0)
    assert np.isnan(a_top1["overhead_ms_q"])
    assert (a_qcsa["gate_mean_ms"], a_qcsa["gate_median_ms"]) == (250.0, 250.0)
    assert a_qcsa["gate_p95_ms"] == pytest.approx(385.0)  # linear interpolation: 300 + 0.85 x 100
    assert a_qcsa["verifier_ms_q"] == pytest.approx(3.0 + 0.5 * 250.0) and a_top1["verifier_ms_q"] == 250.0
    pooled_qcsa, pooled_top1 = rows.loc[(AGGREGATE, QCSA)], rows.loc[(AGGREGATE, TOP1)]
    assert pooled_qcsa["queries"] == 400 and pooled_qcsa["gicp_q"] == pytest.approx(200 / 400)  # ratio of sums
    assert pooled_qcsa["overhead_ms_q"] == pytest.approx(2.0)  # mean over all six repeats
    assert (pooled_qcsa["overhead_min_ms_q"], pooled_qcsa["overhead_max_ms_q"]) == (1.0, 4.0)
    assert pooled_qcsa["gate_pairs"] == 5 and pooled_qcsa["gate_mean_ms"] == pytest.approx(220.0)
    assert pooled_qcsa["align_mean_ms"] == pytest.approx(110.0)
    assert pooled_qcsa["verifier_ms_q"] == pytest.approx(2.0 + 0.5 * 220.0)
    assert pooled_top1["verifier_ms_q"] == pytest.approx(220.0)


# --------------------------------------------------------------------------- the files and the claims


def runtime_claims() -> tuple:
    return tuple(claim for claim in CLAIMS if claim.table == "runtime")


def test_the_csv_has_the_schema_the_claims_read(tmp_path):
    tex, csv = tmp_path / "runtime.tex", tmp_path / "runtime.csv"
    caption = runtime_caption(aliasing_heavy_sequence(dataset_rows(), ["lib03"]), 3, 0.3, "CPU_x, 2 cores")
    write_runtime_table(hand_rows(), tex, csv, caption)
    table = pd.read_csv(csv)
    assert tuple(table.columns) == RUNTIME_CSV_COLUMNS and len(table) == 6
    claims = claim_rows({"runtime": table}, runtime_claims())
    assert claims["ours"].tolist() == ["112.0 vs 220.0 ms/q", "0.500"] and (claims["holds"] == "yes").all()
    text = tex.read_text()
    assert r"\label{tab:runtime}" in text and "lib03" in text and r"CPU\_x, 2 cores" in text
    assert "3.00 (2.00--4.00)" in text and "250.0/250.0/385.0" in text and "Aggregate" in text
    assert text.count(r" \\") == 1 + 3  # the header, two families and the Aggregate row


def test_the_claims_fail_when_qcsa_costs_more():
    rows = runtime_rows([timing("a", 10, [500.0], (10, 12), [100.0])])
    claims = claim_rows({"runtime": rows}, runtime_claims())
    assert claims["holds"].tolist() == ["no", "no"]  # 500 + 1.2 x 100 > 100; 1.2 candidates per query


def test_machine_description_reads_the_cpu_model(tmp_path):
    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text("processor\t: 0\nmodel name\t: AMD Ryzen 7 5800X 8-Core Processor\nprocessor\t: 1\n")
    assert machine_description(cpuinfo).startswith("AMD Ryzen 7 5800X 8-Core Processor, ")
    assert machine_description(tmp_path / "absent").startswith("unknown CPU, ")


def test_a_sampled_gate_timing_times_a_fixed_uniform_subset_and_selects_its_gated_pairs():
    score_file, fold, gate, odometry = synthetic_sequence()
    top1 = top1_proposals(score_file)
    proposals = [top1, loosest_proposals(score_file, fold)]
    full = time_gate_requests(ListScans(N), proposals, SEQ, GATE)
    size = len(full) // 2
    sampled = time_gate_requests(ListScans(N), proposals, SEQ, GATE, sample_pairs=size)
    again = time_gate_requests(ListScans(N), proposals, SEQ, GATE, sample_pairs=size)
    assert len(sampled) == size and sampled[["q", "t"]].equals(again[["q", "t"]])  # seeded: the same pairs
    full_pairs = set(map(tuple, full[["q", "t"]].values))
    assert set(map(tuple, sampled[["q", "t"]].values)) <= full_pairs
    assert sampled[["q", "t"]].equals(sampled.sort_values(["q", "t"])[["q", "t"]])
    admission = time_qcsa_admission(score_file, fold, gate, odometry, SETTINGS, repeats=1)
    n = admission.n_queries
    factor_sets = {TOP1: factor_set(len(top1), n), QCSA: factor_set(int(admission.evaluated.sum()), n)}
    timing = time_family(score_file, fold, gate, sampled, odometry, top1, factor_sets, SETTINGS, repeats=1,
                         sample_pairs=size)  # fmt: skip
    gated = set(map(tuple, pd.concat([top1[["q", "t"]], admission.evaluated_pairs[["q", "t"]]]).values))
    expected = gated & set(map(tuple, sampled[["q", "t"]].values))
    assert set(map(tuple, timing.registrations[["q", "t"]].values)) == expected and expected
    # Read as a complete timing, the sample lacks gated pairs: refused.
    with pytest.raises(ValueError, match="timed from other proposals"):
        time_family(score_file, fold, gate, sampled, odometry, top1, factor_sets, SETTINGS, repeats=1)
    # A sample without any gated pair is refused too.
    ungated = sampled[~sampled[["q", "t"]].apply(tuple, axis=1).isin(gated)]
    with pytest.raises(ValueError, match="no gated pair in the timed sample"):
        time_family(score_file, fold, gate, ungated.reset_index(drop=True), odometry, top1, factor_sets, SETTINGS,
                    repeats=1, sample_pairs=len(ungated))  # fmt: skip


# --------------------------------------------------------------------------- MapClosures' rows


def closures_result(seq: str = SEQ):
    """Ten keyframes in five local maps of two (anchors 0, 2, 4, 6, 8); local-map times 1..5 ms (15 ms), closure
    search 0.5, 0.5, 1, 1, 2 ms (5 ms); closures (query map, reference map, inliers) (4, 0, 10), (4, 1, 3) below the
    threshold 5 and (3, 0, 8): the gated pairs (8, 0) and (6, 0)."""
    from qcsa.admission.map_closures import MapClosuresResult, closure_factors

    query, reference, inliers = np.array([4, 4, 3]), np.array([0, 1, 0]), np.array([10, 3, 8])
    pose = np.tile(np.eye(4), (3, 1, 1))
    anchors = np.arange(0, 10, 2)
    factors = closure_factors(query, reference, pose, anchors)
    return MapClosuresResult(
        map_start=anchors, map_stop=anchors + 2, map_anchor=anchors, map_points=np.full(5, 100),
        integration_ms=np.arange(1.0, 6.0), closure_ms=np.array([0.5, 0.5, 1.0, 1.0, 2.0]), query_map=query,
        reference_map=reference, pose=pose, inliers=inliers,
        **{k: factors[k].to_numpy() for k in ("q", "t", "meas_x", "meas_y", "meas_yaw")}, passed=inliers > 5, seq=seq,
        local_map_length_m=1.0, density_map_resolution_m=0.2, inlier_threshold=5, map_closures_version="2.2.0",
    )  # fmt: skip


#: The gate timing's MapClosures rows: (6, 0) 30 ms (10 aligning), (8, 0) 50 ms (20), and a pair no closure gates.
MC_TIMED = pd.DataFrame({"q": [6, 8, 9], "t": [0, 0, 1], "init_yaw": 0.0, "gate_ms": [30.0, 50.0, 900.0],
                         "align_ms": [10.0, 20.0, 1.0]})  # fmt: skip


def mc_factor_sets(gicp_evaluations: int = 2) -> dict[str, FactorSet]:
    """MapClosures' two factor files on SEQ: 10 keyframes, exclusion 3: 7 query groups."""
    return {"map_closures": factor_set(0, 7), "map_closures_gicp": factor_set(gicp_evaluations, 7)}


def test_map_closures_rows_from_its_recorded_timings():
    from qcsa.diagnostics.runtime import MAP_CLOSURES_RUNTIME_COLUMNS, map_closures_rows

    table = map_closures_rows(closures_result(), mc_factor_sets(), MC_TIMED)
    assert tuple(table.columns) == (*RUNTIME_CSV_COLUMNS, *MAP_CLOSURES_RUNTIME_COLUMNS)
    assert table["policy"].tolist() == ["map_closures", "map_closures_gicp"]  # the factor files' order
    rows = table.set_index("policy")
    own, gicp = rows.loc["map_closures"], rows.loc["map_closures_gicp"]
    for row in (own, gicp):
        assert (row["descriptor"], row["queries"], row["keyframes"], row["local_maps"]) == ("map_closures", 7, 10, 5)
        assert (row["maps_ms_kf"], row["closures_ms_kf"]) == (1.5, 0.5)  # 15 ms and 5 ms over 10 keyframes
        assert np.isnan(row["overhead_ms_q"]) and np.isnan(row["verifier_ms_q"])
    # Without the gate: no registration; its cost is the front end's.
    assert (own["gicp_evaluations"], own["gicp_q"], own["gate_pairs"], own["gate_ms_kf"]) == (0, 0.0, 0, 0.0)
    assert np.isnan(own["gate_mean_ms"]) and own["cost_ms_kf"] == 2.0
    # Through the gate: the two closures' pairs (not the third timed pair), 2 evaluations x 40 ms over 10 keyframes.
    assert (gicp["gicp_evaluations"], gicp["gicp_q"], gicp["gate_pairs"]) == (2, pytest.approx(2 / 7), 2)
    assert (gicp["gate_mean_ms"], gicp["gate_median_ms"], gicp["align_mean_ms"]) == (40.0, 40.0, 15.0)
    assert gicp["gate_p95_ms"] == pytest.approx(49.0)  # 30 + 0.95 x 20
    assert gicp["gate_ms_kf"] == 8.0 and gicp["cost_ms_kf"] == 10.0


def test_map_closures_rows_refuse_other_counts_or_an_incomplete_gate_timing():
    from qcsa.diagnostics.runtime import map_closures_rows

    with pytest.raises(ValueError, match="counts 3 gate evaluations on s; its closures file has 2"):
        map_closures_rows(closures_result(), mc_factor_sets(gicp_evaluations=3), MC_TIMED)
    with pytest.raises(ValueError, match="timed from other proposals"):
        map_closures_rows(closures_result(), mc_factor_sets(), MC_TIMED.iloc[1:])
    # A sampled timing holding one of the two gated pairs: its cost is that pair's.
    sampled = map_closures_rows(closures_result(), mc_factor_sets(), MC_TIMED.iloc[1:], sample_pairs=2)
    assert sampled.set_index("policy").loc["map_closures_gicp", "gate_mean_ms"] == 50.0


def test_the_gate_timing_holds_map_closures_pairs_and_may_hold_none(tmp_path):
    path = tmp_path / "gate_timing.parquet"
    family = pd.DataFrame({"q": [5], "t": [0], "init_yaw": [0.1], "gate_ms": [3.0], "align_ms": [1.0]})
    empty = time_registrations(ListScans(10), np.zeros((0, 2), dtype=np.int64), np.zeros(0), GATE)
    write_gate_timing({"d1": family, "map_closures": empty}, "lib04", path)
    timed = read_gate_timing(path, "lib04", ["d1"], optional=["map_closures"])
    pd.testing.assert_frame_equal(timed["d1"], family)  # the family's integer pairs stay integers
    assert list(timed) == ["d1", "map_closures"] and timed["map_closures"].empty
    assert list(timed["map_closures"].columns) == list(family.columns)
    write_gate_timing({"d1": family, "map_closures": family.assign(q=7)}, "lib04", path)
    assert read_gate_timing(path, "lib04", ["d1"], optional=["map_closures"])["map_closures"]["q"].tolist() == [7]


def test_map_closures_rows_leave_the_families_rows_and_the_claims_unchanged(tmp_path):
    from qcsa.diagnostics.runtime import map_closures_rows
    from qcsa.report.runtime import MAP_CLOSURES_CAPTION

    caption = runtime_caption(aliasing_heavy_sequence(dataset_rows(), ["lib03"]), 3, 0.3, "CPU_x, 2 cores")
    mc = map_closures_rows(closures_result(), mc_factor_sets(), MC_TIMED)
    write_runtime_table(hand_rows(), tmp_path / "a.tex", tmp_path / "a.csv", caption)
    write_runtime_table(hand_rows(), tmp_path / "b.tex", tmp_path / "b.csv", caption + MAP_CLOSURES_CAPTION, mc)
    before, after = (tmp_path / "a.tex").read_text(), (tmp_path / "b.tex").read_text()
    # The families' tabular is unchanged; MapClosures' follows it inside the same table.
    assert after.split(r"\end{tabular}")[0].split(r"\label")[1] == before.split(r"\end{tabular}")[0].split(r"\label")[1]
    assert after.count(r"\begin{tabular}") == 2 and after.endswith("\\end{tabular}\n\\end{table}\n")
    assert r"MapClosures & 10 & 5 & 1.50 & 0.50 & 0.000 & 0 & -- & 2.00 \\" in after
    assert r"MapClosures+G-ICP & 10 & 5 & 1.50 & 0.50 & 0.286 & 2 & 40.0/40.0/49.0 & 10.00 \\" in after
    table_before, table_after = pd.read_csv(tmp_path / "a.csv"), pd.read_csv(tmp_path / "b.csv")
    pd.testing.assert_frame_equal(table_after.iloc[: len(table_before)][list(RUNTIME_CSV_COLUMNS)], table_before)
    assert table_after["policy"].tolist()[-2:] == ["map_closures", "map_closures_gicp"]
    assert (tmp_path / "b.csv").read_text().splitlines()[-1].split(",")[-6:] == ["10", "5", "1.5", "0.5", "8.0", "10.0"]
    assert claim_rows({"runtime": table_after}, runtime_claims()).equals(
        claim_rows({"runtime": table_before}, runtime_claims())
    )
