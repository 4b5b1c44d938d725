"""SE(2) pose graph in the style of GTSAM's Pose2SLAM examples: a square driven twice with drift."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest

from qcsa.config import PgoConfig
from qcsa.metrics.trajectory import ate_xy_rmse
from qcsa.pgo.graph import graph_poses, optimize_pose_graph, pose_graph
from qcsa.poses import se2_integrate, se2_relative

PAPER = PgoConfig(odometry_sigma=[0.05, 2.0], loop_sigma=[0.10, 5.0], max_evaluations=30)
NO_LOOPS = (np.zeros((0, 2), dtype=np.int64), np.zeros((0, 3)))


@pytest.fixture(scope="module")
def square():
    """Reference and drifting odometry of two laps around a 10 m square, 1 m steps (80 poses).

    The odometry starts elsewhere (its own origin) and has a yaw bias, so it
    drifts by metres; true loops tie the second lap to the first.
    """
    side = [[1.0, 0.0, 0.0]] * 9 + [[1.0, 0.0, np.pi / 2]]
    steps = np.array((side * 8)[:-1])
    reference = se2_integrate(np.array([2.0, 1.0, 0.3]), steps)
    rng = np.random.default_rng(1)
    n = len(steps)
    noise = np.column_stack([rng.normal(0, 0.02, n), rng.normal(0, 0.02, n), rng.normal(0.01, 0.005, n)])
    odometry = se2_integrate(np.array([-5.0, 4.0, 1.0]), steps + noise)
    loops = np.array([[q, q - 40] for q in range(40, len(reference), 3)])
    return reference, odometry, loops, se2_relative(reference[loops[:, 0]], reference[loops[:, 1]])


def test_odometry_only_is_the_anchored_odometry_chain(square):
    reference, odometry, _, _ = square
    result = optimize_pose_graph(odometry, *NO_LOOPS, anchor=reference[0], config=PAPER)
    expected = se2_integrate(reference[0], se2_relative(odometry[:-1], odometry[1:]))
    np.testing.assert_allclose(result.poses, expected, atol=1e-9)
    assert result.final_error < 1e-12 and not result.budget_exhausted
    assert ate_xy_rmse(reference[:, :2], result.poses[:, :2]) > 1.0  # the drift is real


def test_true_loops_reduce_and_a_wrong_loop_increases_ate(square):
    reference, odometry, loops, measurements = square
    odometry_only = optimize_pose_graph(odometry, *NO_LOOPS, anchor=reference[0], config=PAPER)
    with_loops = optimize_pose_graph(odometry, loops, measurements, anchor=reference[0], config=PAPER)
    # A look-alike loop: keyframe 60 claims to be at keyframe 25 (the opposite side of the square).
    wrong = (np.vstack([loops, [[60, 25]]]), np.vstack([measurements, [[0.0, 0.0, 0.0]]]))
    with_wrong = optimize_pose_graph(odometry, *wrong, anchor=reference[0], config=PAPER)
    only_wrong = optimize_pose_graph(
        odometry, np.array([[60, 25]]), np.zeros((1, 3)), anchor=reference[0], config=PAPER
    )

    ate = {
        name: ate_xy_rmse(reference[:, :2], result.poses[:, :2])
        for name, result in (
            ("odometry", odometry_only),
            ("loops", with_loops),
            ("wrong", with_wrong),
            ("only_wrong", only_wrong),
        )
    }
    assert ate["loops"] < 0.2 * ate["odometry"]
    assert ate["wrong"] > 3 * ate["loops"]
    assert ate["only_wrong"] > ate["odometry"]
    np.testing.assert_allclose(with_loops.poses[0], reference[0], atol=1e-6)  # the prior anchors keyframe 0
    assert with_loops.evaluations <= PAPER.max_evaluations and not with_loops.budget_exhausted


def test_evaluation_budget_is_a_hard_cap(square):
    reference, odometry, loops, measurements = square
    wrong = (np.vstack([loops, [[60, 25]]]), np.vstack([measurements, [[0.0, 0.0, 0.0]]]))
    errors = []
    for budget in (1, 2, 3, 5):
        config = PgoConfig(odometry_sigma=[0.05, 2.0], loop_sigma=[0.10, 5.0], max_evaluations=budget)
        result = optimize_pose_graph(odometry, *wrong, anchor=reference[0], config=config)
        assert result.evaluations == budget and result.budget_exhausted
        assert result.iterations <= budget - 1
        errors.append(result.final_error)
    uncapped = optimize_pose_graph(odometry, *wrong, anchor=reference[0], config=PAPER)
    assert errors[0] == pytest.approx(uncapped.initial_error)
    assert np.all(np.diff(errors) <= 0)


def test_matches_plain_gtsam_levenberg_marquardt_when_the_cap_does_not_bind(square):
    reference, odometry, loops, measurements = square
    result = optimize_pose_graph(odometry, loops, measurements, anchor=reference[0], config=PAPER)
    graph, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
    odometry_noise = gtsam.noiseModel.Diagonal.Sigmas(np.array([0.05, 0.05, np.deg2rad(2.0)]))
    loop_noise = gtsam.noiseModel.Diagonal.Sigmas(np.array([0.10, 0.10, np.deg2rad(5.0)]))
    graph.add(gtsam.PriorFactorPose2(0, gtsam.Pose2(*reference[0]), odometry_noise))
    initial = se2_integrate(reference[0], se2_relative(odometry[:-1], odometry[1:]))
    for k, pose in enumerate(initial):
        values.insert(k, gtsam.Pose2(*pose))
    for k in range(len(odometry) - 1):
        step = gtsam.Pose2(*se2_relative(odometry[k], odometry[k + 1]))
        graph.add(gtsam.BetweenFactorPose2(k, k + 1, step, odometry_noise))
    for (q, t), measurement in zip(loops, measurements):
        graph.add(gtsam.BetweenFactorPose2(int(q), int(t), gtsam.Pose2(*measurement), loop_noise))
    optimized = gtsam.LevenbergMarquardtOptimizer(graph, values, gtsam.LevenbergMarquardtParams()).optimize()
    expected = np.array([[p.x(), p.y(), p.theta()] for p in map(optimized.atPose2, range(len(odometry)))])
    np.testing.assert_allclose(result.poses, expected, atol=1e-9)


def test_bad_input_fails_clearly(square):
    reference, odometry, loops, measurements = square
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        optimize_pose_graph(odometry[:1], *NO_LOOPS, anchor=reference[0], config=PAPER)
    with pytest.raises(ValueError, match=r"\[0, 80\)"):
        optimize_pose_graph(odometry, [[80, 1]], np.zeros((1, 3)), anchor=reference[0], config=PAPER)
    with pytest.raises(ValueError, match="two different keyframes"):
        optimize_pose_graph(odometry, np.array([[3, 3]]), np.zeros((1, 3)), anchor=reference[0], config=PAPER)
    with pytest.raises(ValueError, match=r"loop_measurements must be \(2, 3\)"):
        optimize_pose_graph(odometry, loops[:2], measurements[:1], anchor=reference[0], config=PAPER)
    with pytest.raises(ValueError, match="integer"):
        optimize_pose_graph(odometry, loops[:2] * 1.0, measurements[:2], anchor=reference[0], config=PAPER)
    with pytest.raises(ValueError, match="non-finite"):
        optimize_pose_graph(odometry, loops[:1], np.full((1, 3), np.nan), anchor=reference[0], config=PAPER)
    with pytest.raises(ValueError, match="anchor"):
        optimize_pose_graph(odometry, *NO_LOOPS, anchor=reference[:2], config=PAPER)


def _from_scratch(odometry, loops, measurements, anchor, config):
    """The graph optimised with the shared loop-free part built anew (the cache emptied first)."""
    from qcsa.pgo.graph import _cached_odometry_graph

    _cached_odometry_graph.cache_clear()
    return optimize_pose_graph(odometry, loops, measurements, anchor=anchor, config=config)


def test_graphs_of_one_sequence_share_the_odometry_part_and_keep_their_own_loops(square):
    reference, odometry, loops, measurements = square
    wrong = (np.vstack([loops, [[60, 25]]]), np.vstack([measurements, [[0.0, 0.0, 0.0]]]))
    first = optimize_pose_graph(odometry, *wrong, anchor=reference[0], config=PAPER)
    # the second graph of the sequence reuses the first one's odometry part, not its loops
    graph, values = pose_graph(odometry, loops[:2], measurements[:2], anchor=reference[0], config=PAPER)
    assert graph.size() == len(odometry) + 2 and values.size() == len(odometry)
    second = optimize_pose_graph(odometry, loops, measurements, anchor=reference[0], config=PAPER)
    for result, inputs in ((first, wrong), (second, (loops, measurements))):
        scratch = _from_scratch(odometry, *inputs, reference[0], PAPER)
        np.testing.assert_array_equal(result.poses, scratch.poses)  # bit for bit
        assert (result.evaluations, result.final_error) == (scratch.evaluations, scratch.final_error)
    # another anchor or odometry sigma is another odometry part
    moved = optimize_pose_graph(odometry, *NO_LOOPS, anchor=reference[0] + [1.0, 0.0, 0.0], config=PAPER)
    np.testing.assert_allclose(moved.poses[0], reference[0] + [1.0, 0.0, 0.0], atol=1e-9)
    looser = PAPER.model_copy(update={"odometry_sigma": [0.5, 20.0]})
    looser_result = optimize_pose_graph(odometry, loops, measurements, anchor=reference[0], config=looser)
    scratch = _from_scratch(odometry, loops, measurements, reference[0], looser)
    np.testing.assert_array_equal(looser_result.poses, scratch.poses)
    assert not np.array_equal(looser_result.poses, second.poses)


def test_graph_poses_reads_keys_in_order_and_refuses_values_that_are_not_the_keyframes():
    values = gtsam.Values()
    for key in (2, 0, 1):
        values.insert(key, gtsam.Pose2(float(key), -float(key), 0.5 * key - 3.0))
    expected = [[0.0, 0.0, -3.0], [1.0, -1.0, -2.5], [2.0, -2.0, -2.0]]
    np.testing.assert_allclose(graph_poses(values, 3), expected, atol=1e-12)
    values.insert(4, gtsam.Pose2(4.0, 0.0, 0.0))
    with pytest.raises(ValueError, match=r"keys 0\.\.3"):
        graph_poses(values, 4)  # keys 0, 1, 2, 4
