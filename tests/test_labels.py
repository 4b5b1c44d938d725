"""Reference labels (paper Sec. IV-B) on hand-built trajectories and brute-force references."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qcsa.config import LabelsConfig
from qcsa.io.sequence import keyframe_table
from qcsa.labels import (
    Direction,
    LabelsFormatError,
    MotionClusterTracker,
    OverlapClass,
    ReferenceLabels,
    classify_overlap,
    labels_from_keyframes,
    likelihood_sample_masks,
    motion_clusters,
    positive_cluster_pairs,
    reference_loop_pairs,
    reference_segments,
)
from qcsa.poses import yaw_to_quaternion

# The paper's values (config/config.yaml holds the same defaults).
PAPER = LabelsConfig(
    loop_max_distance_m=0.5,
    loop_max_rotation_deg=12.0,
    loop_min_time_gap_s=30.0,
    loop_min_path_gap_m=3.0,
    cluster_size_m=0.25,
    overlap_min_pairs=5,
    overlap_max_gap=2,
    hard_negative_min_cluster_gap=1,
)


def _table(xy, yaw_deg, dt=1.0):
    """Keyframe table of planar keyframes (z = 0), one every ``dt`` seconds."""
    xy = np.asarray(xy, dtype=np.float64)
    n = len(xy)
    pose = np.column_stack([xy, np.zeros(n), yaw_to_quaternion(np.deg2rad(yaw_deg))])
    return keyframe_table(np.arange(n), dt * np.arange(n), pose, pose)


def _legs(*legs):
    """Concatenate (xy, yaw_deg) legs."""
    return np.concatenate([xy for xy, _ in legs]), np.concatenate([yaw for _, yaw in legs])


def _leg(start, step, count, yaw):
    start, step = np.asarray(start, float), np.asarray(step, float)
    return start + step * np.arange(count)[:, None], np.full(count, float(yaw))


def _same_direction_revisit(offset=0.0, yaw_offset_deg=0.0, dt=1.0):
    """Drive east along y=0, loop round a 5 m x 10 m block, drive east again along y=offset.

    k 0..10  pass 1: (0.5 i, 0), heading 0
    k 11..30 north:  (5, 0.5 .. 10), heading 90
    k 31..40 west:   (4.5 .. 0, 10), heading 180
    k 41..59 south:  (0, 9.5 .. 0.5), heading 270
    k 60..70 pass 2: (0.5 i, offset), heading yaw_offset
    Keyframes are 0.5 m apart, so each is its own 0.25 m cluster (for offset 0).
    """
    xy, yaw = _legs(
        _leg((0, 0), (0.5, 0), 11, 0),
        _leg((5, 0.5), (0, 0.5), 20, 90),
        _leg((4.5, 10), (-0.5, 0), 10, 180),
        _leg((0, 9.5), (0, -0.5), 19, 270),
        _leg((0, offset), (0.5, 0), 11, yaw_offset_deg),
    )
    return _table(xy, yaw, dt)


# Any rotation passes (the SO(3) angle is at most 180 deg).
NO_ROTATION_RULE = PAPER.model_copy(update={"loop_max_rotation_deg": 190.0})


def _pairs(table, config=PAPER):
    return labels_from_keyframes(table, config).loop_pairs


# Pass-2 keyframe 60+i sits on pass-1 keyframe i (0 m, 0 deg, 60 s, ~30 m of path):
# 11 pairs. Its neighbours 60+i±1 are exactly 0.5 m away: not "below 0.5 m". The legs
# meet the passes only at 90 deg heading differences or within a few seconds.
SAME_DIRECTION_PAIRS = np.array([(60 + i, i) for i in range(11)])


def test_same_direction_revisit_gives_the_overlying_pairs():
    np.testing.assert_array_equal(_pairs(_same_direction_revisit()), SAME_DIRECTION_PAIRS)


def test_lateral_offset_below_distance_keeps_pairs_and_at_or_beyond_removes_them():
    # 0.4 m lateral: (x, 0.4) vs (x, 0) is 0.4 m; diagonal neighbours are 0.64 m away.
    # Pass 2's end (5, 0.4) is 0.1 m from the north leg's (5, 0.5) but 90 deg off.
    pairs = _pairs(_same_direction_revisit(offset=0.4))
    np.testing.assert_array_equal(pairs, SAME_DIRECTION_PAIRS)
    # Exactly 0.5 m is not "below 0.5 m"; 0.6 m is a near miss.
    assert len(_pairs(_same_direction_revisit(offset=0.5))) == 0
    assert len(_pairs(_same_direction_revisit(offset=0.6))) == 0


def test_rotation_offset_within_12_degrees_keeps_pairs():
    np.testing.assert_array_equal(
        _pairs(_same_direction_revisit(yaw_offset_deg=11.0)), SAME_DIRECTION_PAIRS
    )
    assert len(_pairs(_same_direction_revisit(yaw_offset_deg=13.0))) == 0


def test_revisit_under_30_seconds_gives_no_pairs():
    # 60 keyframes later: 0.4 s apart -> 24 s (too soon); 0.5 s apart -> exactly 30 s (kept).
    assert len(_pairs(_same_direction_revisit(dt=0.4))) == 0
    np.testing.assert_array_equal(_pairs(_same_direction_revisit(dt=0.5)), SAME_DIRECTION_PAIRS)


def _reverse_revisit():
    """East along y=0, up x=5 and straight back down, then west along y=0 (opposite heading).

    k 0..10  pass 1: (0.5 i, 0), heading 0
    k 11..30 north:  (5, 0.5 .. 10), heading 90
    k 31..49 south:  (5, 9.5 .. 0.5), heading 270
    k 50..60 pass 2: (5 - 0.5 i, 0), heading 180
    """
    xy, yaw = _legs(
        _leg((0, 0), (0.5, 0), 11, 0),
        _leg((5, 0.5), (0, 0.5), 20, 90),
        _leg((5, 9.5), (0, -0.5), 19, 270),
        _leg((5, 0), (-0.5, 0), 11, 180),
    )
    return _table(xy, yaw)


def test_reverse_revisit_is_excluded_by_the_rotation_rule():
    table = _reverse_revisit()
    assert len(_pairs(table)) == 0
    # The same places do coincide: without the 12 deg rule, pass 2 (50+i) lies on pass 1
    # (10-i), 40+2i s later, and the south leg (50-j) on the north leg (10+j) for j<=5
    # (40-2j >= 30 s); both at 180 deg. Together one reverse (anti-diagonal) run.
    labels = labels_from_keyframes(table, NO_ROTATION_RULE)
    expected = sorted(
        [(50 + i, 10 - i) for i in range(11)] + [(50 - j, 10 + j) for j in range(1, 6)]
    )
    np.testing.assert_array_equal(labels.loop_pairs, expected)
    np.testing.assert_array_equal(labels.segment_id, np.zeros(16))
    np.testing.assert_array_equal(labels.segment_direction, [Direction.REVERSE])


def test_path_gap_rule():
    # Crawling east: keyframes 0.125 m and 10 s apart. Within 0.5 m: |q-t| <= 3;
    # 30 s minimum: |q-t| >= 3. So only (t+3, t), whose path gap is 0.375 m.
    table = _table(np.column_stack([0.125 * np.arange(21), np.zeros(21)]), np.zeros(21), dt=10.0)
    assert len(_pairs(table)) == 0  # 0.375 m < 3.0 m
    crawl = [(t + 3, t) for t in range(18)]
    np.testing.assert_array_equal(
        _pairs(table, PAPER.model_copy(update={"loop_min_path_gap_m": 0.375})), crawl
    )
    assert len(_pairs(table, PAPER.model_copy(update={"loop_min_path_gap_m": 0.5}))) == 0


def test_labels_of_the_same_direction_revisit():
    labels = labels_from_keyframes(_same_direction_revisit(), PAPER)
    np.testing.assert_array_equal(labels.cluster_id, np.arange(71))  # 0.5 m steps
    np.testing.assert_array_equal(labels.positive_cluster_pairs, SAME_DIRECTION_PAIRS)
    np.testing.assert_array_equal(labels.segment_id, np.zeros(11))
    np.testing.assert_array_equal(labels.segment_direction, [Direction.FORWARD])


def test_reference_loop_pairs_direct_arguments():
    position = np.array([[0.0, 0, 0], [10, 0, 0], [0.3, 0, 5.0]])  # z ignored for distance
    quaternion = yaw_to_quaternion(np.zeros(3))
    pairs = reference_loop_pairs(
        position, quaternion, np.array([0.0, 20, 40]),
        max_distance_m=0.5, max_rotation_deg=12, min_time_gap_s=30, min_path_gap_m=3,
    )
    np.testing.assert_array_equal(pairs, [[2, 0]])


# --------------------------------------------------------------------------- motion clusters


def _clusters_plain(arc, size):
    """Greedy clustering written out: a new cluster when arc - arc(cluster start) >= size."""
    ids, current, start = [], 0, arc[0]
    for s in arc:
        if s - start >= size:
            current, start = current + 1, s
        ids.append(current)
    return ids


def test_motion_clusters_by_hand():
    # Path lengths 0, .125, .25, .3125, .5, .5, 1.0, 1.125 with 0.25 m clusters:
    # 0 starts c0; .25 reaches it -> c1 from .25; .5 -> c2 from .5; 1.0 -> c3.
    arc = np.array([0, 0.125, 0.25, 0.3125, 0.5, 0.5, 1.0, 1.125])
    position = np.column_stack([arc, np.zeros((8, 2))])
    clusters = motion_clusters(position, cluster_size_m=0.25)
    np.testing.assert_array_equal(clusters, [0, 0, 1, 1, 2, 2, 3, 3])


@settings(max_examples=200, deadline=None)
@given(
    steps=st.lists(st.integers(0, 12), min_size=0, max_size=40),
    axes=st.lists(st.booleans(), min_size=40, max_size=40),
    size_sixteenths=st.integers(1, 8),
)
def test_motion_clusters_match_plain_greedy(steps, axes, size_sixteenths):
    # Axis-aligned steps in sixteenths of a metre keep every path length exact.
    step = np.array(steps, dtype=np.float64) / 16
    moves = np.zeros((len(steps), 3))
    moves[np.arange(len(steps)), np.array(axes[: len(steps)], dtype=int)] = step
    position = np.concatenate([np.zeros((1, 3)), np.cumsum(moves, axis=0)])
    arc = np.concatenate([[0.0], np.cumsum(step)])
    size = size_sixteenths / 16
    np.testing.assert_array_equal(
        motion_clusters(position, cluster_size_m=size), _clusters_plain(arc, size)
    )


def test_motion_clusters_equal_the_tracker_fed_one_position_at_a_time():
    # Real-valued steps: the batch path lengths must be the tracker's to the last bit for the ids to agree.
    rng = np.random.default_rng(3)
    for n, size in ((0, 0.7), (1, 0.7), (2, 0.0), (60, 0.7), (400, 2.5)):
        position = np.cumsum(rng.normal(scale=0.4, size=(n, 3)), axis=0)
        tracker = MotionClusterTracker(size)
        expected = np.array([tracker.add(p) for p in position], dtype=np.int64)
        clusters = motion_clusters(position, cluster_size_m=size)
        assert clusters.dtype == np.int64
        np.testing.assert_array_equal(clusters, expected)
        assert tracker.cluster_id == clusters.tolist()

# --------------------------------------------------------------------------- segments


def _flood_fill(pairs):
    """Components of the 8-neighbourhood graph, as sets, by breadth-first search."""
    remaining, components = set(pairs), []
    for seed in sorted(pairs):
        if seed not in remaining:
            continue
        remaining.discard(seed)
        component, queue = {seed}, deque([seed])
        while queue:
            a, b = queue.popleft()
            for da in (-1, 0, 1):
                for db in (-1, 0, 1):
                    if (a + da, b + db) in remaining:
                        remaining.discard((a + da, b + db))
                        component.add((a + da, b + db))
                        queue.append((a + da, b + db))
        components.append(component)  # seeds are visited in raster order
    return components


def _direction_plain(component):
    n = len(component)
    sum_a = sum(a for a, _ in component)
    sum_b = sum(b for _, b in component)
    sum_ab = sum(a * b for a, b in component)
    covariance = n * sum_ab - sum_a * sum_b
    return (covariance > 0) - (covariance < 0)


def test_reference_segments_by_hand():
    # (5,0) (6,1) (7,1) (7,2): one forward run; (9,3) is 2 clusters from (7,2): alone;
    # (12,6) (13,5) (14,4): c_t falls as c_q rises: reverse.
    pairs = np.array([(5, 0), (6, 1), (7, 1), (7, 2), (9, 3), (12, 6), (13, 5), (14, 4)])
    segment_id, direction = reference_segments(pairs)
    np.testing.assert_array_equal(segment_id, [0, 0, 0, 0, 1, 2, 2, 2])
    np.testing.assert_array_equal(
        direction, [Direction.FORWARD, Direction.UNDIRECTED, Direction.REVERSE]
    )


@settings(max_examples=200, deadline=None)
@given(st.sets(st.tuples(st.integers(0, 9), st.integers(0, 9)), max_size=40))
def test_reference_segments_match_flood_fill(pair_set):
    pairs = np.array(sorted(pair_set), dtype=np.int64).reshape(-1, 2)
    segment_id, direction = reference_segments(pairs)
    expected = _flood_fill([tuple(p) for p in pairs.tolist()])
    found = [set() for _ in range(len(direction))]
    for (a, b), s in zip(pairs.tolist(), segment_id.tolist()):
        found[s].add((a, b))
    assert found == expected
    assert direction.tolist() == [_direction_plain(c) for c in expected]


def test_positive_cluster_pairs_deduplicate_keyframe_pairs():
    cluster_id = np.array([0, 0, 1, 1, 2, 3, 3])
    loops = np.array([(4, 0), (4, 1), (5, 2), (6, 3), (6, 0)])
    pairs = positive_cluster_pairs(loops, cluster_id)
    np.testing.assert_array_equal(pairs, [(2, 0), (3, 0), (3, 1)])


# --------------------------------------------------------------------------- overlap rule


def _labels(cluster_id, pairs):
    pairs = np.array(sorted(set(pairs)), dtype=np.int64).reshape(-1, 2)
    segment_id, direction = reference_segments(pairs)
    loops = np.zeros((0, 2), dtype=np.int64)
    cluster_id = np.asarray(cluster_id, dtype=np.int64)
    return ReferenceLabels(cluster_id, loops, pairs, segment_id, direction)


def _band_labels(matched_positions):
    """60 keyframes, one per cluster. Line B (40+i, i+1), i<20, is always positive and
    holds the segment together; line A (40+i, i) is positive only at ``matched_positions``.
    The candidate path (40+i, i) therefore matches exactly those positions."""
    pairs = [(40 + i, i + 1) for i in range(20)] + [(40 + i, i) for i in matched_positions]
    return _labels(np.arange(60), pairs)


def _path(q0, t0, s, h=11):
    i = np.arange(h)
    return (q0 + i)[None], (t0 + s * i)[None]


def _classify(labels, q, t, valid=None):
    classes, matched = classify_overlap(
        labels, q, t, valid, min_pairs=PAPER.overlap_min_pairs, max_gap=PAPER.overlap_max_gap
    )
    return OverlapClass(int(classes[0])), int(matched[0])


def test_five_matches_with_a_two_cluster_gap_overlap():
    # Matches at 0 1 2 _ _ 5 6: from 2 to 5 skips clusters 3, 4 (gap 2): one run of 5.
    labels = _band_labels([0, 1, 2, 5, 6])
    assert labels.n_segments == 1
    assert _classify(labels, *_path(40, 0, +1)) == (OverlapClass.OVERLAP, 5)


def test_a_three_cluster_gap_breaks_the_run():
    # Matches at 0 1 2 _ _ _ 6 7: the gap 3..5 breaks it into runs of 3 and 2.
    labels = _band_labels([0, 1, 2, 6, 7])
    assert _classify(labels, *_path(40, 0, +1)) == (OverlapClass.AMBIGUOUS, 3)


def test_four_matches_are_ambiguous_and_none_is_a_hard_negative():
    labels = _band_labels([0, 1, 2, 3])
    assert _classify(labels, *_path(40, 0, +1)) == (OverlapClass.AMBIGUOUS, 4)
    # (40+i, 20+i) is 19 clusters off line B: nothing positive.
    assert _classify(labels, *_path(40, 20, +1)) == (OverlapClass.HARD_NEGATIVE, 0)


def test_validity_mask_and_direction():
    labels = _band_labels([])
    q, t = _path(40, 1, +1)  # along line B: all 11 match
    assert _classify(labels, q, t) == (OverlapClass.OVERLAP, 11)
    valid = (np.arange(11) < 4)[None]
    assert _classify(labels, q, t, valid) == (OverlapClass.AMBIGUOUS, 4)
    # A reverse path (40+i, 11-i) crosses line B once, at i = 5: (45, 6).
    assert _classify(labels, *_path(40, 11, -1)) == (OverlapClass.AMBIGUOUS, 1)


def test_repeated_cluster_pairs_count_once():
    # Two keyframes per cluster; keyframes 40..49 vs 0..9 give cluster pairs
    # (20+i//2, i//2): 5 distinct pairs, each seen twice.
    labels = _labels(np.arange(60) // 2, [(20 + c, c) for c in range(10)])
    assert _classify(labels, *_path(40, 0, +1, h=10)) == (OverlapClass.OVERLAP, 5)


def test_runs_do_not_join_across_segments():
    # Segment 0 covers positions 0-2, segment 1 positions 4-6 (two clusters apart, so
    # not 8-connected): runs of 3 each, never 6.
    labels = _labels(np.arange(60), [(40 + i, i) for i in (0, 1, 2, 4, 5, 6)])
    assert labels.n_segments == 2
    assert _classify(labels, *_path(40, 0, +1)) == (OverlapClass.AMBIGUOUS, 3)


def test_out_of_range_valid_index_is_an_error():
    labels = _band_labels([0])
    with pytest.raises(ValueError, match="out of range"):
        _classify(labels, *_path(55, 0, +1))
    valid = (np.arange(11) < 5)[None]  # 55..59 only: in range
    assert _classify(labels, *_path(55, 0, +1), valid)[0] == OverlapClass.HARD_NEGATIVE


def _matched_plain(c_q, c_t, valid, segment_of_pair, max_gap):
    """Longest run of distinct in-segment cluster pairs, one segment at a time."""
    pairs = [(a, b) for a, b, v in zip(c_q, c_t, valid) if v]
    best = 0
    for segment in {segment_of_pair.get((max(p), min(p))) for p in pairs} - {None}:
        run, last = set(), None
        for p in pairs:
            if segment_of_pair.get((max(p), min(p))) != segment:
                continue
            if last is not None and max(abs(p[0] - last[0]), abs(p[1] - last[1])) - 1 > max_gap:
                run = set()
            run.add(p)
            last = p
            best = max(best, len(run))
    return best


@st.composite
def _overlap_cases(draw):
    steps = draw(st.lists(st.integers(0, 1), min_size=1, max_size=30))
    cluster_id = np.concatenate([[0], np.cumsum(steps)])
    n, n_clusters = len(cluster_id), int(cluster_id[-1]) + 1
    lower = st.tuples(st.integers(0, n_clusters - 1), st.integers(0, n_clusters - 1)).map(
        lambda p: (max(p), min(p))
    )
    pairs = draw(st.sets(lower, max_size=40))
    # Plus up to two holed diagonal or anti-diagonal runs, so that long matches and
    # nearby segments occur too.
    holed = st.lists(st.booleans(), min_size=n_clusters, max_size=n_clusters)
    for (a0, b0), slope, holes in draw(
        st.lists(st.tuples(lower, st.sampled_from([1, -1]), holed), max_size=2)
    ):
        for k, hole in enumerate(holes):
            a, b = a0 + k, b0 + slope * k
            if not hole and a < n_clusters and 0 <= b < n_clusters:
                pairs.add((max(a, b), min(a, b)))
    horizon = draw(st.integers(1, 11))
    n_paths = draw(st.integers(1, 12))
    q0 = np.array(draw(st.lists(st.integers(-3, n + 2), min_size=n_paths, max_size=n_paths)))
    t0 = np.array(draw(st.lists(st.integers(-3, n + 2), min_size=n_paths, max_size=n_paths)))
    s = np.array(draw(st.lists(st.sampled_from([1, -1]), min_size=n_paths, max_size=n_paths)))
    mask = draw(st.lists(st.booleans(), min_size=n_paths * horizon, max_size=n_paths * horizon))
    i = np.arange(horizon)
    q_idx, t_idx = q0[:, None] + i, t0[:, None] + s[:, None] * i
    in_range = (q_idx >= 0) & (q_idx < n) & (t_idx >= 0) & (t_idx < n)
    valid = np.array(mask).reshape(n_paths, horizon) & in_range
    return cluster_id, pairs, q_idx, t_idx, valid, draw(st.integers(1, 6)), draw(st.integers(0, 3))


@settings(max_examples=300, deadline=None)
@given(_overlap_cases())
def test_vectorised_overlap_matches_plain_reference(case):
    cluster_id, pairs, q_idx, t_idx, valid, min_pairs, max_gap = case
    labels = _labels(cluster_id, pairs)
    classes, matched = classify_overlap(
        labels, q_idx, t_idx, valid, min_pairs=min_pairs, max_gap=max_gap
    )
    segment_of_pair = dict(
        zip(map(tuple, labels.positive_cluster_pairs.tolist()), labels.segment_id.tolist())
    )
    for p in range(len(q_idx)):
        c_q = cluster_id[np.where(valid[p], q_idx[p], 0)].tolist()
        c_t = cluster_id[np.where(valid[p], t_idx[p], 0)].tolist()
        expected = _matched_plain(c_q, c_t, valid[p].tolist(), segment_of_pair, max_gap)
        assert matched[p] == expected
        if expected >= min_pairs:
            assert classes[p] == OverlapClass.OVERLAP
        elif expected > 0:
            assert classes[p] == OverlapClass.AMBIGUOUS
        else:
            assert classes[p] == OverlapClass.HARD_NEGATIVE


# --------------------------------------------------------------------------- lookups, samples


def test_lookup_is_unordered_and_marks_negatives():
    labels = _labels(np.arange(10), [(5, 0), (6, 1), (9, 2)])
    segment = labels.segment_of([5, 0, 6, 9, 7], [0, 5, 1, 2, 0])
    np.testing.assert_array_equal(segment, [0, 0, 0, 1, -1])
    np.testing.assert_array_equal(labels.is_positive([[9, 2]], [[2, 9]]), [[True, True]])
    with pytest.raises(ValueError, match="cluster id out of range"):
        labels.segment_of([10], [0])
    np.testing.assert_array_equal(labels.clusters_of([[9, 0]]), [[9, 0]])


def test_no_revisit_gives_empty_labels(tmp_path):
    table = _table(np.column_stack([0.5 * np.arange(9), np.zeros(9)]), np.zeros(9))
    labels = labels_from_keyframes(table, PAPER)
    assert labels.loop_pairs.shape == labels.positive_cluster_pairs.shape == (0, 2)
    assert labels.n_segments == 0 and labels.segments() == []
    assert not labels.is_positive([3], [0]).any()
    path = tmp_path / "empty.npz"
    labels.save(path)
    assert ReferenceLabels.load(path).positive_cluster_pairs.shape == (0, 2)


def test_likelihood_sample_masks():
    # Clusters = keyframes // 2; (5, 1) is the only positive cluster pair.
    labels = _labels(np.arange(12) // 2, [(5, 1)])
    q = np.array([[10, 11, 10, 11, 10]])
    t = np.array([[2, 3, 8, 6, 0]])  # cluster pairs (5,1) (5,1) (5,4) (5,3) (5,0)
    valid = np.array([[True, False, True, True, True]])
    positive, hard_negative = likelihood_sample_masks(
        labels, q, t, valid, min_cluster_gap=PAPER.hard_negative_min_cluster_gap
    )
    np.testing.assert_array_equal(positive, [[True, False, False, False, False]])
    # (5,4) is adjacent (|5-4| = 1): neither sample; (5,3) and (5,0) are hard negatives.
    np.testing.assert_array_equal(hard_negative, [[False, False, False, True, True]])


# --------------------------------------------------------------------------- file format


def test_save_load_roundtrip(tmp_path):
    labels = labels_from_keyframes(_reverse_revisit(), NO_ROTATION_RULE)
    path = tmp_path / "labels" / "seq.npz"
    labels.save(path)
    assert [p.name for p in path.parent.iterdir()] == ["seq.npz"]
    loaded = ReferenceLabels.load(path)
    keys = ("cluster_id", "loop_pairs", "positive_cluster_pairs", "segment_id", "segment_direction")
    for key in keys:
        np.testing.assert_array_equal(getattr(loaded, key), getattr(labels, key))
    assert loaded.segment_direction.dtype == np.int8
    assert [s.tolist() for s in loaded.segments()] == [labels.positive_cluster_pairs.tolist()]


def _write(path, **overrides):
    arrays = {
        "cluster_id": np.arange(5),
        "loop_pairs": np.array([[4, 0]]),
        "positive_cluster_pairs": np.array([[4, 0]]),
        "segment_id": np.array([0]),
        "segment_direction": np.array([0], dtype=np.int8),
    }
    arrays.update(overrides)
    np.savez(path, **{k: v for k, v in arrays.items() if v is not None})


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"segment_id": None}, "missing keys \\['segment_id'\\]"),
        ({"loop_pairs": np.array([4, 0])}, "'loop_pairs' must be of shape \\(n, 2\\)"),
        ({"cluster_id": np.array([0, 2, 3])}, "'cluster_id' must be non-empty"),
        ({"positive_cluster_pairs": np.array([[5, 0]])}, "'positive_cluster_pairs' must be"),
        ({"segment_id": np.array([0, 0])}, "'segment_id' must be of length 1"),
        ({"loop_pairs": np.array([[0.5, 0.0]])}, "'loop_pairs' must be an integer array"),
    ],
)
def test_load_names_file_and_key(tmp_path, overrides, message):
    path = tmp_path / "bad.npz"
    _write(path, **overrides)
    with pytest.raises(LabelsFormatError, match=message) as error:
        ReferenceLabels.load(path)
    assert str(path) in str(error.value)


def test_load_unreadable_or_missing_file(tmp_path):
    with pytest.raises(LabelsFormatError, match="not found"):
        ReferenceLabels.load(tmp_path / "none.npz")
    (tmp_path / "junk.npz").write_text("not a zip")
    with pytest.raises(LabelsFormatError, match="junk.npz: not a readable"):
        ReferenceLabels.load(tmp_path / "junk.npz")


def _loop_pairs_all_pairs(position, quaternion, stamp, cfg):
    """The loop-pair rules over the full N x N matrices (the implementation before the KD-tree search)."""
    from qcsa.poses import path_length, rotation_angle_between

    arc = path_length(position)
    x, y = position[:, 0], position[:, 1]
    close = np.hypot(x[:, None] - x[None, :], y[:, None] - y[None, :]) < cfg.loop_max_distance_m
    apart = np.abs(stamp[:, None] - stamp[None, :]) >= cfg.loop_min_time_gap_s
    along = np.abs(arc[:, None] - arc[None, :]) >= cfg.loop_min_path_gap_m
    q, t = np.nonzero(close & apart & along & np.tri(len(stamp), k=-1, dtype=bool))
    aligned = rotation_angle_between(quaternion[q], quaternion[t]) <= np.deg2rad(cfg.loop_max_rotation_deg)
    return np.column_stack([q[aligned], t[aligned]])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_reference_loop_pairs_match_the_all_pairs_rules(seed):
    # A random walk on a 0.125 m lattice (many pairs exactly 0.5 m apart: the strict bound is exercised) that
    # wanders back over itself, with random headings and stamps.
    rng = np.random.default_rng(seed)
    n = 1500
    steps = rng.choice([-1, 0, 1], size=(n, 2)) * 0.125
    position = np.column_stack([np.cumsum(steps, axis=0), rng.normal(0, 0.1, n)])
    quaternion = yaw_to_quaternion(rng.normal(0, 0.1, n))
    stamp = np.cumsum(rng.uniform(0.05, 0.5, n))
    pairs = reference_loop_pairs(
        position, quaternion, stamp,
        max_distance_m=PAPER.loop_max_distance_m, max_rotation_deg=PAPER.loop_max_rotation_deg,
        min_time_gap_s=PAPER.loop_min_time_gap_s, min_path_gap_m=PAPER.loop_min_path_gap_m,
    )  # fmt: skip
    expected = _loop_pairs_all_pairs(position, quaternion, stamp, PAPER)
    assert len(expected) > 100
    np.testing.assert_array_equal(pairs, expected)
