"""QCSA admission: suppression of repeated cluster pairs, representatives and the delta-independent proposals."""

import numpy as np
import pytest

from qcsa.admission.qcsa import representative_table, suppressed_insertion
from qcsa.calibration import LlrMap
from qcsa.scores.storage import ScoreFile


def test_suppression_hand_computed():
    anchor = np.array([10, 10, 50, 130, 131, 200])
    cluster_pair = np.array([[5, 1], [6, 2], [1, 5], [5, 1], [9, 9], [1, 5]])
    accepts = np.array([True, False, True, True, True, False])
    evaluated, inserted = suppressed_insertion(anchor, cluster_pair, accepts, suppression_frames=120)
    # (5,1) inserted at 10; at 50 it is the same unordered pair within 120 frames: suppressed;
    # at 130 (120 after 10) still suppressed; at 200 (190 after 10) evaluated again but rejected.
    assert evaluated.tolist() == [True, True, False, False, True, True]
    assert inserted.tolist() == [True, False, False, False, True, False]


def test_a_rejected_pair_does_not_suppress():
    evaluated, inserted = suppressed_insertion(
        np.array([0, 1, 2]), np.array([[3, 4], [3, 4], [3, 4]]), np.array([False, True, True]), 10
    )
    assert evaluated.tolist() == [True, True, False] and inserted.tolist() == [False, True, False]


def test_zero_suppression_still_suppresses_within_one_anchor():
    evaluated, _ = suppressed_insertion(np.array([4, 4, 5]), np.array([[1, 2], [2, 1], [1, 2]]), np.ones(3, bool), 0)
    assert evaluated.tolist() == [True, False, True]


def test_anchors_must_be_ordered():
    with pytest.raises(ValueError, match="ordered"):
        suppressed_insertion(np.array([3, 1]), np.zeros((2, 2)), np.ones(2, bool), 10)


def _identity_map():
    grid = np.linspace(-10.0, 10.0, 201)
    return LlrMap(grid, np.clip(-grid, -4, 4), grid * 0, grid * 0, 100, 100, valid=True)


def test_representative_table_carries_the_pair_scores_and_yaw():
    n, exclusion = 40, 5
    rng = np.random.default_rng(3)
    scores = rng.uniform(1.0, 2.0, (n, n)).astype(np.float32)
    yaw = rng.uniform(-3, 3, (n, n)).astype(np.float32)
    q, t = np.indices((n, n))
    scores[t > q - exclusion] = np.nan
    yaw[t > q - exclusion] = np.nan
    for i in range(9):
        scores[20 + i, 2 + i] = -3.0  # a forward loop (20+i, 2+i)
    score_file = ScoreFile.from_matrix("d", "s", "s", exclusion, scores, yaw, m=2)
    table = representative_table(
        score_file, _identity_map(), directions=[1, -1], horizon=(5, 9), roles=["first", "middle", "last"]
    )
    rows = table[table["segment_id"] == 20]
    assert rows[["q", "t", "role"]].values.tolist() == [[20, 2, "first"], [24, 6, "middle"], [28, 10, "last"]]
    assert rows["score"].tolist() == [-3.0] * 3
    assert rows["yaw"].tolist() == pytest.approx([float(yaw[20, 2]), float(yaw[24, 6]), float(yaw[28, 10])])
    assert rows["z"].iloc[0] == pytest.approx(9 * 3.0)  # l(-3) = 3 on each of the 9 pairs
    assert (table.groupby("segment_id")["z"].nunique() == 1).all()
