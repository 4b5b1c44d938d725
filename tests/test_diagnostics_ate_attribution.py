"""ATE attribution and harm counts on hand-built graphs and factor rows.

The graph: a corridor driven 20 m out, turned around 1 m to the side and driven back, with a yaw bias in the
odometry (3.1 m ATE); true loop factors tie the return leg to the outgoing one with exact measurements.
"""

import numpy as np
import pandas as pd
import pytest

from qcsa.config import DiagnosticsConfig, LabelsConfig, PgoConfig
from qcsa.diagnostics.ate_attribution import (
    attribute_ate,
    measurement_error_score,
    read_attribution,
    worst_factor_order,
    write_attribution,
)
from qcsa.metrics.factor_quality import harmful
from qcsa.metrics.harm import HarmCounts, harm_counts
from qcsa.metrics.trajectory import ate_xy_rmse
from qcsa.pgo.graph import optimize_pose_graph
from qcsa.poses import relative_pose_error, se2_integrate, se2_relative
from qcsa.report.ate_attribution import ate_attribution_rows

PAPER = PgoConfig(odometry_sigma=[0.05, 2.0], loop_sigma=[0.10, 5.0], max_evaluations=30)
DIAGNOSTICS = DiagnosticsConfig(
    harmful_error_m=1.0, harmful_error_deg=10.0, near_miss_m=2.0, removal_counts=[1, 3, 10],
    converged_max_evaluations=1000,
)  # fmt: skip
LABELS = LabelsConfig(
    loop_max_distance_m=0.5, loop_max_rotation_deg=12.0, loop_min_time_gap_s=30.0, loop_min_path_gap_m=3.0,
    cluster_size_m=0.25, overlap_min_pairs=5, overlap_max_gap=2, hard_negative_min_cluster_gap=1,
)  # fmt: skip

STEPS = np.array([[1.0, 0.0, 0.0]] * 20 + [[1.0, 0.0, np.pi / 2]] * 2 + [[1.0, 0.0, 0.0]] * 20)
REFERENCE = se2_integrate(np.zeros(3), STEPS)
ODOMETRY = se2_integrate(REFERENCE[0], STEPS + [0.0, 0.0, 0.02])
TRUE_PAIRS = np.array([[q, 42 - q] for q in range(24, 43, 3)])  # keyframe 42 - q lies 1 m beside q
PLANTED_PAIR = (32, 10)  # a true place pair whose measurement is 2 m off along the corridor


def _factors(pairs, measurements):
    """Factor rows (the columns the attribution reads) of (M, 2) pairs and (M, 3) measurements."""
    pairs, measurements = np.asarray(pairs).reshape(-1, 2), np.asarray(measurements, dtype=float).reshape(-1, 3)
    reference = se2_relative(REFERENCE[pairs[:, 0]], REFERENCE[pairs[:, 1]])
    error_m, error_deg = relative_pose_error(measurements, reference)
    return pd.DataFrame(
        {
            "q": pairs[:, 0], "t": pairs[:, 1], "meas_x": measurements[:, 0], "meas_y": measurements[:, 1],
            "meas_yaw": measurements[:, 2], "error_m": error_m, "error_deg": error_deg,
            "reference_positive": True,
        }
    )  # fmt: skip


def _exact(pairs):
    pairs = np.asarray(pairs).reshape(-1, 2)
    return se2_relative(REFERENCE[pairs[:, 0]], REFERENCE[pairs[:, 1]])


def _ate(factors, config=PAPER):
    pairs = factors[["q", "t"]].to_numpy()
    result = optimize_pose_graph(
        ODOMETRY, pairs, factors[["meas_x", "meas_y", "meas_yaw"]].to_numpy(), anchor=REFERENCE[0], config=config
    )
    return ate_xy_rmse(REFERENCE[:, :2], result.poses[:, :2]), result


def _attribute(factors, diagnostics=DIAGNOSTICS):
    return attribute_ate("corridor", factors, ODOMETRY, REFERENCE, pgo=PAPER, diagnostics=diagnostics, labels=LABELS)


@pytest.fixture(scope="module")
def planted():
    """The true factors with the planted one in the middle of the table."""
    true = _factors(TRUE_PAIRS, _exact(TRUE_PAIRS))
    bad = _factors([PLANTED_PAIR], _exact([PLANTED_PAIR]) + [2.0, 0.0, 0.0])
    return true, pd.concat([true.iloc[:3], bad, true.iloc[3:]], ignore_index=True)


def test_removing_the_worst_factor_restores_the_true_only_graph(planted):
    true, factors = planted
    true_only_ate, _ = _ate(true)
    record = _attribute(factors)
    assert record.ate_all_m > true_only_ate + 0.1  # the planted factor does damage
    assert record.ate_minus_m[1] == true_only_ate  # the same graph, bit for bit
    assert record.ate_harmful_removed_m == true_only_ate
    assert record.harm.n_harmful == 1 and record.harm.n_factors == len(factors)
    worst = record.worst_factors[0]
    assert (worst.q, worst.t) == PLANTED_PAIR and worst.error_m == pytest.approx(2.0)
    # removing more than the run has leaves the odometry-only graph
    odometry_ate = ate_xy_rmse(REFERENCE[:, :2], ODOMETRY[:, :2])
    assert record.ate_minus_m[10] == record.ate_odometry_m == pytest.approx(odometry_ate)
    assert len(record.worst_factors) == len(factors)  # max(k) = 10 > 8 factors: all of them, worst first
    removed = {(f.q, f.t) for f in record.worst_factors[:3]}
    kept = factors[[(q, t) not in removed for q, t in zip(factors["q"], factors["t"])]]
    assert len(kept) == len(factors) - 3 and record.ate_minus_m[3] == _ate(kept)[0]
    assert not record.budget_exhausted and record.converged and record.ate_converged_m == record.ate_all_m


def test_ranking_combines_translation_and_rotation_at_the_loop_tolerance_rate():
    rows = pd.DataFrame(
        {
            "error_m": [0.30, 0.00, 0.45, 2.00, 0.00, 0.30],
            "error_deg": [0.0, 12.0, 1.0, 0.0, 180.0, 0.0],
        }
    )
    # 0.5 m per 12 deg: scores 0.3, 0.5, 0.4917, 2.0, 7.5, 0.3 m
    np.testing.assert_allclose(measurement_error_score(rows, LABELS), [0.3, 0.5, 0.45 + 0.5 / 12, 2.0, 7.5, 0.3])
    assert worst_factor_order(rows, LABELS).tolist() == [4, 3, 1, 2, 0, 5]  # ties (0 and 5) in table order


# A look-alike mess: three factors with measurements metres and radians off, which LM needs > 100
# evaluations to settle.
WRONG_PAIRS = [[23, 3], [26, 3], [38, 17]]
WRONG_MEASUREMENTS = [[15.6, 0.3, -3.8], [13.4, -1.6, -3.0], [-18.1, 11.0, -3.6]]


def test_the_converged_run_uses_the_larger_budget():
    factors = pd.concat(
        [_factors(TRUE_PAIRS, _exact(TRUE_PAIRS)), _factors(WRONG_PAIRS, WRONG_MEASUREMENTS)], ignore_index=True
    )
    record = _attribute(factors)
    capped_ate, capped = _ate(factors)
    converged_ate, converged = _ate(factors, PAPER.model_copy(update={"max_evaluations": 1000}))
    assert capped.budget_exhausted and record.budget_exhausted and record.evaluations == 30
    assert record.ate_all_m == capped_ate
    assert record.converged and record.converged_evaluations == converged.evaluations > 30
    assert record.ate_converged_m == converged_ate != capped_ate
    assert record.harm.n_harmful == 3
    short = DIAGNOSTICS.model_copy(update={"converged_max_evaluations": 40})
    assert not _attribute(factors, short).converged


def test_csv_round_trip(planted, tmp_path):
    _, factors = planted
    records = [_attribute(factors), _attribute(factors.iloc[:0])]
    write_attribution(records, tmp_path / "run.csv")
    table = read_attribution(tmp_path / "run.csv", DIAGNOSTICS.removal_counts)
    assert table["seq"].tolist() == ["corridor", "corridor"]
    assert table["ate_minus_1_m"].iloc[0] == pytest.approx(records[0].ate_minus_m[1])
    assert table["worst_factors"].iloc[0].split()[0] == "32-10:2.000m/0.0deg/T"
    assert table["worst_factors"].iloc[1] == "" and table["n_factors"].tolist() == [8, 0]
    assert table["budget_exhausted"].dtype == bool
    with pytest.raises(ValueError, match="ate_minus_5_m"):
        read_attribution(tmp_path / "run.csv", [5])


def test_harm_counts_on_hand_rows():
    rows = pd.DataFrame(
        {
            "error_m": [0.05, 0.10, 2.02, 0.60, 0.05, 0.49],
            "error_deg": [1.0, 2.0, 0.5, 3.0, 10.0, 12.0],
        }
    )
    # harmful: >= 1 m or >= 10 deg (rows 2, 4, 5); correct: < 0.5 m and <= 12 deg (rows 0, 1, 4, 5)
    counts = harm_counts(rows, DIAGNOSTICS, LABELS)
    assert counts == HarmCounts(n_factors=6, n_harmful=3, n_correct_measurement=4)
    assert counts.measurement_precision == pytest.approx(4 / 6)
    pooled = counts + harm_counts(rows.iloc[:2], DIAGNOSTICS, LABELS)
    assert pooled == HarmCounts(8, 3, 6) and pooled.measurement_precision == pytest.approx(6 / 8)  # ratio of sums
    assert np.isnan(HarmCounts(0, 0, 0).measurement_precision)
    assert counts.as_dict() == {"n_harmful": 3, "n_correct_measurement": 4, "measurement_precision": 4 / 6}


def test_summary_picks_each_familys_worst_sequence_and_the_pooled_worst_run():
    def run(ate_all, harmful, capped):
        return pd.DataFrame(
            {
                "seq": ["a", "b"], "n_factors": [10, 20], "n_harmful": harmful, "ate_odometry_m": [1.0, 1.5],
                "ate_all_m": ate_all, "ate_minus_1_m": [0.5, 0.6], "ate_harmful_removed_m": [0.1, 0.2],
                "ate_converged_m": ate_all, "budget_exhausted": capped, "converged": [True, True],
                "worst_factors": ["1-0:2.000m/0.0deg/F", ""],
            }
        )  # fmt: skip

    runs = {
        ("qcsa", "scan_context_pp"): run([0.3, 2.0], [0, 2], [False, True]),
        ("qcsa", "ndt_map_code"): run([4.0, 1.0], [3, 1], [False, False]),
    }
    rows, pooled = ate_attribution_rows(runs, [1])
    assert rows["seq"].tolist() == ["b", "a"] and rows["ate_all"].tolist() == [2.0, 4.0]
    assert rows["harmful_cell"].tolist() == ["2/2", "3/4"] and rows["cap_cell"].tolist() == ["1/2", "0/2"]
    assert pooled["family"].tolist() == ["all (NDT-MC)"] and pooled["seq"].tolist() == ["a"]
    assert pooled["harmful_cell"].tolist() == ["3/6"] and pooled["cap_cell"].tolist() == ["1/4"]
    assert pooled["factors_family"].tolist() == [60]


def test_every_field_is_the_graph_optimised_from_scratch(planted):
    """Graphs the attribution shares (same rows, or converged under a smaller cap) against each one built anew."""
    from qcsa.pgo.graph import _cached_odometry_graph

    _, factors = planted
    messy = pd.concat([factors, _factors(WRONG_PAIRS, WRONG_MEASUREMENTS)], ignore_index=True)
    for table in (factors, messy, factors.iloc[:1], factors.iloc[:0]):
        record = _attribute(table)
        order = worst_factor_order(table, LABELS)
        _cached_odometry_graph.cache_clear()
        converged_ate, converged = _ate(table, PAPER.model_copy(update={"max_evaluations": 1000}))
        assert (record.ate_converged_m, record.converged_evaluations) == (converged_ate, converged.evaluations)
        assert record.converged == (not converged.budget_exhausted)
        assert record.ate_all_m == _ate(table)[0] and record.evaluations == _ate(table)[1].evaluations
        assert record.ate_odometry_m == _ate(table.iloc[:0])[0]
        for k in DIAGNOSTICS.removal_counts:
            assert record.ate_minus_m[k] == _ate(table.drop(index=table.index[order[:k]]))[0]
        bad = harmful(table, DIAGNOSTICS.harmful_error_m, DIAGNOSTICS.harmful_error_deg)
        assert record.ate_harmful_removed_m == _ate(table[~bad])[0]
