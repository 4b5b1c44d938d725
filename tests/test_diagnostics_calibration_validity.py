"""Calibration validity: held-out trigger counts, query kinds and the finite-sample band."""

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from qcsa.calibration import FoldCalibration, LlrMap, conformal_rank
from qcsa.diagnostics.calibration_validity import (
    POOLED,
    beta_binomial_pmf,
    central_interval,
    fold_rows,
    held_out_statistics,
    query_kinds,
    trigger_count_pmf,
    validity_table,
)
from qcsa.labels import OverlapClass
from qcsa.segments import best_segments, path_scores, segment_paths

HN, AMB, OVL, NONE = OverlapClass.HARD_NEGATIVE, OverlapClass.AMBIGUOUS, OverlapClass.OVERLAP, -1


def _fold(maxima, valid=True, test_seq="s1") -> FoldCalibration:
    grid = np.array([0.0, 1.0])
    llr_map = LlrMap(grid, np.zeros(2), np.zeros(2), np.zeros(2), 10, 10, valid=valid)
    maxima = np.sort(np.asarray(maxima, dtype=np.float64))
    return FoldCalibration(test_seq, ("s0",), (1, 2), llr_map, llr_map, maxima, np.zeros(0), ())


def _hand_queries():
    """Six queries, (N, M=2, S=1, n_max=1) path scores and classes; -inf / -1 where a path does not exist."""
    scores = np.full((6, 2, 1, 1), -np.inf)
    classes = np.full((6, 2, 1, 1), NONE, dtype=np.int8)
    for q, paths in enumerate(
        [
            [(6.9, HN), (3.0, HN)],  # clear hard negative, Z 6.9
            [(7.0, HN)],  # clear hard negative, Z 7.0 (exactly a_0.3)
            [(2.0, HN), (8.0, OVL)],  # positive, Z 8; its hard-negative maximum 2
            [(9.0, AMB), (1.0, HN)],  # ambiguous, Z 9; hard-negative maximum 1
            [],  # no path
            [(10.0, HN)],  # clear hard negative, Z 10
        ]
    ):
        for m, (value, label) in enumerate(paths):
            scores[q, m, 0, 0], classes[q, m, 0, 0] = value, label
    return scores, classes


def test_query_kinds_from_path_classes():
    _, classes = _hand_queries()
    assert query_kinds(classes).tolist() == [
        "hard_negative", "hard_negative", "positive", "ambiguous", "no_path", "hard_negative"
    ]  # fmt: skip


def test_trigger_counts_of_a_hand_made_fold():
    scores, classes = _hand_queries()
    fold = _fold(np.arange(1.0, 10.0))  # n_cal 9: a_0.3 = Z_(7) = 7, a_0.5 = Z_(5) = 5, a_0.05: r = 10 > 9
    rows = {r["delta"]: r for r in fold_rows("desc", fold, scores, classes, [0.05, 0.3, 0.5])}
    assert rows[0.3]["boundary"] == 7.0 and rows[0.5]["boundary"] == 5.0 and rows[0.05]["boundary"] == math.inf
    assert (rows[0.3]["n_hn_queries"], rows[0.3]["triggered"]) == (3, 2)  # 7.0 >= 7 triggers, 6.9 does not
    assert (rows[0.5]["n_hn_queries"], rows[0.5]["triggered"]) == (3, 3)
    assert rows[0.05]["triggered"] == 0 and rows[0.05]["positive_triggered"] == 0
    assert (rows[0.3]["n_positive_queries"], rows[0.3]["positive_triggered"]) == (1, 1)
    assert rows[0.3]["n_ambiguous_queries"] == 1
    # The calibration statistic on the test sequence: hard-negative maxima 6.9, 7, 2, 1, 10.
    assert (rows[0.3]["n_hn_maxima"], rows[0.3]["hn_maxima_triggered"]) == (5, 2)
    assert rows[0.5]["hn_maxima_triggered"] == 3
    # No LLR evidence: the boundary is +inf, nothing triggers.
    invalid = fold_rows("desc", _fold(np.arange(1.0, 10.0), valid=False), scores, classes, [0.5])[0]
    assert invalid["triggered"] == 0 and invalid["positive_triggered"] == 0


def test_z_is_the_admission_best_segment_score():
    rng = np.random.default_rng(3)
    n = 60
    topm = np.where(rng.random((n, 3)) < 0.8, rng.integers(0, n, (n, 3)), -1)
    paths = segment_paths(topm, [1, -1], (2, 4), exclusion=5)
    scores = path_scores(paths, rng.normal(size=paths.exists.shape))
    classes = np.where(paths.horizon_exists(), rng.integers(0, 3, paths.exists.shape), -1).astype(np.int8)
    z, hn_max = held_out_statistics(scores, classes)
    assert np.array_equal(z, best_segments(paths, scores).z)
    expected = [
        max([s for s, c in zip(scores[q].ravel(), classes[q].ravel()) if c == HN], default=-np.inf) for q in range(n)
    ]
    assert np.array_equal(hn_max, expected)


def _simulated_counts(folds, reps, rng):
    """Summed trigger counts of independent folds (n_cal, delta, m) with iid continuous scores."""
    total = np.zeros(reps, dtype=np.int64)
    for n_cal, delta, m in folds:
        r = conformal_rank(n_cal, 1.0 - delta)
        calibration = np.sort(rng.random((reps, n_cal)), axis=1)
        boundary = calibration[:, r - 1] if r <= n_cal else np.full(reps, np.inf)
        total += (rng.random((reps, m)) >= boundary[:, None]).sum(axis=1)
    return total


def test_band_matches_beta_binomial_and_monte_carlo():
    n_cal, delta, m = 40, 0.3, 25
    pmf = trigger_count_pmf(n_cal, delta, m, finite=True)
    r = conformal_rank(n_cal, 1 - delta)
    assert central_interval(pmf) == tuple(int(v) for v in stats.betabinom(m, n_cal + 1 - r, r).ppf([0.025, 0.975]))
    counts = _simulated_counts([(n_cal, delta, m)], 40_000, np.random.default_rng(7))
    simulated = np.bincount(counts, minlength=m + 1) / len(counts)
    assert np.abs(simulated - pmf).max() < 0.01
    low, high = central_interval(pmf)
    assert abs(np.quantile(counts, 0.025) - low) <= 1 and abs(np.quantile(counts, 0.975) - high) <= 1
    # The mean exceedance is (n + 1 - r) / (n + 1) <= delta: the rank rule is conservative.
    assert (pmf * np.arange(m + 1)).sum() / m == pytest.approx((n_cal + 1 - r) / (n_cal + 1))


@pytest.mark.parametrize(("m", "a", "b"), [(0, 1, 1), (1, 3, 2), (25, 13, 28), (400, 37, 300), (2000, 1, 999)])
def test_beta_binomial_pmf_is_scipys(m, a, b):
    np.testing.assert_array_equal(beta_binomial_pmf(m, a, b), stats.betabinom.pmf(np.arange(m + 1), m, a, b))


def test_pooled_band_is_the_convolution_of_independent_folds():
    folds = [(30, 0.3, 20), (55, 0.3, 35), (12, 0.3, 8)]
    pmf = np.ones(1)
    for n_cal, delta, m in folds:
        pmf = np.convolve(pmf, trigger_count_pmf(n_cal, delta, m, finite=True))
    counts = _simulated_counts(folds, 40_000, np.random.default_rng(11))
    simulated = np.bincount(counts, minlength=len(pmf)) / len(counts)
    assert np.abs(simulated - pmf).max() < 0.01
    low, high = central_interval(pmf)
    assert abs(np.quantile(counts, 0.025) - low) <= 1 and abs(np.quantile(counts, 0.975) - high) <= 1


def test_validity_table_pools_counts_and_bands():
    base = dict(n_positive_queries=10, n_ambiguous_queries=1, n_hn_maxima=30)
    rows = [
        dict(descriptor="a", fold="s1", delta=0.3, n_cal=40, boundary=1.0, n_hn_queries=20, triggered=5,
             positive_triggered=4, hn_maxima_triggered=9, **base),
        dict(descriptor="a", fold="s2", delta=0.3, n_cal=50, boundary=math.inf, n_hn_queries=10, triggered=0,
             positive_triggered=0, hn_maxima_triggered=0, **base),
        dict(descriptor="b", fold="s1", delta=0.3, n_cal=45, boundary=2.0, n_hn_queries=0, triggered=0,
             positive_triggered=7, hn_maxima_triggered=8, **base),
    ]  # fmt: skip
    table = validity_table(pd.DataFrame(rows))
    assert list(zip(table["descriptor"], table["fold"])) == [
        ("a", "s1"), ("a", "s2"), ("a", POOLED), ("b", "s1"), ("b", POOLED), (POOLED, POOLED)
    ]  # fmt: skip
    by = table.set_index(["descriptor", "fold"])
    s1 = by.loc[("a", "s1")]
    r = conformal_rank(40, 0.7)
    low, high = stats.betabinom(20, 41 - r, r).ppf([0.025, 0.975])
    assert s1["empirical"] == 0.25 and (s1["band_low"], s1["band_high"]) == (low / 20, high / 20)
    assert (by.loc[("a", "s2"), "band_low"], by.loc[("a", "s2"), "band_high"]) == (0.0, 0.0)  # a_delta = +inf
    pooled_a = by.loc[("a", POOLED)]
    assert pooled_a["n_hn_queries"] == 30 and pooled_a["triggered"] == 5 and pooled_a["n_cal"] == 90
    assert pooled_a["empirical"] == pytest.approx(5 / 30) and math.isnan(pooled_a["boundary"])
    assert pooled_a["band_high"] == pytest.approx(high / 30)  # the +inf fold adds 0 triggers with certainty
    assert math.isnan(by.loc[("b", "s1"), "empirical"]) and math.isnan(by.loc[("b", "s1"), "band_low"])
    overall = by.loc[(POOLED, POOLED)]
    assert overall["n_hn_queries"] == 30 and overall["positive_trigger_rate"] == pytest.approx(11 / 30)
    assert overall["hn_maxima_empirical"] == pytest.approx(17 / 90)
