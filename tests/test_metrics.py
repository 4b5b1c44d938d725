"""Metrics on hand-made factor sets with hand-computed values, and ATE against evo."""

from __future__ import annotations

import numpy as np
import pytest
from evo.core import metrics as evo_metrics
from evo.core.trajectory import PoseTrajectory3D

from qcsa.labels import ReferenceLabels
from qcsa.metrics.counts import FactorCounts, factor_cluster_pairs, factor_counts, factor_is_true, hard_negative_counts
from qcsa.metrics.trajectory import ate_summary, ate_xy_rmse, max_xy_error
from qcsa.poses import yaw_to_quaternion


@pytest.fixture()
def labels() -> ReferenceLabels:
    """12 keyframes in 6 clusters (two each); positive cluster pairs (4, 0), (5, 1), (5, 2)."""
    positive = np.array([[4, 0], [5, 1], [5, 2]])
    return ReferenceLabels(
        cluster_id=np.repeat(np.arange(6), 2),
        loop_pairs=np.array([[8, 0], [10, 2], [11, 4]]),
        positive_cluster_pairs=positive,
        segment_id=np.array([0, 0, 0]),
        segment_direction=np.array([1], dtype=np.int8),
    )


def test_precision_recall_fa_hand_computed(labels):
    # Factor -> cluster pair: (8,0)->(4,0) TP, (9,1)->(4,0) the same TP again, (10,2)->(5,1) TP,
    # (11,6)->(5,3) FP, (7,0)->(3,0) FP, (6,1)->(3,0) the same FP again.
    factors = np.array([[8, 0], [9, 1], [10, 2], [11, 6], [7, 0], [6, 1]])
    clusters = factor_cluster_pairs(labels, factors)
    np.testing.assert_array_equal(clusters, [[4, 0], [4, 0], [5, 1], [5, 3], [3, 0], [3, 0]])
    np.testing.assert_array_equal(factor_is_true(labels, factors), [True, True, True, False, False, False])
    counts = factor_counts(labels, factors, n_query_groups=400, n_gate_evaluations=10)
    assert counts == FactorCounts(
        n_factors=6, tp=2, fp=2, n_positive=3, n_query_groups=400, n_gate_evaluations=10
    )
    assert counts.accepted == 4
    assert counts.precision == pytest.approx(2 / 4)
    assert counts.recall == pytest.approx(2 / 3)
    assert counts.fa_per_1k == pytest.approx(1000 * 2 / 400)  # 5.0
    assert counts.accepted_per_query == pytest.approx(4 / 400)
    assert counts.gicp_per_query == pytest.approx(10 / 400)


def test_cluster_pairs_are_unordered(labels):
    assert factor_is_true(labels, np.array([[0, 8]])).tolist() == [True]
    counts = factor_counts(labels, np.array([[8, 0], [1, 9]]), n_query_groups=2, n_gate_evaluations=2)
    assert (counts.tp, counts.fp) == (1, 0)


def test_pooling_sums_counts_and_takes_ratios_of_sums(labels):
    a = factor_counts(labels, np.array([[8, 0], [11, 6]]), n_query_groups=100, n_gate_evaluations=100)
    b = factor_counts(labels, np.array([[10, 2]]), n_query_groups=300, n_gate_evaluations=150)
    pooled = a + b
    assert pooled == FactorCounts(
        n_factors=3, tp=2, fp=1, n_positive=6, n_query_groups=400, n_gate_evaluations=250
    )
    assert pooled.precision == pytest.approx(2 / 3)
    assert pooled.recall == pytest.approx(2 / 6)
    assert pooled.fa_per_1k == pytest.approx(2.5)
    assert pooled.gicp_per_query == pytest.approx(0.625)


def test_no_factors_gives_nan_precision_and_zero_rates(labels):
    counts = factor_counts(labels, np.zeros((0, 2), dtype=np.int64), n_query_groups=50, n_gate_evaluations=0)
    assert np.isnan(counts.precision)
    assert counts.recall == 0.0 and counts.fa_per_1k == 0.0 and counts.gicp_per_query == 0.0
    assert np.isnan(FactorCounts(0, 0, 0, 0, 0, 0).fa_per_1k)
    with pytest.raises(ValueError, match="out of range"):
        factor_counts(labels, np.array([[12, 0]]), n_query_groups=1, n_gate_evaluations=1)
    with pytest.raises(ValueError, match="integer"):
        factor_counts(labels, np.array([[1.0, 0.0]]), n_query_groups=1, n_gate_evaluations=1)


def test_hard_negative_acceptance_hand_computed():
    is_hard_negative = np.array([[True, True, False, True], [False, True, True, False]])
    accepted = np.array([[True, False, True, False], [True, True, False, False]])
    counts = hard_negative_counts(is_hard_negative, accepted)
    assert (counts.n_hard_negative, counts.n_accepted) == (5, 2)
    assert counts.rate == pytest.approx(0.4)
    assert (counts + hard_negative_counts([True], [True])).rate == pytest.approx(3 / 6)
    assert np.isnan(hard_negative_counts([False], [True]).rate)
    with pytest.raises(ValueError, match="shape"):
        hard_negative_counts([True, False], [True])


def _evo_trajectory(poses: np.ndarray) -> PoseTrajectory3D:
    """SE(2) poses embedded as evo trajectories: xyz = (x, y, 0), quaternion about +z, index time stamps."""
    xyz = np.column_stack([poses[:, :2], np.zeros(len(poses))])
    return PoseTrajectory3D(
        positions_xyz=xyz,
        orientations_quat_wxyz=yaw_to_quaternion(poses[:, 2]),
        timestamps=np.arange(len(poses), dtype=float),
    )


@pytest.mark.parametrize("seed", range(5))
def test_ate_equals_evo_ape_translation_rmse(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(20, 400))
    reference = np.column_stack([np.cumsum(rng.normal(0, 1, (n, 2)), axis=0), rng.uniform(-np.pi, np.pi, n)])
    drift = np.column_stack([np.cumsum(rng.normal(0, 0.1, (n, 2)), axis=0), rng.normal(0, 0.1, n)])
    estimate = reference + drift
    estimate[0] = reference[0]  # both start at the reference's first pose, as the pose graph guarantees
    ape = evo_metrics.APE(evo_metrics.PoseRelation.translation_part)
    ape.process_data((_evo_trajectory(reference), _evo_trajectory(estimate)))
    evo_rmse = ape.get_statistic(evo_metrics.StatisticsType.rmse)
    evo_max = ape.get_statistic(evo_metrics.StatisticsType.max)
    assert ate_xy_rmse(reference[:, :2], estimate[:, :2]) == pytest.approx(evo_rmse, rel=1e-12)
    assert max_xy_error(reference[:, :2], estimate[:, :2]) == pytest.approx(evo_max, rel=1e-12)


def test_ate_summary_and_bad_trajectories():
    assert ate_summary(np.array([0.2, 0.5, 0.1])) == pytest.approx((0.8 / 3, 0.5))
    with pytest.raises(ValueError, match="non-empty"):
        ate_summary(np.array([]))
    with pytest.raises(ValueError, match="differ in shape"):
        ate_xy_rmse(np.zeros((3, 2)), np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"\(N, 2\)"):
        ate_xy_rmse(np.zeros((3, 3)), np.zeros((3, 3)))


# --------------------------------------------------------------------------- records and table jobs


def test_aggregate_sums_counts_and_takes_mean_of_means_and_worst_sequence():
    from qcsa.metrics.counts import MeasurementCheck
    from qcsa.metrics.record import MetricsRecord, SequenceMetrics, aggregate, by_policy

    def seq(tp, fp, ate):
        return SequenceMetrics(FactorCounts(tp + fp, tp, fp, 4, 10, 10), MeasurementCheck(tp, 1), ate, ate)

    d1 = MetricsRecord("qcsa", "d1", {"s1": seq(2, 1, 0.1), "s2": seq(1, 0, 0.5)})
    d2 = MetricsRecord("qcsa", "d2", {"s1": seq(0, 3, 1.0), "s2": seq(0, 0, 2.0)})
    assert d1.pooled.counts == FactorCounts(4, 3, 1, 8, 20, 20) and d1.pooled.check == MeasurementCheck(3, 2)
    assert (d1.pooled.ate_mean_m, d1.pooled.ate_max_m) == (pytest.approx(0.3), 0.5)
    total = aggregate([d1.pooled, d2.pooled])
    assert (total.counts.tp, total.counts.fp, total.counts.n_query_groups) == (3, 4, 40)
    assert (total.ate_mean_m, total.ate_max_m) == (pytest.approx((0.3 + 1.5) / 2), 2.0)
    # A record listed twice (a sweep row equal to the main policy) is grouped once.
    assert by_policy([d1, d2, d1]) == {"qcsa": [d1, d2]}


def test_keyed_undoes_expand_order():
    from qcsa.rule_inputs import keyed

    paths = [f"{d}/{s}" for d in ("a", "b") for s in ("x", "y", "z")]
    assert keyed(paths, ["a", "b"], ["x", "y", "z"])[("b", "x")] == "b/x"
    assert keyed(["a.json", "b.json"], ["a", "b"]) == {"a": "a.json", "b": "b.json"}
    with pytest.raises(ValueError, match="5 input paths for 6"):
        keyed(paths[:5], ["a", "b"], ["x", "y", "z"])


def test_no_table_job_imports_the_pose_graph_optimiser():
    from pathlib import Path

    from qcsa.provenance import PACKAGE_DIR, dependency_files

    folder = Path(__file__).parents[1] / "workflow" / "scripts"
    paper_tables = ["dataset", "retrieval", "lib_sparse", "icp_dependence", "qcs_sensitivity", "same_budget",
                    "qcs_ablation"]  # fmt: skip
    for name in paper_tables:
        assert PACKAGE_DIR / "pgo" / "graph.py" not in dependency_files(folder / f"{name}_table.py"), name
    assert PACKAGE_DIR / "pgo" / "graph.py" in dependency_files(folder / "pgo.py")
