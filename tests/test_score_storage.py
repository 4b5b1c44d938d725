"""The "paths" score storage against the dense one: every look-up, the top-M, calibration, admission, the file."""

import numpy as np
import pandas as pd
import pytest

from qcsa.admission.llr_tests import LLR_STAGES, stage_admissions
from qcsa.admission.qcsa import SegmentSettings, triggered_representatives
from qcsa.admission.seqslam import SeqSlamSearch, seqslam_matches
from qcsa.calibration import (
    calibrate_fold,
    calibrate_loso,
    calibration_samples,
    calibration_sequence,
    fit_fold_maps,
    fit_llr_map,
    likelihood_samples,
)
from qcsa.config import ConfigError, LabelsConfig, LlrTestConfig, SeqSlamConfig, validate_config
from qcsa.descriptors.scan_context_pp import ScanContextPP
from qcsa.labels import ReferenceLabels, positive_cluster_pairs, reference_segments
from qcsa.report.retrieval import score_samples
from qcsa.scores.compute import exclusion_mask, null_sample_keys, paths_score_file, score_matrix
from qcsa.scores.storage import ScoreFile, ScoreStorageError, resolve_storage
from qcsa.segments import segment_paths

EXCLUSION, TOP_M, BLOCK = 6, 3, 48  # blocks of 48 queries: paths cross block boundaries
DIRECTIONS, H_MAX, HORIZON = (1, -1), 11, (5, 9)
PLACES = 60
LABELS = LabelsConfig(
    loop_max_distance_m=0.5, loop_max_rotation_deg=12.0, loop_min_time_gap_s=30.0, loop_min_path_gap_m=3.0,
    cluster_size_m=0.25, overlap_min_pairs=4, overlap_max_gap=2, hard_negative_min_cluster_gap=1,
)  # fmt: skip


def small_scan_context() -> ScanContextPP:
    """A 4-ring, 8-sector polar ScanContext++ with an exact search over every shift (it estimates yaw)."""
    return ScanContextPP(
        context="polar", rings=4, sectors=8, max_radius_m=10.0, cart_rows=4, cart_cols=4,
        cart_x_max_m=10.0, cart_y_max_m=10.0, search_ratio=1.0, augment=1, shift_m=0.0, height_offset_m=0.0,
    )  # fmt: skip


def route_places() -> np.ndarray:
    """Place of each keyframe: a forward lap, a forward revisit, a reverse revisit (180 keyframes)."""
    lap = np.arange(PLACES)
    return np.concatenate([lap, lap, lap[::-1]])


def route_contexts(seed: int) -> np.ndarray:
    """(N, 1, 4, 8) contexts: one pattern per place (places 40-49 look like 10-19), turned and noisy per visit."""
    rng = np.random.default_rng(seed)
    patterns = rng.uniform(0, 1, (PLACES, 4, 8))
    patterns[40:50] = patterns[10:20] + rng.normal(0, 0.05, (10, 4, 8))
    places = route_places()
    contexts = np.stack([np.roll(patterns[p], rng.integers(8), axis=1) for p in places])
    contexts += rng.normal(0, 0.08, contexts.shape)
    return np.clip(contexts, 0, None)[:, None].astype(np.float32)


def route_labels() -> ReferenceLabels:
    """One motion cluster per keyframe; loop pairs: the same place at least 20 keyframes apart."""
    places = route_places()
    q, t = np.nonzero((places[:, None] == places[None, :]) & (np.tri(len(places), k=-20, dtype=bool)))
    loops = np.column_stack([q, t]).astype(np.int64)
    cluster = np.arange(len(places), dtype=np.int64)
    pairs = positive_cluster_pairs(loops, cluster)
    return ReferenceLabels(cluster, loops, pairs, *reference_segments(pairs))


def both_storages(seq: str, seed: int, null_pairs: int = 10**9) -> tuple[ScoreFile, ScoreFile]:
    """The dense and the "paths" score file of one route sequence, scored in the same query blocks."""
    family, contexts = small_scan_context(), route_contexts(seed)
    scores, yaw = score_matrix(family, contexts, EXCLUSION, query_block=BLOCK)
    dense = ScoreFile.from_matrix("sc", seq, seq, EXCLUSION, scores, yaw, TOP_M)
    paths = paths_score_file(
        "sc", seq, family, contexts, EXCLUSION, m=TOP_M, directions=DIRECTIONS, h_max=H_MAX,
        null_pairs=null_pairs, rng=np.random.default_rng(0), query_block=BLOCK,
    )  # fmt: skip
    return dense, paths


def test_paths_file_answers_every_lookup_as_the_dense_file():
    dense, paths = both_storages("a", seed=1, null_pairs=50)  # a small sample: the paths must cover themselves
    assert paths.storage == "paths" and dense.storage == "dense"
    for key in ("topm_idx", "topm_score", "topm_yaw"):
        np.testing.assert_array_equal(getattr(paths, key), getattr(dense, key))
    # Every position of every candidate path up to h_max (built from the top-M by qcsa.segments) is answered.
    reference = segment_paths(dense.topm_idx, DIRECTIONS, (1, H_MAX), EXCLUSION)
    q, t = reference.query_idx[reference.exists], reference.db_idx[reference.exists]
    np.testing.assert_array_equal(paths.values(q, t), dense.values(q, t))
    np.testing.assert_array_equal(paths.yaws(q, t), dense.yaws(q, t))
    assert np.isfinite(paths.values(q, t)).all() and np.isfinite(paths.yaws(q, t)).all()
    # Every stored pair equals the dense entry, bit for bit; pairs outside the valid past are NaN in both.
    keys = paths.pairs.keys
    q, t = keys // paths.n_database, keys % paths.n_database
    assert paths.values(q, t).tobytes() == dense.scores[q, t].tobytes()
    assert paths.yaws(q, t).tobytes() == dense.yaw[q, t].tobytes()
    q, t = np.nonzero(~exclusion_mask(dense.n_queries, EXCLUSION))
    assert np.isnan(paths.values(q, t)).all() and np.isnan(dense.values(q, t)).all()
    assert paths.pairs.null.sum() == 50
    # With a null sample as large as the valid set, the null pairs are the dense file's, in the same order.
    _, full = both_storages("a", seed=1)
    for got, expected in zip(full.null_pairs(), dense.null_pairs(), strict=True):
        np.testing.assert_array_equal(got, expected)


def test_null_sample_is_a_set_of_distinct_valid_pairs_or_all_of_them():
    n, exclusion = 50, 4
    valid = np.flatnonzero(exclusion_mask(n, exclusion).ravel())
    np.testing.assert_array_equal(null_sample_keys(n, exclusion, len(valid), np.random.default_rng(0)), valid)
    sample = null_sample_keys(n, exclusion, 300, np.random.default_rng(5))
    assert len(sample) == 300 and (np.diff(sample) > 0).all() and np.isin(sample, valid).all()
    # Uniform: over many draws every valid pair is kept about 300 / |valid| of the time.
    counts = np.zeros(n * n)
    rng = np.random.default_rng(7)
    for _ in range(400):
        counts[null_sample_keys(n, exclusion, 300, rng)] += 1
    share = counts[valid] / 400
    assert share.mean() == pytest.approx(300 / len(valid)) and share.min() > 0.15 and share.max() < 0.45
    assert null_sample_keys(n, n, 10, rng).size == 0  # no valid pair at all


def test_calibration_and_admission_are_identical_in_both_storages():
    # Calibration sequences keep every valid pair as their null sample; the test sequence only a few.
    files = {"a": both_storages("a", 1), "b": both_storages("b", 2), "c": both_storages("c", 3, null_pairs=50)}
    labels = route_labels()
    settings = SegmentSettings(list(DIRECTIONS), HORIZON, ["first", "middle", "last"])
    tests = LlrTestConfig(accept_llr=3.0, reject_llr=-2.0, pair_quantile_gamma=0.9, generic_null_max_samples=500,
                          seed=0)  # fmt: skip
    results = []
    for storage in (0, 1):
        sequences, samples = [], {}
        for seq in ("a", "b"):
            samples[seq] = calibration_samples(
                files[seq][storage], labels, labels_config=LABELS, generic_null_max_samples=500,
                rng=np.random.default_rng(4),
            )  # fmt: skip
            sequences.append(calibration_sequence(
                seq, files[seq][storage], labels, directions=list(DIRECTIONS), horizon=HORIZON, labels_config=LABELS
            ))  # fmt: skip
        maps = fit_fold_maps(["a", "b"], samples, clip=(-4.0, 4.0), grid_points=128, min_samples=5,
                             min_bandwidth_fraction=0.01)  # fmt: skip
        fold = calibrate_fold("c", sequences, maps, horizon=HORIZON)
        trigger = triggered_representatives(files["c"][storage], fold, 0.3, settings)
        admitted = [
            stage_admissions(stage, files["c"][storage], fold, tests, directions=list(DIRECTIONS), horizon=HORIZON)
            for stage in LLR_STAGES
        ]
        results.append((fold, trigger, admitted))
    (dense_fold, dense_trigger, dense_admitted), (paths_fold, paths_trigger, paths_admitted) = results
    assert dense_fold.hard_negative_llr.valid and dense_fold.generic_llr.valid
    # The fold records the settings it was fitted for (qcsa.online.Admitter checks them).
    assert (paths_fold.descriptor, paths_fold.exclusion, paths_fold.top_m, paths_fold.directions) == (
        "sc", EXCLUSION, TOP_M, DIRECTIONS)  # fmt: skip
    assert dense_fold.generic_llr.n_null == 1000  # the capped draw from the null pairs of each sequence
    for name in ("hard_negative_llr", "generic_llr"):
        dense_map, paths_map = getattr(dense_fold, name), getattr(paths_fold, name)
        for key in ("grid", "llr", "log_positive", "log_null"):
            np.testing.assert_array_equal(getattr(paths_map, key), getattr(dense_map, key))
        assert (paths_map.n_positive, paths_map.n_null) == (dense_map.n_positive, dense_map.n_null)
    np.testing.assert_array_equal(paths_fold.query_maxima, dense_fold.query_maxima)
    np.testing.assert_array_equal(paths_fold.pair_statistics, dense_fold.pair_statistics)
    assert dense_trigger.boundary == paths_trigger.boundary and len(dense_trigger.triggered) > 0
    pd.testing.assert_frame_equal(paths_trigger.representatives, dense_trigger.representatives)
    for (dense_pairs, dense_boundary), (paths_pairs, paths_boundary) in zip(dense_admitted, paths_admitted):
        np.testing.assert_array_equal(paths_pairs, dense_pairs)
        assert paths_boundary == dense_boundary


def test_loso_calibration_of_several_horizons_equals_one_horizon_at_a_time():
    # One job fits each fold's maps once for every horizon; that must not change any fold (the generic-null
    # draws included) against calibrating each horizon on its own, nor the fit on all sequences.
    data = {seq: (both_storages(seq, seed)[0], route_labels()) for seq, seed in (("a", 1), ("b", 2), ("c", 3))}
    horizons = {"h3-5": (3, 5), "h5-9": (5, 9)}
    fit = dict(clip=(-4.0, 4.0), grid_points=128, min_samples=5, min_bandwidth_fraction=0.01)
    settings = dict(directions=list(DIRECTIONS), labels_config=LABELS, generic_null_max_samples=40, **fit)
    folds, library = calibrate_loso(data, horizons, rng=np.random.default_rng(7), **settings)
    assert sorted(folds) == sorted((name, seq) for name in horizons for seq in data)
    assert sorted(library) == sorted(horizons)
    for name, horizon in horizons.items():
        alone, alone_library = calibrate_loso(data, {name: horizon}, rng=np.random.default_rng(7), **settings)
        for seq in data:
            fold, reference = folds[name, seq], alone[name, seq]
            assert fold.calibration_seqs == tuple(s for s in data if s != seq) and fold.horizon == horizon
            for llr in ("hard_negative_llr", "generic_llr"):
                np.testing.assert_array_equal(getattr(fold, llr).llr, getattr(reference, llr).llr)
            np.testing.assert_array_equal(fold.query_maxima, reference.query_maxima)
            np.testing.assert_array_equal(fold.pair_statistics, reference.pair_statistics)
        assert library[name].calibration_seqs == ("a", "b", "c")
        np.testing.assert_array_equal(library[name].query_maxima, alone_library[name].query_maxima)
    # QCSA's map of a fold is the KDE fit on the pooled f+ / f_HN scores of the other sequences only.
    pooled = {seq: likelihood_samples(*data[seq], LABELS.hard_negative_min_cluster_gap) for seq in data}
    reference_map, _ = fit_llr_map(*(np.concatenate([pooled[s][k] for s in ("b", "c")]) for k in (0, 1)), **fit)
    np.testing.assert_array_equal(folds["h5-9", "a"].hard_negative_llr.llr, reference_map.llr)
    # The horizon changes the query maxima, not the maps.
    np.testing.assert_array_equal(folds["h3-5", "a"].hard_negative_llr.llr, folds["h5-9", "a"].hard_negative_llr.llr)
    assert not np.array_equal(folds["h3-5", "a"].query_maxima, folds["h5-9", "a"].query_maxima)


def test_a_fold_refuses_maps_fitted_on_other_sequences():
    files = {seq: both_storages(seq, seed)[0] for seq, seed in (("a", 1), ("b", 2))}
    samples = {
        seq: calibration_samples(files[seq], route_labels(), labels_config=LABELS, generic_null_max_samples=40,
                                 rng=np.random.default_rng(0))
        for seq in files
    }  # fmt: skip
    maps = fit_fold_maps(["a"], samples, clip=(-4.0, 4.0), grid_points=64, min_samples=5, min_bandwidth_fraction=0.01)
    sequence = calibration_sequence(
        "b", files["b"], route_labels(), directions=list(DIRECTIONS), horizon=HORIZON, labels_config=LABELS
    )
    with pytest.raises(ValueError, match="fitted on"):
        calibrate_fold("c", [sequence], maps, horizon=HORIZON)


def test_a_pair_that_was_not_stored_raises_naming_the_file(tmp_path):
    _, paths = both_storages("a", seed=1, null_pairs=50)
    path = tmp_path / "a.npz"
    paths.save(path)
    loaded = ScoreFile.load(path)
    stored = set(loaded.pairs.keys.tolist())
    q, t = next((q, t) for q in range(100, 180) for t in range(q - EXCLUSION + 1) if q * 180 + t not in stored)
    with pytest.raises(ScoreStorageError, match=rf"a\.npz: 1 requested pairs are not stored, first \(q, t\) = "
                       rf"\({q}, {t}\).*h_max = {H_MAX}"):  # fmt: skip
        loaded.values(np.array([q]), np.array([t]))
    with pytest.raises(IndexError, match=r"a\.npz: pair \(q, t\) = \(180, 0\) outside"):
        loaded.yaws(np.array([180]), np.array([0]))
    longer = segment_paths(loaded.topm_idx, DIRECTIONS, (1, H_MAX + 4), EXCLUSION)  # beyond the stored h_max
    assert longer.exists[..., H_MAX:].any()
    with pytest.raises(ScoreStorageError, match="not stored"):
        loaded.values(longer.query_idx[longer.exists], longer.db_idx[longer.exists])


def test_save_load_round_trip_of_both_storages(tmp_path):
    dense, paths = both_storages("a", seed=1, null_pairs=400)
    for original in (dense, paths):
        path = tmp_path / f"{original.storage}.npz"
        original.save(path)
        loaded = ScoreFile.load(path)
        assert (loaded.storage, loaded.path, loaded.exclusion) == (original.storage, str(path), EXCLUSION)
        assert (loaded.n_queries, loaded.n_database) == (180, 180)
        for key in ("topm_idx", "topm_score", "topm_yaw"):
            np.testing.assert_array_equal(getattr(loaded, key), getattr(original, key))
        for got, expected in zip(loaded.null_pairs(), original.null_pairs(), strict=True):
            np.testing.assert_array_equal(got, expected)
    with np.load(tmp_path / "dense.npz") as data:
        assert "storage" not in data.files  # a dense file keeps the format it always had
    loaded = ScoreFile.load(tmp_path / "paths.npz")
    for key in ("keys", "scores", "yaw", "null"):
        np.testing.assert_array_equal(getattr(loaded.pairs, key), getattr(paths.pairs, key))
    assert (loaded.pairs.h_max, loaded.pairs.directions) == (H_MAX, DIRECTIONS)
    assert loaded.pairs.null.sum() == 400 and len(loaded.null_pairs()[0]) == 400
    with np.load(tmp_path / "paths.npz") as data:
        arrays = dict(data)
    arrays["pair_keys"] = arrays["pair_keys"][::-1].copy()
    np.savez(tmp_path / "unsorted.npz", **arrays)
    with pytest.raises(ValueError, match=r"unsorted\.npz: 'pair_keys' must be strictly increasing"):
        ScoreFile.load(tmp_path / "unsorted.npz")


def test_seqslam_on_the_scored_blocks_of_a_paths_file_equals_seqslam_on_the_dense_matrix():
    family, contexts = small_scan_context(), route_contexts(seed=1)
    config = SeqSlamConfig(sequence_length=5, contrast_window=5, v_min=0.8, v_max=1.25, uniqueness_window=4)
    dense, _ = both_storages("a", seed=1)
    search = SeqSlamSearch(len(contexts), config)
    paths_score_file(
        "sc", "a", family, contexts, EXCLUSION, m=TOP_M, directions=DIRECTIONS, h_max=H_MAX, null_pairs=50,
        rng=np.random.default_rng(0), query_block=BLOCK, on_block=search.add_rows,
    )  # fmt: skip
    streamed = search.matches()
    whole = seqslam_matches(dense.dense_scores, config, dense.dense_yaw)
    assert len(whole.q) > 100
    for field in ("q", "t", "velocity", "yaw"):
        np.testing.assert_array_equal(getattr(streamed, field), getattr(whole, field))
    np.testing.assert_allclose(streamed.score, whole.score, rtol=1e-12)
    # The revisits of the route are found: most matches of the second lap lie at the first lap's place.
    second_lap = (streamed.q >= PLACES + 10) & (streamed.q < 2 * PLACES)
    assert np.mean(streamed.t[second_lap] == streamed.q[second_lap] - PLACES) > 0.5


def test_the_loop_figure_leaves_out_the_loop_pairs_of_a_paths_file_and_matrix_reads_say_what_to_set():
    dense, paths = both_storages("a", seed=1, null_pairs=50)
    labels = route_labels()
    from_dense, from_paths = score_samples(dense, labels, 1), score_samples(paths, labels, 1)
    assert set(from_paths) == {"positive", "hard_negative"} and len(from_dense["reference_loops"]) > 50
    for key in from_paths:
        np.testing.assert_array_equal(from_paths[key], from_dense[key])
    with pytest.raises(ScoreStorageError, match=r"sc/a: reading the score matrix needs the whole score matrix.*"
                       r"scores\.storage: dense.*dense_max_keyframes >= 180"):  # fmt: skip
        _ = paths.scores


def test_auto_storage_switches_at_the_keyframe_limit_and_the_config_checks_the_null_sample(default_config):
    assert resolve_storage("auto", 4000, 4000) == "dense" and resolve_storage("auto", 4001, 4000) == "paths"
    assert resolve_storage("paths", 10, 4000) == "paths" and resolve_storage("dense", 10**6, 4000) == "dense"
    default_config["scores"]["null_pairs"] = default_config["llr_tests"]["generic_null_max_samples"] - 1
    with pytest.raises(ConfigError, match=r"scores\.null_pairs .* must be at least llr_tests\.generic_null"):
        validate_config(default_config)
