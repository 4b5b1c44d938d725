"""Same-budget selections (Table IV) on hand-made factor tables, and the table and figure writers."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from qcsa.admission.factors import FACTOR_COLUMNS, FactorSet
from qcsa.admission.same_budget import (
    SPARSE_TOP1_RULES,
    factor_budget,
    rank_by_fitness,
    rank_by_score,
    run_balanced,
    seqslam_cut,
    sparse_top1,
)
from qcsa.config import DiagnosticsConfig, validate_subset
from qcsa.metrics.counts import FactorCounts, MeasurementCheck
from qcsa.metrics.record import MetricsRecord
from qcsa.report.lib_sparse import lib_sparse_rows
from qcsa.report.same_budget import (
    SAME_BUDGET_COLUMNS,
    SAME_BUDGET_CSV_COLUMNS,
    budget_shortfalls,
    descriptor_budgets,
    plot_same_budget_ate_max,
    same_budget_caption,
    same_budget_rows,
)
from qcsa.report.tables import write_table
from tests.metric_records import record

SEQUENCES = ["b", "a", "c"]  # deliberately not alphabetical: ties follow this order


def factor_table(rows: list[tuple[str, int, int, float, float, float]]) -> pd.DataFrame:
    """FACTOR_COLUMNS rows from (seq, q, t, score, fitness, inlier_rmse); the rest filled with plain values."""
    table = pd.DataFrame(rows, columns=["seq", "q", "t", "score", "fitness", "inlier_rmse"])
    table = table.astype({"q": np.int64, "t": np.int64})
    n = len(table)
    table["rank"], table["yaw"], table["segment_id"], table["role"] = 1, 0.0, -1, "top1"
    table["passed"] = True
    for column in ("meas_x", "meas_y", "meas_yaw", "ref_x", "ref_y", "ref_yaw", "error_m", "error_deg"):
        table[column] = np.arange(n, dtype=np.float64)  # distinct per row, to check rows travel whole
    table["c_q"], table["c_t"] = table["q"], table["t"]
    table["reference_positive"] = table["q"] % 2 == 0
    return table[list(FACTOR_COLUMNS)]


def counters(sequences=SEQUENCES) -> pd.DataFrame:
    per_sequence = [100, 80, 60][: len(sequences)]
    return pd.DataFrame({"seq": sequences, "n_query_groups": per_sequence, "n_gate_evaluations": per_sequence})


HAND = factor_table(
    [
        # seq, q, t, score, fitness, rmse
        ("a", 40, 2, 0.10, 0.90, 0.10),
        ("a", 41, 3, 0.30, 0.95, 0.12),
        ("a", 42, 4, 0.30, 0.95, 0.08),  # fitness tie with a/41: lower RMSE first
        ("a", 43, 5, 0.50, 0.80, 0.05),
        ("a", 44, 6, 0.60, 0.75, 0.05),
        ("b", 50, 9, 0.30, 0.70, 0.14),  # score tie with a/41, a/42: sequence b comes first
        ("b", 30, 1, 0.20, 0.99, 0.10),
        ("c", 70, 7, 0.30, 0.95, 0.08),  # fitness and RMSE tie with a/42: score, then sequence a before c
    ]
)


def keys(table: pd.DataFrame) -> list[tuple[str, int]]:
    return list(zip(table["seq"], table["q"].astype(int)))


def test_score_rule_is_a_global_top_k_with_sequence_order_ties():
    ranked = rank_by_score(HAND, len(HAND), SEQUENCES)
    assert keys(ranked) == [("a", 40), ("b", 30), ("b", 50), ("a", 41), ("a", 42), ("c", 70), ("a", 43), ("a", 44)]
    assert keys(rank_by_score(HAND, 3, SEQUENCES)) == [("a", 40), ("b", 30), ("b", 50)]


def test_fitness_rule_breaks_ties_by_rmse_then_score_then_sequence():
    ranked = rank_by_fitness(HAND, len(HAND), SEQUENCES)
    assert keys(ranked) == [("b", 30), ("a", 42), ("c", 70), ("a", 41), ("a", 40), ("a", 43), ("a", 44), ("b", 50)]


def test_run_balanced_interleaves_sequences_by_score_rank():
    ranked = run_balanced(HAND, len(HAND), SEQUENCES)
    # Round 1: the best of every run, by score: a/40 (0.1), b/30 (0.2), c/70 (0.3); round 2: b/50 and a/41
    # tie at 0.3 -> sequence b first; then a alone.
    assert keys(ranked) == [("a", 40), ("b", 30), ("c", 70), ("b", 50), ("a", 41), ("a", 42), ("a", 43), ("a", 44)]
    first_round = keys(run_balanced(HAND, 3, SEQUENCES))
    assert sorted(s for s, _ in first_round) == ["a", "b", "c"]
    # The score rule would spend the same 3 factors on two runs only.
    assert sorted({s for s, _ in keys(rank_by_score(HAND, 3, SEQUENCES))}) == ["a", "b"]


def test_every_rule_meets_the_budget_exactly_or_keeps_all_candidates():
    top1 = FactorSet(HAND, counters())
    for policy in SPARSE_TOP1_RULES:
        for budget in range(len(HAND) + 3):
            selection = sparse_top1(top1, budget, policy)
            kept = selection.factor_set.factors
            assert len(kept) == min(budget, len(HAND))
            assert selection.short == (budget > len(HAND))
            assert not kept.duplicated(["seq", "q", "t"]).any()
    with pytest.raises(ValueError, match="unknown sparse Top1 policy"):
        sparse_top1(top1, 3, "top1_random")
    with pytest.raises(ValueError, match="non-negative"):
        sparse_top1(top1, -1, "top1_score")


def test_sparse_rows_reuse_top1_gated_pairs_and_counters():
    top1 = FactorSet(HAND, counters())
    for policy in SPARSE_TOP1_RULES:
        kept = sparse_top1(top1, 5, policy).factor_set
        # Every kept factor is one of Top1's gated factors, unchanged (measurement and reference columns).
        merged = kept.factors.merge(HAND, on=["seq", "q", "t"], suffixes=("", "_top1"))
        assert len(merged) == len(kept.factors)
        for column in ("meas_x", "meas_yaw", "fitness", "error_m", "reference_positive"):
            assert (merged[column] == merged[f"{column}_top1"]).all()
        # Nothing new was registered: the gate evaluations are Top1's.
        pd.testing.assert_frame_equal(kept.counters, top1.counters)
        assert keys(kept.factors) == sorted(keys(kept.factors), key=lambda k: (SEQUENCES.index(k[0]), k[1]))
    failing = HAND.copy()
    failing.loc[0, "passed"] = False
    with pytest.raises(ValueError, match="passed"):
        sparse_top1(FactorSet(failing, counters()), 3, "top1_score")


def test_budget_is_qcsa_factor_count_and_selection_round_trips(tmp_path):
    qcsa = FactorSet(HAND.iloc[:3], counters())
    assert factor_budget(qcsa) == 3
    path = tmp_path / "factors.parquet"
    sparse_top1(FactorSet(HAND, counters()), factor_budget(qcsa), "top1_fitness").factor_set.save(path)
    loaded = FactorSet.load(path)
    assert keys(loaded.factors) == [("b", 30), ("a", 42), ("c", 70)]


def test_seqslam_cut_ranks_by_seqslam_score_and_refuses_bad_input():
    gated = FactorSet(HAND, counters())
    selection = seqslam_cut(gated, 4)
    assert sorted(keys(selection.factor_set.factors)) == sorted(keys(rank_by_score(HAND, 4, SEQUENCES)))
    assert len(seqslam_cut(gated, 100).factor_set.factors) == len(HAND) and seqslam_cut(gated, 100).short
    duplicated = pd.concat([HAND, HAND.iloc[:1]], ignore_index=True)
    with pytest.raises(ValueError, match="unique"):
        seqslam_cut(FactorSet(duplicated, counters()), 3)
    unknown = HAND.copy()
    unknown.loc[0, "seq"] = "z"
    with pytest.raises(ValueError, match="sequence order"):
        seqslam_cut(FactorSet(unknown, counters()), 3)


# --------------------------------------------------------------------------- Table IV


def metrics_of(policy: str, descriptor: str, n_factors: int, tp: int, fp: int, ate: list[float],
               gate_evaluations: int = 200) -> MetricsRecord:  # fmt: skip
    counts = FactorCounts(n_factors, tp, fp, n_positive=50, n_query_groups=200, n_gate_evaluations=gate_evaluations)
    return record(policy, descriptor, counts, MeasurementCheck(tp, 0), ate)


def table_inputs(seqslam_factors: int = 10) -> tuple[dict, MetricsRecord]:
    metrics = {}
    for descriptor, budget in (("d1", 10), ("d2", 6)):
        metrics[("top1_score", descriptor)] = metrics_of("top1_score", descriptor, budget, 4, 6, [0.5, 2.0])
        metrics[("top1_fitness", descriptor)] = metrics_of("top1_fitness", descriptor, budget, 8, 2, [0.6, 3.0])
        metrics[("top1_run_balanced", descriptor)] = metrics_of(
            "top1_run_balanced", descriptor, budget, 6, 4, [0.5, 2.5]
        )
        seqslam_budget = min(budget, seqslam_factors) if descriptor == "d1" else budget
        metrics[("seqslam", descriptor)] = metrics_of("seqslam", descriptor, seqslam_budget, 4, 5, [0.3, 0.9], 150)
        metrics[("qcsa", descriptor)] = metrics_of("qcsa", descriptor, budget, 7, 3, [0.2, 0.7], 90)
    return metrics, record("odometry", None, None, None, [0.2, 0.2, 0.0, 2.2, 0.4, 0.6])


POLICIES = ["top1_score", "top1_fitness", "top1_run_balanced", "seqslam", "qcsa"]


def test_table_rows_pool_counts_over_families_like_table_one():
    metrics, odometry = table_inputs()
    descriptor_rows = lib_sparse_rows(list(metrics.values()), odometry)
    assert descriptor_budgets(descriptor_rows) == {"d1": 10, "d2": 6}
    assert budget_shortfalls(descriptor_rows, POLICIES) == []
    rows = same_budget_rows(descriptor_rows, POLICIES)
    assert list(rows.columns) == list(SAME_BUDGET_CSV_COLUMNS)
    assert rows["method"].tolist() == [
        "Odometry only", "Top1+G-ICP score", "Top1+G-ICP fitness", "Top1+G-ICP run-balanced", "SeqSLAM", "QCSA",
    ]  # fmt: skip
    odometry_row, fitness, seqslam, qcsa = rows.iloc[0], rows.iloc[2], rows.iloc[4], rows.iloc[5]
    assert odometry_row["gicp_q"] == 0.0 and odometry_row["factors"] == 0 and np.isnan(odometry_row["P"])
    assert (odometry_row["ate_mean"], odometry_row["ate_max"]) == (pytest.approx(0.6), 2.2)
    assert (rows["factors"].iloc[1:] == 16).all() and (rows["budget"].iloc[1:] == 16).all()
    assert fitness["P"] == pytest.approx(16 / 20) and fitness["FA_1k"] == pytest.approx(1000 * 4 / 400)
    assert seqslam["gicp_q"] == pytest.approx(300 / 400) and qcsa["gicp_q"] == pytest.approx(180 / 400)
    # ATE mean: the mean of the families' mean ATE; max: the worst sequence of any family.
    assert qcsa["ate_mean"] == pytest.approx(0.45) and qcsa["ate_max"] == pytest.approx(0.7)


def test_table_lists_shortfalls_refuses_excess_and_writes_outputs(tmp_path):
    metrics, odometry = table_inputs(seqslam_factors=7)
    descriptor_rows = lib_sparse_rows(list(metrics.values()), odometry)
    shortfalls = budget_shortfalls(descriptor_rows, POLICIES)
    assert [(s.policy, s.descriptor, s.factors, s.budget) for s in shortfalls] == [("seqslam", "d1", 7, 10)]
    diagnostics = validate_subset(DiagnosticsConfig, {"harmful_error_m": 1.0, "harmful_error_deg": 10.0})
    caption = same_budget_caption(descriptor_budgets(descriptor_rows), shortfalls, 0.3, diagnostics)
    assert "d1 10, d2 6; 16 in total" in caption and "SeqSLAM on d1 7 of 10" in caption
    assert "at least 1\\,m or 10$^\\circ$" in caption
    assert "$\\delta=0.3$" in caption
    rows = same_budget_rows(descriptor_rows, POLICIES)
    tex, csv, png = tmp_path / "t.tex", tmp_path / "t.csv", tmp_path / "f.png"
    write_table(rows.iloc[:1], SAME_BUDGET_COLUMNS, tex, csv, caption, "tab:same_budget", rows.iloc[1:])
    text = tex.read_text()
    assert "Odometry only & -- & -- & -- & 0.000 & 0.600 & 2.200 & 0 & --" in text
    assert text.index("Odometry only") < text.index("\\midrule\nTop1+G-ICP score")
    assert pd.read_csv(csv)["method"].tolist() == rows["method"].tolist()
    plot_same_budget_ate_max(rows, descriptor_rows, png)
    assert png.stat().st_size > 1000
    metrics[("top1_score", "d2")] = metrics_of("top1_score", "d2", 7, 4, 6, [0.5, 2.0])
    with pytest.raises(ValueError, match="exceed the budget"):
        budget_shortfalls(lib_sparse_rows(list(metrics.values()), odometry), POLICIES)
    del metrics[("qcsa", "d1")], metrics[("qcsa", "d2")]
    with pytest.raises(ValueError, match="qcsa metrics"):
        descriptor_budgets(lib_sparse_rows(list(metrics.values()), odometry))
