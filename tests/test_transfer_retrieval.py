"""Retrieval on the transfer anchors (qcsa.report.transfer_retrieval) on a hand-made case."""

import numpy as np
import pytest

from qcsa.report.transfer_retrieval import anchor_retrieval, transfer_retrieval_rows
from qcsa.scores.storage import ScoreFile
from qcsa.transfer.anchors import TransferAnchors


def hand_case():
    """Three query anchors (keyframes 0, 2, 4 of 5) against four database anchors (keyframes 1, 2, 3, 5 of 6).

    Query 0: positive at database anchor 1, which scores best (rank 1). Query 1: positive at anchors 1 and 2
    (scores 0.6, 0.5), which rank 4 and 3 (rank 1 is anchor 0, 40 m away, score 0.2). Query 2: no positive
    anchor; rank 1 is anchor 3 (NaN scores never rank).
    """
    scores = np.full((5, 6), 9.0)
    scores[np.ix_([0, 2, 4], [1, 2, 3, 5])] = [
        [0.5, 0.1, 0.7, 0.9],
        [0.2, 0.6, 0.5, 0.4],
        [np.nan, 0.8, 0.9, 0.3],
    ]
    score_file = ScoreFile.from_matrix("sc", "a", "b", -1, scores.astype(np.float32), np.zeros((5, 6), np.float32), 2)
    distance = np.array([[30.0, 2.0, 25.0, 50.0], [40.0, 5.0, 7.0, 22.0], [60.0, 45.0, 20.0, 10.0]])
    anchors = TransferAnchors(
        query_anchors=np.array([0, 2, 4]),
        database_anchors=np.array([1, 2, 3, 5]),
        distance_m=distance,
        positive=distance < 7.5,
        hard_negative=distance > 20.0,
    )
    return score_file, anchors


def test_true_rank_offset_and_gap_by_hand():
    result = anchor_retrieval(*hand_case())
    assert result.evaluation == "a__b" and result.n_database_anchors == 4
    np.testing.assert_array_equal(result.answerable, [True, True, False])
    np.testing.assert_array_equal(result.true_rank, [1.0, 3.0, np.nan])
    np.testing.assert_array_equal(result.rank1_offset_m, [2.0, 40.0, 10.0])
    np.testing.assert_allclose(result.score_gap, [0.0, 0.5 - 0.2, np.nan], atol=1e-6)


def test_rows_pool_the_evaluations_of_a_family():
    part = anchor_retrieval(*hand_case())
    rows = transfer_retrieval_rows([part, part], top_m=2).set_index("evaluation")
    family = rows.loc["all"]
    assert family["query_anchors"] == 6 and family["answerable"] == 4
    assert family["recall_at_1"] == pytest.approx(0.5)
    # Top-2 of query 1 holds anchors 0 and 3 (scores 0.2, 0.4): its true place (rank 3) is not among them.
    assert family["recall_at_m"] == pytest.approx(0.5)
    assert family["true_rank_median"] == pytest.approx(2.0)
    assert family["rank1_offset_median_m"] == pytest.approx(10.0)
    assert family["score_gap_median"] == pytest.approx(0.15, abs=1e-6)  # median of 0, 0, 0.3, 0.3
