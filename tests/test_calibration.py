"""LLR maps, finite-sample boundaries, hard-negative maxima and fold files."""

import math

import numpy as np
import pytest
from scipy import stats

from qcsa.calibration import (
    FoldCalibration,
    conformal_rank,
    fit_llr_map,
    hard_negative_query_maxima,
    log_gaussian_kde,
    order_statistic_boundary,
    pair_statistics,
    path_classes,
)
from qcsa.labels import OverlapClass, ReferenceLabels, classify_overlap, reference_segments
from qcsa.segments import path_positions, segment_paths

FIT = dict(clip=(-4.0, 4.0), grid_points=256, min_samples=10, min_bandwidth_fraction=0.01)


@pytest.mark.parametrize(
    ("n", "level", "rank"),
    [
        (100, 0.7, 71),  # ceil(101 * 0.7) = ceil(70.7)
        (9, 0.7, 7),  # ceil(7.0) = 7 exactly: float arithmetic would give 7.000000000000001 -> 8
        (19, 0.95, 19),  # ceil(19.0)
        (10, 0.95, 11),  # ceil(10.45) = 11 > n
        (0, 0.5, 1),
    ],
)
def test_conformal_rank_hand_computed(n, level, rank):
    assert conformal_rank(n, level) == rank


def test_boundary_is_the_rth_order_statistic_and_inf_beyond_n():
    values = np.arange(1.0, 10.0)  # n = 9
    assert order_statistic_boundary(values, 0.7) == 7.0  # r = 7
    assert order_statistic_boundary(values, 0.5) == 5.0  # r = ceil(5.0) = 5
    assert order_statistic_boundary(values, 0.95) == math.inf  # r = ceil(9.5) = 10 > 9
    assert order_statistic_boundary(np.array([]), 0.5) == math.inf


def test_llr_map_matches_the_log_ratio_of_two_kdes_and_is_clipped():
    rng = np.random.default_rng(0)
    positive, null = rng.normal(0.2, 0.05, 400), rng.normal(0.5, 0.1, 2000)
    llr_map, warnings = fit_llr_map(positive, null, **FIT)
    assert warnings == [] and llr_map.valid
    x = np.array([0.25, 0.35, 0.45])
    expected = np.clip(stats.gaussian_kde(positive).logpdf(x) - stats.gaussian_kde(null).logpdf(x), -4, 4)
    assert llr_map(x) == pytest.approx(expected, abs=0.02)  # grid interpolation
    assert llr_map(np.array([0.0]))[0] == 4.0 and llr_map(np.array([1.0]))[0] == -4.0
    assert np.isnan(llr_map(np.array([np.nan]))[0])


def test_too_few_samples_give_an_invalid_map_that_never_triggers():
    llr_map, warnings = fit_llr_map(np.array([0.1, 0.2]), np.linspace(0, 1, 50), **FIT)
    assert not llr_map.valid and "fewer than 10" in warnings[0]
    assert llr_map(np.array([0.1, np.nan])).tolist()[0] == 0.0
    fold = _fold(llr_map, np.array([-1.0, 0.0, 1.0]))
    assert fold.query_boundary(0.3) == math.inf


def test_log_gaussian_kde_matches_scipy_and_a_single_kernel():
    rng = np.random.default_rng(5)
    sample, grid = rng.normal(0.4, 0.1, 3000), np.linspace(-0.2, 1.0, 100)  # 100: several grid blocks
    bandwidth = np.std(sample, ddof=1) * len(sample) ** -0.2  # scipy's Scott factor times the std
    np.testing.assert_allclose(log_gaussian_kde(sample, grid, bandwidth), stats.gaussian_kde(sample).logpdf(grid),
                               rtol=0, atol=1e-10)
    # One sample: the normal log density itself; far tails stay finite (no exp underflow to log 0).
    np.testing.assert_allclose(log_gaussian_kde(np.array([0.3]), grid, 0.05),
                               stats.norm.logpdf(grid, loc=0.3, scale=0.05), rtol=1e-12)


def test_zero_variance_sample_uses_the_bandwidth_floor_without_nan():
    llr_map, warnings = fit_llr_map(np.full(20, 0.3), np.linspace(0.0, 1.0, 200), **FIT)
    assert llr_map.valid and any("floor" in w for w in warnings)
    assert np.isfinite(llr_map.llr).all()
    # f+ is N(0.3, 0.01) (peak density 39.9) against a near-uniform f0 of density ~1 on [0, 1]
    assert llr_map(np.array([0.3]))[0] == pytest.approx(np.log(1 / (0.01 * np.sqrt(2 * np.pi))), abs=0.1)
    assert llr_map(np.array([0.8]))[0] == -4.0


def test_hard_negative_query_maxima_take_only_clear_hard_negative_paths():
    scores = np.array([[[[1.0, 5.0]], [[9.0, -np.inf]]], [[[2.0, 3.0]], [[0.0, 7.0]]]])  # (2, 2, 1, 2)
    classes = np.array(
        [[[[0, 1]], [[2, -1]]], [[[0, 0]], [[1, 0]]]], dtype=np.int8
    )  # query 0: HN paths score 1; query 1: HN paths 2, 3, 7
    assert hard_negative_query_maxima(scores, classes).tolist() == [1.0, 7.0]
    classes[0] = OverlapClass.AMBIGUOUS
    assert hard_negative_query_maxima(scores, classes).tolist() == [7.0]


def test_path_classes_are_classify_overlap_at_every_horizon():
    # 160 keyframes, two per motion cluster; a forward revisit band (c, c - 40) and a reverse one (c, 150 - c).
    n, rng = 160, np.random.default_rng(5)
    cluster_id = np.arange(n) // 2
    band = [(c, c - 40 + d) for c in range(45, 80) for d in (-1, 0, 1)] + [(c, 150 - c + d) for c in range(76, 80)
                                                                          for d in (0, 1)]  # fmt: skip
    pairs = np.unique(np.array(band, dtype=np.int64), axis=0)
    segment_id, direction = reference_segments(pairs)
    labels = ReferenceLabels(cluster_id, np.zeros((0, 2), dtype=np.int64), pairs, segment_id, direction)
    # Candidates near the forward band (t ~ q - 80) and random ones; -1: no candidate.
    q = np.arange(n)[:, None]
    topm_idx = np.where(rng.random((n, 4)) < 0.5, q - 80 + rng.integers(-6, 7, (n, 4)), rng.integers(0, n, (n, 4)))
    topm_idx = np.where((topm_idx >= 0) & (topm_idx <= q - 10), topm_idx, -1)
    paths = segment_paths(topm_idx, [1, -1], (2, 9), exclusion=10)
    classes = path_classes(paths, labels, min_pairs=4, max_gap=1).reshape(-1, paths.n_max)
    assert classes[:, : paths.n_min - 1].max() == -1
    for h in range(paths.n_min, paths.n_max + 1):
        query_idx, db_idx, valid = path_positions(paths, h)
        exists = valid[:, 0]
        expected, _ = classify_overlap(labels, query_idx[exists], db_idx[exists], valid[exists], min_pairs=4, max_gap=1)
        np.testing.assert_array_equal(classes[exists, h - 1], expected)
        assert (classes[~exists, h - 1] == -1).all()
    assert set(np.unique(classes)) == {-1, *OverlapClass}  # every class occurs


def test_pair_statistics_best_path_and_its_class():
    scores = np.array([[[[1.0, 4.0], [3.0, -np.inf]], [[-np.inf, -np.inf], [-np.inf, -np.inf]]]])  # (1, 2, 2, 2)
    classes = np.array([[[[0, 2], [1, -1]], [[-1, -1], [-1, -1]]]], dtype=np.int8)
    statistic, best_class = pair_statistics(scores, classes)
    assert statistic[0].tolist() == [4.0, -np.inf] and best_class[0].tolist() == [2, -1]


def _fold(llr_map, maxima):
    return FoldCalibration("lib01", ("lib02", "lib03"), (5, 11), llr_map, llr_map, np.sort(maxima), np.sort(maxima), ())


def test_fold_round_trip_and_boundary_for_any_delta(tmp_path):
    rng = np.random.default_rng(1)
    llr_map, _ = fit_llr_map(rng.normal(0, 1, 50), rng.normal(2, 1, 50), **FIT)
    maxima = rng.normal(size=99)
    fold = _fold(llr_map, maxima)
    fold.save(tmp_path / "fold.npz")
    loaded = FoldCalibration.load(tmp_path / "fold.npz")
    assert loaded.test_seq == "lib01" and loaded.calibration_seqs == ("lib02", "lib03") and loaded.horizon == (5, 11)
    assert np.array_equal(loaded.hard_negative_llr.llr, llr_map.llr)
    for delta in (0.2, 0.3, 0.4):
        r = math.ceil(100 * (1 - delta) - 1e-9)
        assert loaded.query_boundary(delta) == np.sort(maxima)[r - 1]
    assert loaded.query_boundary(0.005) == math.inf  # r = ceil(99.5) = 100 > 99


def test_fold_file_errors_name_the_file(tmp_path):
    with pytest.raises(ValueError, match="not found"):
        FoldCalibration.load(tmp_path / "missing.npz")
    np.savez(tmp_path / "bad.npz", test_seq=np.array("x"))
    with pytest.raises(ValueError, match=r"bad\.npz: missing keys"):
        FoldCalibration.load(tmp_path / "bad.npz")
