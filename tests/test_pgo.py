"""SE(2) pose graph in the style of GTSAM's Pose2SLAM examples: a square driven twice with drift."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest

from qcsa.config import PgoConfig
from qcsa.metrics.trajectory import ate_xy_rmse
from qcsa.pgo.graph import optimize_pose_graph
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
