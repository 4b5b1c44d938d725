"""Fixed-transfer evaluation (Table VI) on a hand-built pair of sequences whose every count is worked out below."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from qcsa.calibration import ALL_SEQUENCES, FoldCalibration, LlrMap
from qcsa.config import GateConfig, LlrTestConfig, TransferEvaluationConfig
from qcsa.io.scans import ScanStore
from qcsa.report.claims import claim_rows
from qcsa.report.helipr_fixed import AGGREGATE, helipr_rows
from qcsa.scores.storage import ScoreFile
from qcsa.transfer.anchors import TransferAnchors
from qcsa.transfer.evaluation import (
    TRANSFER_POLICIES,
    TransferOutcome,
    TransferSettings,
    anchor_evaluation,
    evaluate_policies,
    policy_outcome,
    qcsa_proposals,
    qcsa_segments,
    read_outcome,
    same_count_top1_accepts,
    top1_accepts,
    write_outcome,
)
from qcsa.transfer.gate import PairedScans

N_QUERY, N_DATABASE = 30, 40
TESTS = LlrTestConfig(accept_llr=6.0, reject_llr=-3.0, pair_quantile_gamma=0.99, generic_null_max_samples=10, seed=0)
GATE = GateConfig(backend="small_gicp", fitness_min=0.7, rmse_max_m=0.15, voxel_m=0.3, max_correspondence_m=1.0,
                  max_iterations=30)  # fmt: skip


def settings(segment_steps="keyframes"):
    return TransferSettings(directions=[1, -1], horizon=(2, 3), representatives=["first", "middle", "last"],
                            top_m=2, segment_steps=segment_steps)  # fmt: skip


def hand_case() -> tuple[ScoreFile, TransferAnchors]:
    """Keyframe k of either sequence lies at x = k m. Query anchors 0 and 10, database anchors every 5.

    Scores are 0.9 except the true diagonal t = q (0.1) and two look-alikes: (0, 30) at 0.5 and (10, 35) at 0.05,
    alone (their neighbours score 0.9). Retrieval (top 2): query 0 -> t 0 (positive), t 30 (hard negative, 30 m);
    query 10 -> t 35 (hard negative, 25 m), t 10 (positive). Reference-positive anchor pairs (< 7.5 m): query 0
    with 0, 5; query 10 with 5, 10, 15: five.
    """
    scores = np.full((N_QUERY, N_DATABASE), 0.9, dtype=np.float32)
    k = np.arange(N_QUERY)
    scores[k, k] = 0.1
    scores[0, 30], scores[10, 35] = 0.5, 0.05
    yaw = np.zeros_like(scores)
    score_file = ScoreFile.from_matrix("desc", "qseq", "dseq", -1, scores, yaw, 4)
    query, database = np.array([0, 10]), np.arange(0, N_DATABASE, 5)
    distance = np.abs(query[:, None] - database[None, :]).astype(np.float64)
    return score_file, TransferAnchors(query, database, distance, distance < 7.5, distance > 20.0)


def linear_map(high, low) -> LlrMap:
    """l(x) linear from ``high`` at x = 0 to ``low`` at x = 1."""
    grid, llr = np.array([0.0, 1.0]), np.array([high, low], dtype=np.float64)
    return LlrMap(grid, llr, np.zeros(2), np.zeros(2), 100, 100, valid=True)


def calibration(query_maxima, test_seq=ALL_SEQUENCES) -> FoldCalibration:
    """Hard-negative map l(x) = 4 - 8x (0.1 -> 3.2, 0.9 -> -3.2, 0.05 -> 3.6, 0.5 -> 0); generic map +4 everywhere."""
    return FoldCalibration(
        test_seq=test_seq, calibration_seqs=("lib01", "lib02"), horizon=(2, 3), hard_negative_llr=linear_map(4, -4),
        generic_llr=linear_map(4, 4), query_maxima=np.sort(np.asarray(query_maxima, dtype=np.float64)),
        pair_statistics=np.zeros(0), warnings=(),
    )  # fmt: skip


# a_delta at delta 0.3 from five maxima: r = ceil(6 * 0.7) = 5, the largest one.
LIBRARY = calibration([1.0, 2.0, 3.0, 4.0, 5.0])


def gate_table(passing):
    """Gate rows of the six representatives (t offset by the 30 query scans); ``passing`` pairs pass."""
    pairs = [(0, 30), (1, 31), (2, 32), (10, 40), (11, 41), (12, 42)]
    fitness = [0.9 if pair in passing else 0.2 for pair in pairs]
    return pd.DataFrame({"q": [q for q, _ in pairs], "t": [t for _, t in pairs], "fitness": fitness,
                         "inlier_rmse": 0.05})  # fmt: skip


def outcomes(calibration_file=LIBRARY, passing=((11, 41),)):
    evaluation = anchor_evaluation(*hand_case(), settings())
    return evaluate_policies(evaluation, calibration_file, delta=0.3, settings=settings(), tests=TESTS,
                             gate_table=gate_table(passing), gate_config=GATE)  # fmt: skip


def test_retrieval_on_anchors_and_labels():
    evaluation = anchor_evaluation(*hand_case(), settings())
    np.testing.assert_array_equal(evaluation.candidate, [[0, 30], [35, 10]])
    np.testing.assert_array_equal(evaluation.positive, [[True, False], [False, True]])
    np.testing.assert_array_equal(evaluation.hard_negative, [[False, True], [True, False]])


def test_qcsa_best_segments_and_representatives_on_the_hand_matrix():
    evaluation = anchor_evaluation(*hand_case(), settings())
    best = qcsa_segments(evaluation, LIBRARY)
    # Query 0: (0,0), (1,1), (2,2) forward, 3 x 3.2. Query 10: the look-alike t 35 gives 3.6 - 3.2 = 0.4 at h 2,
    # the true t 10 (rank 2) 3 x 3.2.
    np.testing.assert_allclose(best.z, [9.6, 9.6])
    np.testing.assert_array_equal(best.rank, [0, 1])
    np.testing.assert_array_equal(best.direction, [1, 1])
    np.testing.assert_array_equal(best.horizon, [3, 3])
    proposals = qcsa_proposals(evaluation, LIBRARY, 0.3, settings())
    assert list(zip(proposals["q"], proposals["t"])) == [(0, 30), (1, 31), (2, 32), (10, 40), (11, 41), (12, 42)]
    np.testing.assert_array_equal(proposals["segment_id"], [0, 0, 0, 1, 1, 1])
    np.testing.assert_allclose(proposals["score"], 0.1)  # the pair's own score (database index without offset)
    assert qcsa_proposals(evaluation, calibration([10.0] * 5), 0.3, settings()).empty  # a_delta 10 > 9.6


def test_every_policy_on_the_hand_case():
    result = outcomes()
    expected = {  # (acc, tp, fp, accepted hard negatives, gate evaluations)
        "top1": (2, 1, 1, 1, 0),  # t 0 and the look-alike t 35
        "top1_same_acc": (1, 0, 1, 1, 0),  # QCSA's one acceptance: the lower-score Top1 pair, t 35 (0.05)
        "llr_vanilla": (4, 2, 2, 2, 0),  # +4 per step: every candidate crosses 6 at its second pair
        "llr_hardneg": (2, 2, 0, 0, 0),  # t 30: 0 then -3.2 rejects; t 35: 3.6, 0.4, -2.8 ends undecided
        "qcsa": (1, 1, 0, 0, 6),  # query 0: no representative passes; query 10 accepts (10, 10)
    }
    assert list(result) == list(TRANSFER_POLICIES)
    for policy, (acc, tp, fp, hn, gate) in expected.items():
        counts, hard = result[policy].counts, result[policy].hard_negatives
        assert (counts.accepted, counts.tp, counts.fp, hard.n_accepted, counts.n_gate_evaluations) == (
            acc, tp, fp, hn, gate), policy  # fmt: skip
        assert (counts.n_positive, counts.n_query_groups, hard.n_hard_negative) == (5, 2, 2)
    top1 = result["top1"]
    assert (top1.counts.recall, top1.counts.fa_per_1k, top1.hard_negatives.rate) == (0.2, 500.0, 0.5)


def test_hn_acc_is_accepted_over_retrieved_hard_negatives():
    evaluation = anchor_evaluation(*hand_case(), settings())
    everything = policy_outcome(evaluation, np.ones((2, 2), dtype=bool))
    assert (everything.hard_negatives.n_hard_negative, everything.hard_negatives.n_accepted) == (2, 2)
    only_far = policy_outcome(evaluation, np.array([[False, True], [False, False]]))
    assert only_far.hard_negatives.rate == 0.5 and only_far.counts.fp == 1
    assert np.isnan(policy_outcome(evaluation, np.zeros((2, 2), dtype=bool)).counts.precision)
    assert policy_outcome(evaluation, np.array([[True, False], [False, True]])).hard_negatives.rate == 0.0


def test_top1_same_acc_keeps_the_lowest_scores_and_matches_qcsa_count():
    evaluation = anchor_evaluation(*hand_case(), settings())
    np.testing.assert_array_equal(same_count_top1_accepts(evaluation, 1), [[False, False], [True, False]])
    np.testing.assert_array_equal(same_count_top1_accepts(evaluation, 2), top1_accepts(evaluation))
    assert not same_count_top1_accepts(evaluation, 0).any()
    with pytest.raises(ValueError, match="cannot match"):
        same_count_top1_accepts(evaluation, 3)
    both = outcomes(passing=((0, 30), (11, 41)))
    assert both["qcsa"].counts.accepted == both["top1_same_acc"].counts.accepted == 2


def test_thresholds_come_from_the_given_library_calibration_only():
    # A planted calibration with a higher a_delta silences QCSA (and so Top1@same-Acc); the LOSO fold of a library
    # sequence is refused: the transfer uses the all-sequences fit and takes no threshold of its own.
    silent = outcomes(calibration([10.0] * 5))
    assert silent["qcsa"].counts.accepted == silent["top1_same_acc"].counts.accepted == 0
    assert silent["qcsa"].counts.n_gate_evaluations == 0
    assert silent["top1"] == outcomes()["top1"]
    with pytest.raises(ValueError, match="all-sequences calibration"):
        outcomes(calibration([1.0, 2.0, 3.0, 4.0, 5.0], test_seq="lib01"))
    # Of the transfer block the evaluation reads one key, and it is no threshold.
    assert set(TransferEvaluationConfig.model_fields) == {"segment_steps"}


def test_anchor_steps_stride_one_query_anchor_on_both_sides():
    score_file, anchors = hand_case()
    evaluation = anchor_evaluation(score_file, anchors, settings("anchors"))
    # query 0, candidate t 0 forward: (0, 0), (10, 10), (20, 20); backward leaves the database at once.
    np.testing.assert_array_equal(evaluation.paths.query_idx[0, 0, 0, :3], [0, 10, 20])
    np.testing.assert_array_equal(evaluation.paths.db_idx[0, 0, 0, :3], [0, 10, 20])
    assert not evaluation.paths.exists[0, 0, 1, 1]
    # query 10 reaches keyframe 30 at its third pair: beyond the 30 query keyframes.
    assert evaluation.paths.exists[1, 1, 0, :3].tolist() == [True, True, False]
    uneven = TransferAnchors(np.array([0, 10, 21]), anchors.database_anchors, np.zeros((3, 8)),
                             np.zeros((3, 8), bool), np.zeros((3, 8), bool))  # fmt: skip
    with pytest.raises(ValueError, match="evenly spaced"):
        anchor_evaluation(score_file, uneven, settings("anchors"))


def test_outcome_file_round_trip(tmp_path):
    path = tmp_path / "outcome.json"
    result = outcomes()
    write_outcome(result, path, descriptor="desc", query_seq="qseq", database_seq="dseq")
    assert read_outcome(path) == TransferOutcome("desc", "qseq", "dseq", result)


def test_table_rows_sum_families_and_feed_the_claims():
    first = TransferOutcome("a", "q1", "d1", outcomes())
    second = TransferOutcome("b", "q1", "d1", outcomes(passing=((0, 30), (11, 41))))
    family, total = helipr_rows([first, second])
    assert len(family) == 5 * 2 * 2 and list(total["policy"]) == list(TRANSFER_POLICIES)
    qcsa = total.set_index("policy").loc["qcsa"]
    assert (qcsa["acc"], qcsa["tp"], qcsa["fp"], qcsa["query_groups"], qcsa["positive_pairs"]) == (3, 3, 0, 4, 10)
    top1 = total.set_index("policy").loc["top1"]
    assert (top1["P"], top1["R"], top1["FA_1k"], top1["hn_acc"], qcsa["gicp_q"]) == (0.5, 0.2, 500.0, 0.5, 3.0)
    table = pd.concat([family, total])
    vi = claim_rows({"helipr_fixed": table}).query("table == 'VI'")
    assert len(vi) == 4 and vi["holds"].isin(["yes", "no"]).all()
    assert (total["descriptor"] == AGGREGATE).all()


class ListScans(ScanStore):
    def __init__(self, name, n):
        super().__init__(Path(name))
        self.n = n

    def __len__(self):
        return self.n

    def load(self, k):
        self._check_index(k)
        return np.full((1, 3), float(k), dtype=np.float32) + (100.0 if self.folder.name == "db" else 0.0)


def test_paired_scans_put_the_database_after_the_query_scans():
    scans = PairedScans(ListScans("query", 3), ListScans("db", 2))
    assert len(scans) == 5
    assert scans.load(2)[0, 0] == 2.0 and scans.load(3)[0, 0] == 100.0 and scans.load(4)[0, 0] == 101.0
    with pytest.raises(IndexError):
        scans.load(5)
