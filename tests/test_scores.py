import numpy as np
import pandas as pd
import pytest

from qcsa.descriptors.scan_context_pp import ScanContextPP
from qcsa.report.retrieval import retrieval_row, retrieval_summary
from qcsa.scores.compute import cross_score_matrix, exclusion_mask, score_matrix
from qcsa.scores.retrieval import retrieval_quality, take_pairs, top_m
from qcsa.scores.storage import ScoreFile


def _small_scan_context(family=ScanContextPP):
    """A 4-ring, 8-sector polar ScanContext++ with an exact search over every shift."""
    return family(
        context="polar", rings=4, sectors=8, max_radius_m=10.0, cart_rows=4, cart_cols=4,
        cart_x_max_m=10.0, cart_y_max_m=10.0, search_ratio=1.0, augment=1, shift_m=0.0, height_offset_m=0.0,
    )  # fmt: skip


def _contexts(seed, n):
    return np.random.default_rng(seed).uniform(0, 1, (n, 1, 4, 8)).astype(np.float32)


def test_exclusion_and_top_m():
    mask = exclusion_mask(5, 2)
    assert mask[4, 2] and not mask[4, 3] and not mask[1, 0] and mask[2, 0]
    scores = np.array(
        [
            [np.nan, np.nan, np.nan, np.nan],
            [np.nan, np.nan, np.nan, np.nan],
            [0.5, np.nan, np.nan, np.nan],
            [0.3, 0.1, np.nan, np.nan],
        ],
        dtype=np.float32,
    )
    idx, best = top_m(scores, 2)
    np.testing.assert_array_equal(idx, [[-1, -1], [-1, -1], [0, -1], [1, 0]])
    np.testing.assert_allclose(best[3], [0.1, 0.3])
    assert np.isnan(best[2, 1])


def test_score_matrix_masks_the_recent_past():
    sc = _small_scan_context()
    contexts = _contexts(0, 6)
    scores, yaw = score_matrix(sc, contexts, exclusion=3)
    assert np.isnan(scores[2]).all() and np.isfinite(scores[5, :3]).all() and np.isnan(scores[5, 3:]).all()
    assert np.isnan(yaw[4, 2])


def test_retrieval_quality_hand_case():
    # Keyframes on a line; queries 4 and 5 revisit keyframes 0 and 1, query 3 has no revisit.
    xy = np.array([[0, 0], [1, 0], [20, 0], [40, 0], [0.4, 0], [30, 0]], dtype=float)
    xy[5] = [1.2, 0]
    top1 = np.array([-1, -1, 0, 0, 0, 2])  # q4 correct (0.4 m), q5 wrong and far (18.8 m)
    quality = retrieval_quality(xy, top1, exclusion=2, revisit_radius_m=1.0, wrong_far_m=5.0)
    assert quality.revisit_queries == 2
    assert quality.recall_at_1 == 0.5 and quality.wrong_far_top1 == 0.5


def test_blocked_score_matrix_equals_one_call_and_cross_matrix():
    sc = _small_scan_context()
    contexts = _contexts(1, 11)
    full, full_yaw = sc.distances(contexts, contexts)
    valid = exclusion_mask(11, 3)
    for block in (1, 4, 100):
        scores, yaw = score_matrix(sc, contexts, exclusion=3, query_block=block)
        np.testing.assert_allclose(scores[valid], full[valid], atol=1e-6)
        np.testing.assert_allclose(yaw[valid], full_yaw[valid], atol=1e-6)
        assert np.isnan(scores[~valid]).all() and np.isnan(yaw[~valid]).all()
    cross, cross_yaw = cross_score_matrix(sc, contexts[:5], contexts[5:], query_block=2)
    np.testing.assert_allclose(cross, full[:5, 5:], atol=1e-6)
    np.testing.assert_allclose(cross_yaw, full_yaw[:5, 5:], atol=1e-6)


def test_a_family_returning_nan_scores_is_refused():
    class Broken(ScanContextPP):
        def distances(self, queries, database):
            scores, yaw = super().distances(queries, database)
            return np.full_like(scores, np.nan), yaw

    contexts = _contexts(2, 4)
    with pytest.raises(ValueError, match="Broken.distances returned NaN scores"):
        score_matrix(_small_scan_context(Broken), contexts, exclusion=1)


def test_score_file_round_trip_with_top_m_yaw(tmp_path):
    scores = np.array([[np.nan, np.nan, np.nan], [np.nan, np.nan, np.nan], [0.4, 0.2, np.nan]], np.float32)
    yaw = np.where(np.isnan(scores), np.nan, np.array([[0, 0, 0], [0, 0, 0], [0.5, -1.0, 0]])).astype(np.float32)
    result = ScoreFile.from_matrix("sc", "s1", "s1", 1, scores, yaw, m=2)
    np.testing.assert_array_equal(result.topm_idx, [[-1, -1], [-1, -1], [1, 0]])
    np.testing.assert_allclose(result.topm_yaw[2], [-1.0, 0.5])
    assert np.isnan(result.topm_yaw[:2]).all() and not result.is_cross_sequence
    path = tmp_path / "scores" / "sc" / "s1.npz"
    result.save(path)
    loaded = ScoreFile.load(path)
    assert (loaded.descriptor, loaded.query_seq, loaded.database_seq, loaded.exclusion) == ("sc", "s1", "s1", 1)
    for key in ("scores", "yaw", "topm_idx", "topm_score", "topm_yaw"):
        np.testing.assert_array_equal(getattr(loaded, key), getattr(result, key))
    np.savez(tmp_path / "bad.npz", scores=scores)
    with pytest.raises(ValueError, match=r"bad.npz: missing keys \['descriptor'"):
        ScoreFile.load(tmp_path / "bad.npz")


def test_take_pairs_marks_missing_candidates():
    values = np.arange(6, dtype=np.float32).reshape(2, 3)
    np.testing.assert_array_equal(take_pairs(values, np.array([[2, -1], [0, 1]])), [[2, np.nan], [3, 4]])


def test_retrieval_rows_and_pooled_summary():
    # Queries 4 and 5 revisit keyframes 0 and 1 (exclusion 2); query 4's top-1 is right, query 5's is 18.8 m off.
    xy = np.array([[0, 0], [1, 0], [20, 0], [40, 0], [0.4, 0], [1.2, 0]], dtype=float)
    scores = np.full((6, 6), np.nan, np.float32)
    scores[4, :3] = [0.1, 0.5, 0.9]
    scores[5, :4] = [0.8, 0.7, 0.2, 0.9]
    result = ScoreFile.from_matrix("sc", "s1", "s1", 2, scores, np.zeros_like(scores), m=1)
    row = retrieval_row(result, xy, extract_ms_per_scan=2.0, score_matrix_s=0.5, revisit_radius_m=1.0, wrong_far_m=5.0)
    assert row == {
        "descriptor": "sc", "seq": "s1", "revisit_queries": 2, "recall_at_1": 0.5, "wrong_far_top1": 0.5,
        "extract_ms_per_scan": 2.0, "score_matrix_s": 0.5,
    }  # fmt: skip
    other = dict(row, seq="s2", revisit_queries=6, recall_at_1=1.0, wrong_far_top1=0.0, extract_ms_per_scan=4.0)
    summary = retrieval_summary(pd.DataFrame([row, other]))
    assert summary.to_dict("records") == [
        {"descriptor": "sc", "seq": "All", "revisit_queries": 8, "recall_at_1": 0.875, "wrong_far_top1": 0.125,
         "extract_ms_per_scan": 3.0, "score_matrix_s": 1.0}
    ]  # fmt: skip


@pytest.mark.parametrize("exclusion", [0, 1, 7])
def test_retrieval_quality_matches_the_all_pairs_definition(exclusion):
    # Positions on a 0.25 m lattice (many distances exactly 1.0 m: the inclusive radius is exercised).
    rng = np.random.default_rng(exclusion)
    xy = np.cumsum(rng.choice([-1, 0, 1], size=(400, 2)) * 0.25, axis=0)
    top1 = np.where(rng.random(400) < 0.1, -1, rng.integers(0, 400, 400))
    distance = np.linalg.norm(xy[:, None, :] - xy[None, :, :], axis=-1)
    has_revisit = (exclusion_mask(400, exclusion) & (distance <= 1.0)).any(axis=1) & (top1 >= 0)
    queries = np.flatnonzero(has_revisit)
    top1_distance = distance[queries, top1[queries]]
    quality = retrieval_quality(xy, top1, exclusion, revisit_radius_m=1.0, wrong_far_m=3.0)
    assert quality.revisit_queries == len(queries) > 50
    assert quality.recall_at_1 == np.mean(top1_distance <= 1.0)
    assert quality.wrong_far_top1 == np.mean(top1_distance > 3.0)
