"""The fixed-boundary SPRT and the pair-level quantile of the LLR ablation stages."""

import numpy as np
import pytest

from qcsa.admission.llr_tests import quantile_admissions, sprt_admissions
from qcsa.segments import segment_paths


def _one_candidate_paths(n_max):
    topm_idx = np.full((40, 1), -1)
    topm_idx[20, 0] = 10
    return segment_paths(topm_idx, [1], (1, n_max), exclusion=5)


@pytest.mark.parametrize(
    ("llrs", "accepted"),
    [
        ([4, 4, 4, 1.8], True),  # 13.8 reached at the 4th pair
        ([4, 4, 4, 1.7], False),  # 13.7: undecided at truncation -> reject
        ([-4, -3, 4, 4, 4, 4, 4], False),  # -7 <= -6.9 rejects before the later evidence
        ([-4, 4, 4, 4, 4, 4], True),  # -4 never reaches -6.9; the sum reaches 16 >= 13.8 at the 6th pair
        ([4, 4, 4, 4, -4], True),  # accepts at 16 before anything else
    ],
)
def test_sprt_on_hand_made_llr_sequences(llrs, accepted):
    paths = _one_candidate_paths(len(llrs))
    pair_llr = np.zeros(paths.exists.shape)
    pair_llr[20, 0, 0, :] = llrs
    result = sprt_admissions(paths, pair_llr, accept_llr=13.8, reject_llr=-6.9)
    assert result[20, 0] == accepted
    assert not result[np.arange(40) != 20].any()


def test_sprt_ignores_positions_past_the_path_end():
    topm_idx = np.full((12, 1), -1)
    topm_idx[9, 0] = 2  # only q = 9, 10, 11 exist
    paths = segment_paths(topm_idx, [1], (1, 6), exclusion=5)
    pair_llr = np.full(paths.exists.shape, 4.0)
    assert not sprt_admissions(paths, pair_llr, accept_llr=13.8, reject_llr=-6.9)[9, 0]  # 12 < 13.8


def test_boundaries_must_bracket_zero():
    paths = _one_candidate_paths(3)
    with pytest.raises(ValueError):
        sprt_admissions(paths, np.zeros(paths.exists.shape), accept_llr=-1.0, reject_llr=-6.9)


def test_quantile_admissions():
    statistic = np.array([[1.0, -np.inf], [2.5, 3.0]])
    assert quantile_admissions(statistic, 2.5).tolist() == [[False, False], [True, True]]
    assert not quantile_admissions(statistic, np.inf).any()
