"""Segment paths and scores against a brute-force enumeration of Algorithm 1's paths."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qcsa.scores.retrieval import top_m
from qcsa.segments import best_segments, pair_values, path_scores, segment_paths


def brute_force(llr_matrix, topm_idx, directions, horizon, exclusion):
    """Per query (z, m, s, h) by enumerating every path in (m, s, h) order; strict > keeps the first maximum."""
    n = len(llr_matrix)
    result = []
    for q in range(n):
        best = (-np.inf, -1, 0, 0)
        for m, t in enumerate(topm_idx[q]):
            for s in directions:
                for h in range(horizon[0], horizon[1] + 1):
                    pairs = [(q + i, t + s * i) for i in range(h)]
                    if t < 0 or any(qi >= n or ti < 0 or ti > qi - exclusion for qi, ti in pairs):
                        continue
                    total = sum(llr_matrix[qi, ti] for qi, ti in pairs)
                    if total > best[0]:
                        best = (total, m, s, h)
        result.append(best)
    return result


def random_case(seed, n, m, exclusion):
    rng = np.random.default_rng(seed)
    scores = rng.normal(size=(n, n))
    q, t = np.indices((n, n))
    scores[t > q - exclusion] = np.nan
    topm_idx, _ = top_m(scores, m)
    return scores, topm_idx


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    n=st.integers(1, 40),
    m=st.integers(1, 4),
    exclusion=st.integers(0, 8),
    n_min=st.integers(1, 4),
    extra=st.integers(0, 5),
    directions=st.sampled_from([(1,), (-1,), (1, -1), (-1, 1)]),
)
def test_vectorised_best_segments_equal_brute_force(seed, n, m, exclusion, n_min, extra, directions):
    scores, topm_idx = random_case(seed, n, m, exclusion)
    llr = np.clip(-scores, -1.5, 1.5)  # any function of the score; lower score = more evidence
    horizon = (n_min, n_min + extra)
    paths = segment_paths(topm_idx, directions, horizon, exclusion)
    best = best_segments(paths, path_scores(paths, np.clip(-pair_values(paths, scores), -1.5, 1.5)))
    for q, (z, rank, s, h) in enumerate(brute_force(llr, topm_idx, directions, horizon, exclusion)):
        if np.isinf(z):
            assert np.isinf(best.z[q]) and best.rank[q] == -1 and best.horizon[q] == 0
        else:
            assert best.z[q] == pytest.approx(z, abs=1e-9)
            assert (best.rank[q], best.direction[q], best.horizon[q]) == (rank, s, h)


def test_paths_respect_the_exclusion_and_the_sequence_end():
    # One candidate t = 5 for query 10, exclusion 5: the forward path (10+i, 5+i) keeps t = q - 5;
    # the reverse path (10+i, 5-i) runs out at t < 0 after 6 pairs; the sequence ends at q = 13.
    topm_idx = np.full((14, 1), -1)
    topm_idx[10, 0] = 5
    paths = segment_paths(topm_idx, [1, -1], (1, 8), exclusion=5)
    assert paths.exists[10, 0, 0].tolist() == [True] * 4 + [False] * 4  # q = 10..13
    assert paths.exists[10, 0, 1].tolist() == [True] * 4 + [False] * 4
    assert paths.db_idx[10, 0, 1, :4].tolist() == [5, 4, 3, 2]
    assert not paths.exists[:10].any() and not paths.exists[11:].any()


def test_representatives_are_first_middle_last_of_the_best_segment():
    n, exclusion = 30, 5
    scores = np.full((n, n), 5.0)
    q, t = np.indices((n, n))
    scores[t > q - exclusion] = np.nan
    for i in range(7):  # a strong reverse run from (12, 6): (12+i, 6-i)
        scores[12 + i, 6 - i] = -1.0
    topm_idx, _ = top_m(scores, 2)
    paths = segment_paths(topm_idx, [1, -1], (5, 7), exclusion)
    best = best_segments(paths, path_scores(paths, -pair_values(paths, scores)))
    assert (best.direction[12], best.horizon[12]) == (-1, 7)
    reps = best.representatives(paths, ["first", "middle", "last"])
    mine = reps["anchor"] == 12
    assert list(zip(reps["q"][mine], reps["t"][mine], reps["role"][mine])) == [
        (12, 6, "first"), (15, 3, "middle"), (18, 0, "last")
    ]  # fmt: skip


def test_a_repeated_representative_appears_once():
    n = 12
    scores = np.zeros((n, n))
    q, t = np.indices((n, n))
    scores[t > q - 2] = np.nan
    topm_idx, _ = top_m(scores, 1)
    paths = segment_paths(topm_idx, [1], (1, 1), exclusion=2)
    best = best_segments(paths, path_scores(paths, -pair_values(paths, scores)))
    reps = best.representatives(paths, ["first", "middle", "last"])
    assert len(reps["q"]) == int(best.has_segment.sum())  # h = 1: the three roles are one pair
    assert set(reps["role"]) == {"first"}


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="horizon"):
        segment_paths(np.zeros((3, 1), dtype=int), [1], (4, 2), 0)
    with pytest.raises(ValueError, match="directions"):
        segment_paths(np.zeros((3, 1), dtype=int), [2], (1, 2), 0)
    with pytest.raises(ValueError, match="roles"):
        paths = segment_paths(np.zeros((3, 1), dtype=int), [1], (1, 1), 0)
        best_segments(paths, path_scores(paths, np.zeros(paths.exists.shape))).representatives(paths, ["centre"])
