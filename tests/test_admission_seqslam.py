"""SeqSLAM: contrast enhancement, velocity search and matches against hand-computed and brute-force references."""

from __future__ import annotations

import numpy as np
import pytest

from qcsa.admission.proposals import PROPOSAL_COLUMNS
from qcsa.admission.seqslam import (
    SeqSlamSearch,
    enhance_rows,
    seqslam_matches,
    seqslam_proposals,
    trajectory_costs,
    velocity_steps,
)
from qcsa.admission.top1 import top1_proposals
from qcsa.config import SeqSlamConfig
from qcsa.gate.cache import gate_requests
from qcsa.scores.compute import exclusion_mask
from qcsa.scores.storage import ScoreFile


def seqslam_config(**overrides) -> SeqSlamConfig:
    values = {"sequence_length": 10, "contrast_window": 20, "v_min": 0.8, "v_max": 1.2, "uniqueness_window": 10}
    return SeqSlamConfig(**(values | overrides))


def random_scores(n: int, exclusion: int, seed: int) -> np.ndarray:
    """(n, n) uniform scores in [0.5, 1), NaN outside t <= q - exclusion."""
    scores = np.random.default_rng(seed).uniform(0.5, 1.0, (n, n))
    scores[~exclusion_mask(n, exclusion)] = np.nan
    return scores


def brute_force_enhance(scores: np.ndarray, window: int) -> np.ndarray:
    """Loop reference of the local contrast enhancement (before the global shift)."""
    half = window // 2
    out = np.full(scores.shape, np.nan)
    for q in range(scores.shape[0]):
        for t in range(scores.shape[1]):
            if np.isnan(scores[q, t]):
                continue
            values = scores[q, max(0, t - half) : t + half + 1]
            values = values[~np.isnan(values)]
            if len(values) >= 2:
                flat = values.max() == values.min()
                out[q, t] = 0.0 if flat else (scores[q, t] - values.mean()) / values.std(ddof=1)
    return out


def brute_force_matches(scores: np.ndarray, config: SeqSlamConfig) -> dict[int, tuple[int, float, float]]:
    """Loop reference of SeqSLAM: {q: (t, score, velocity)} of every query with a finite best trajectory."""
    enhanced = brute_force_enhance(scores, config.contrast_window)
    enhanced -= np.nanmin(enhanced)  # the global shift to a minimum of 0
    n_q, n_db = scores.shape
    d_s = config.sequence_length
    steps = [m for m in range(0, 3 * d_s) if config.v_min <= m / d_s <= config.v_max]
    matches = {}
    for q in range(d_s - 1, n_q):
        cost = np.full(n_db, np.inf)
        speed = np.zeros(n_db)
        for t in range(n_db):
            for m in steps:
                offsets = [(j * m) // d_s for j in range(d_s)]
                rows = [t - offsets[-1] + offsets[j] for j in range(d_s)]
                if rows[0] < 0:
                    continue
                values = [enhanced[q - d_s + 1 + j, rows[j]] for j in range(d_s)]
                total = np.inf if np.isnan(values).any() else float(np.sum(values))
                if total < cost[t]:
                    cost[t], speed[t] = total, m / d_s
        best = int(np.argmin(cost))
        if not np.isfinite(cost[best]):
            continue
        far = [cost[t] for t in range(n_db) if abs(t - best) > config.uniqueness_window // 2]
        second = min(far, default=np.inf)
        score = cost[best] / second if np.isfinite(second) and second > 0 else 1.0
        matches[q] = (best, score, speed[best])
    return matches


def test_contrast_enhancement_matches_a_hand_computed_window():
    row = np.array([[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]])
    enhanced = enhance_rows(row, window=4)  # +-2 columns
    # t=0: window [1, 2, 3], mean 2, std 1 -> -1.
    # t=1: window [1, 2, 3, 4], mean 2.5, std sqrt(5/3) -> -0.3873; t=2: [1..5] and t=3: [2..6] -> 0;
    # t=4: [3, 4, 5, 6] -> +0.3873; t=5: [4, 5, 6] -> +1.
    expected = np.array([-1.0, -0.5 / np.sqrt(5 / 3), 0.0, 0.0, 0.5 / np.sqrt(5 / 3), 1.0])
    np.testing.assert_allclose(enhanced[0], expected, atol=1e-12)


def test_contrast_enhancement_skips_invalid_entries_and_matches_brute_force():
    row = np.array([[1.0, np.nan, 3.0, 4.0, np.nan, np.nan]])
    enhanced = enhance_rows(row, window=4)
    # t=0: valid [1, 3] (mean 2, std sqrt 2); t=2: [1, 3, 4]; t=3: [3, 4]; NaN stays NaN.
    raw = np.array([-1 / np.sqrt(2), np.nan, (3 - 8 / 3) / np.std([1, 3, 4], ddof=1), 1 / np.sqrt(2)])
    np.testing.assert_allclose(enhanced[0, :4], raw, atol=1e-12)
    assert np.isnan(enhanced[0, [1, 4, 5]]).all()
    scores = random_scores(40, exclusion=5, seed=3)
    scores[20:, 2:12] = 1 / 3  # flat windows: 0, whatever the roundoff of the running sums
    np.testing.assert_allclose(enhance_rows(scores, 6), brute_force_enhance(scores, 6), atol=1e-10)
    with pytest.raises(ValueError, match="at least 2"):
        enhance_rows(scores, 1)


def test_velocity_steps_are_the_integer_speeds_inside_the_range():
    assert velocity_steps(10, 0.8, 1.2) == [8, 9, 10, 11, 12]
    assert velocity_steps(4, 0.8, 1.2) == [4]
    with pytest.raises(ValueError, match="no velocity"):
        velocity_steps(2, 0.6, 0.9)


def test_matches_equal_the_brute_force_reference():
    config = seqslam_config(sequence_length=4, contrast_window=6, v_min=0.5, v_max=1.5, uniqueness_window=4)
    scores = random_scores(45, exclusion=6, seed=7)
    scores[30:40, 3:13] -= 0.4 * np.eye(10)  # a planted revisit
    matches = seqslam_matches(scores, config)
    reference = brute_force_matches(scores, config)
    assert matches.q.tolist() == sorted(reference)
    assert matches.t.tolist() == [reference[q][0] for q in matches.q]
    np.testing.assert_allclose(matches.score, [reference[q][1] for q in matches.q], atol=1e-12)
    np.testing.assert_allclose(matches.velocity, [reference[q][2] for q in matches.q])
    assert ((matches.score >= 0) & (matches.score <= 1)).all()


@pytest.mark.parametrize("velocity", [1.0, 0.8, 1.2])
def test_planted_diagonal_is_found_at_its_velocity(velocity):
    n, exclusion, q0, t0 = 130, 25, 60, 5
    scores = random_scores(n, exclusion, seed=11)
    queries = np.arange(q0, 120)
    line = t0 + np.floor((queries - q0) * velocity + 1e-9).astype(int)
    scores[queries, line] = 0.05
    matches = seqslam_matches(scores, seqslam_config())
    found = dict(zip(matches.q.tolist(), zip(matches.t.tolist(), matches.velocity.tolist(), matches.score.tolist())))
    d_s = 10
    # Queries whose whole window lies on the line, in phase with the velocity's integer steps.
    aligned = [q for q in range(q0 + d_s - 1, 120) if round((q - d_s + 1 - q0) * velocity, 9) % 1 == 0]
    assert len(aligned) >= 5
    for q in aligned:
        t, v, score = found[q]
        assert t == line[q - q0] and v == pytest.approx(velocity) and score < 0.5
    # Every query whose window lies on the line matches it within one keyframe.
    for q in range(q0 + d_s - 1, 120):
        assert abs(found[q][0] - line[q - q0]) <= 1


def test_recent_frames_are_never_matched():
    n, exclusion = 90, 25
    config = seqslam_config()
    scores = random_scores(n, exclusion, seed=5)
    # A perfect diagonal right next to the exclusion boundary: slow trajectories ending there would cross it.
    q = np.arange(40, n)
    scores[q, q - exclusion] = 0.01
    matches = seqslam_matches(scores, config)
    assert len(matches.q) and (matches.t <= matches.q - exclusion).all()
    # The best trajectory of every match stays inside the valid past (a NaN would make it infinite).
    cost, _ = trajectory_costs(enhance_rows(scores, config.contrast_window), 10, velocity_steps(10, 0.8, 1.2))
    assert np.isinf(cost[~exclusion_mask(n, exclusion)]).all()
    assert np.isfinite(matches.cost).all()
    # Within-exclusion frames are NaN in a score file and so never proposed.
    unmasked = np.random.default_rng(0).uniform(0.5, 1.0, (n, n))
    unmasked[np.arange(30, n), np.arange(30, n) - 3] = 0.0  # look-alike recent frames
    unmasked[~exclusion_mask(n, exclusion)] = np.nan
    proposals = seqslam_proposals(seqslam_matches(unmasked, config), "s", exclusion, "toy/s")
    assert ((proposals["q"] - proposals["t"]) >= exclusion).all()
    inside = seqslam_matches(unmasked, config)
    inside = type(inside)(inside.q, inside.q - 1, inside.score, inside.cost, inside.velocity, inside.yaw)
    with pytest.raises(ValueError, match="toy/s: a SeqSLAM match lies within the 25-frame exclusion"):
        seqslam_proposals(inside, "s", exclusion, "toy/s")


def test_proposals_carry_the_descriptor_yaw_and_share_the_gate_with_top1():
    n, exclusion = 80, 25
    scores = random_scores(n, exclusion, seed=2).astype(np.float32)
    q = np.arange(50, n)
    scores[q, q - 40] = 0.01
    yaw = np.random.default_rng(1).uniform(-np.pi, np.pi, (n, n)).astype(np.float32)
    score_file = ScoreFile.from_matrix("toy", "s", "s", exclusion, scores, yaw, m=4)
    proposals = seqslam_proposals(seqslam_matches(scores, seqslam_config(), yaw), "s", exclusion, "toy/s")
    assert list(proposals.columns) == list(PROPOSAL_COLUMNS)
    assert (proposals["role"] == "seqslam").all() and (proposals["rank"] == 1).all()
    assert not proposals.duplicated(["q"]).any()
    np.testing.assert_array_equal(proposals["yaw"], yaw[proposals["q"], proposals["t"]].astype(np.float64))
    top1 = top1_proposals(score_file)
    shared = proposals.merge(top1, on=["q", "t"])
    assert len(shared) > 10  # the planted diagonal is both Top1's and SeqSLAM's choice
    pairs, _ = gate_requests([top1, proposals], "s")  # one request per pair, same initial yaw
    union = {tuple(p) for p in top1[["q", "t"]].to_numpy()} | {tuple(p) for p in proposals[["q", "t"]].to_numpy()}
    assert len(pairs) == len(union)


@pytest.mark.parametrize("block", [1, 3, 17, 500])
def test_blocks_of_any_size_give_the_matches_of_one_pass(block):
    n, exclusion = 120, 25
    scores = random_scores(n, exclusion, seed=4)
    q = np.arange(60, n)
    scores[q, q - 50] = 0.02
    yaw = np.random.default_rng(3).uniform(-np.pi, np.pi, (n, n))
    whole = seqslam_matches(scores, seqslam_config(), yaw, block=n)
    blocked = seqslam_matches(scores, seqslam_config(), yaw, block=block)
    for field in ("q", "t", "velocity", "yaw"):
        np.testing.assert_array_equal(getattr(blocked, field), getattr(whole, field))
    np.testing.assert_allclose(blocked.score, whole.score, rtol=1e-12)
    # Every query whose window's first row q - 9 has two valid past pairs (its contrast window): q >= 35.
    np.testing.assert_array_equal(whole.q, np.arange(9 + exclusion + 1, n))
    # Rows left out (as score_blocks skips blocks with no valid pair) are invalid rows; only their prefix is.
    search = SeqSlamSearch(n, seqslam_config())
    search.add_rows(25, scores[25:70, :45], yaw[25:70, :45])  # rows 0-24 have no valid past
    search.add_rows(70, scores[70:], yaw[70:])
    skipped = search.matches()
    np.testing.assert_array_equal(skipped.q, whole.q)
    np.testing.assert_array_equal(skipped.t, whole.t)
    with pytest.raises(ValueError, match="in order"):
        search.add_rows(60, scores[60:61])
