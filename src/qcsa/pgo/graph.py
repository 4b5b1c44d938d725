"""SE(2) pose-graph optimisation with GTSAM (paper Sec. IV-B, implementation details).

The graph over N keyframes has

* a ``BetweenFactorPose2`` for each consecutive odometry step, measured as the
  odometry pose of k+1 in the frame of k, with sigmas (m, m, deg) from
  ``PgoConfig.odometry_sigma`` (paper: 0.05 m, 2 deg);
* a ``BetweenFactorPose2(q, t)`` for each loop factor, measured as the pose of
  t in the frame of q (the G-ICP transform projected to SE(2)), with sigmas
  from ``PgoConfig.loop_sigma`` (paper: 0.10 m, 5 deg);
* a ``PriorFactorPose2`` on keyframe 0 at the anchor pose (the reference's
  first pose) with the odometry sigmas. Every other factor is relative, so the
  prior only fixes the gauge: at the optimum keyframe 0 sits at the anchor
  whatever its sigma.

The initial estimate is the odometry chain started at the anchor, so the
odometry-only graph (no loop factors) returns exactly that chain.

Levenberg-Marquardt budget. GTSAM has no cap on function evaluations. Each
outer LM iteration linearises the graph once and then tries damping values
until the error decreases; every try evaluates the nonlinear graph error once,
and so does the constructor (the initial error). "At most
``max_evaluations`` nonlinear function evaluations" (paper: 30) is enforced
exactly: a residual-free counter factor in the graph counts the error
evaluations (linearisations are not counted), and when the next one would
exceed the budget the optimiser is stopped and its last accepted estimate
returned. ``maxIterations`` is set to the same number (each iteration costs at
least one evaluation, so it never binds first); every other LM parameter is
GTSAM's default (relative and absolute error tolerance 1e-5, initial lambda
1e-5, lambda factor 10, lambda upper bound 1e5).
"""

from __future__ import annotations

from dataclasses import dataclass

import gtsam
import numpy as np

from qcsa.config import PgoConfig
from qcsa.poses import se2_integrate, se2_relative


@dataclass(frozen=True)
class PgoResult:
    """Optimised (N, 3) planar poses (x, y in metres, yaw in radians) and the optimiser's effort."""

    poses: np.ndarray
    evaluations: int  # nonlinear error evaluations, including the initial one
    iterations: int  # accepted LM iterations
    initial_error: float  # 0.5 * sum of squared whitened residuals at the initial estimate
    final_error: float  # the same at the returned estimate
    budget_exhausted: bool  # stopped by the evaluation cap rather than by convergence


class BudgetExhausted(Exception):
    """Raised inside GTSAM's error evaluation when the evaluation budget is used up."""


class EvaluationCounter:
    """Counts the graph's nonlinear error evaluations through a zero-residual custom factor."""

    def __init__(self, budget: int):
        self.budget = budget
        self.count = 0
        self.armed = True

    def __call__(
        self, factor: gtsam.CustomFactor, values: gtsam.Values, jacobians: list | None
    ) -> np.ndarray:
        if jacobians is not None:
            jacobians[0] = np.zeros((1, 3))
        elif self.armed:
            if self.count == self.budget:
                raise BudgetExhausted
            self.count += 1
        return np.zeros(1)


def diagonal_noise(sigma: list[float]) -> gtsam.noiseModel.Diagonal:
    """Diagonal (x, y, theta) noise from [metres, degrees]."""
    metres, degrees = sigma
    return gtsam.noiseModel.Diagonal.Sigmas(np.array([metres, metres, np.deg2rad(degrees)]))


def _check_inputs(
    odometry: np.ndarray, loop_pairs: np.ndarray, loop_measurements: np.ndarray, anchor: np.ndarray
) -> None:
    if odometry.ndim != 2 or odometry.shape[1] != 3 or len(odometry) < 2:
        raise ValueError(f"odometry must be (N, 3) planar poses with N >= 2, got shape {odometry.shape}")
    if anchor.shape != (3,):
        raise ValueError(f"anchor must be one (3,) planar pose, got shape {anchor.shape}")
    if loop_pairs.ndim != 2 or loop_pairs.shape[1] != 2:
        raise ValueError(f"loop_pairs must be (M, 2) keyframe pairs (q, t), got {loop_pairs.shape}")
    if loop_measurements.shape != (len(loop_pairs), 3):
        raise ValueError(f"loop_measurements must be ({len(loop_pairs)}, 3), got {loop_measurements.shape}")
    if len(loop_pairs) and (loop_pairs.min() < 0 or loop_pairs.max() >= len(odometry)):
        raise ValueError(f"loop keyframe indices must lie in [0, {len(odometry)})")
    if (loop_pairs[:, 0] == loop_pairs[:, 1]).any():
        raise ValueError("a loop factor needs two different keyframes")
    named = (("odometry", odometry), ("loop_measurements", loop_measurements), ("anchor", anchor))
    for name, value in named:
        if not np.isfinite(value).all():
            raise ValueError(f"{name} contains non-finite values")


def pose_graph(
    odometry: np.ndarray,
    loop_pairs: np.ndarray,
    loop_measurements: np.ndarray,
    *,
    anchor: np.ndarray,
    config: PgoConfig,
    loop_noise: gtsam.noiseModel.Base | None = None,
) -> tuple[gtsam.NonlinearFactorGraph, gtsam.Values]:
    """The graph of the module docstring and its initial estimate (the odometry chain started at ``anchor``).

    Factor 0 is the prior, factors 1..N-1 the odometry steps, N..N+M-1 the loops, each with ``loop_noise``
    (default: the Gaussian ``config.loop_sigma``). Inputs as :func:`optimize_pose_graph`; raises ValueError on
    malformed or non-finite ones.
    """
    odometry = np.asarray(odometry, dtype=np.float64)
    loop_pairs = np.asarray(loop_pairs).reshape(-1, 2)
    if loop_pairs.size and loop_pairs.dtype.kind not in "iu":
        raise ValueError(f"loop_pairs must be integer keyframe indices, got {loop_pairs.dtype}")
    loop_pairs = loop_pairs.astype(np.int64)
    loop_measurements = np.asarray(loop_measurements, dtype=np.float64).reshape(-1, 3)
    anchor = np.asarray(anchor, dtype=np.float64)
    _check_inputs(odometry, loop_pairs, loop_measurements, anchor)

    steps = se2_relative(odometry[:-1], odometry[1:])
    initial = se2_integrate(anchor, steps)
    graph = gtsam.NonlinearFactorGraph()
    values = gtsam.Values()
    for k, (x, y, yaw) in enumerate(initial):
        values.insert(k, gtsam.Pose2(x, y, yaw))
    odometry_noise = diagonal_noise(config.odometry_sigma)
    graph.add(gtsam.PriorFactorPose2(0, gtsam.Pose2(*anchor), odometry_noise))
    for k, (x, y, yaw) in enumerate(steps):
        graph.add(gtsam.BetweenFactorPose2(k, k + 1, gtsam.Pose2(x, y, yaw), odometry_noise))
    loop_noise = loop_noise if loop_noise is not None else diagonal_noise(config.loop_sigma)
    for (q, t), (x, y, yaw) in zip(loop_pairs, loop_measurements):
        graph.add(gtsam.BetweenFactorPose2(int(q), int(t), gtsam.Pose2(x, y, yaw), loop_noise))
    return graph, values


def graph_poses(values: gtsam.Values, n_poses: int) -> np.ndarray:
    """(N, 3) planar poses (x, y metres, yaw radians) of keys 0..N-1 of ``values``."""
    return np.array([[p.x(), p.y(), p.theta()] for p in map(values.atPose2, range(n_poses))])


def capped_levenberg_marquardt(
    graph: gtsam.NonlinearFactorGraph, values: gtsam.Values, n_poses: int, max_evaluations: int
) -> PgoResult:
    """Levenberg-Marquardt on ``graph`` from ``values`` under the evaluation cap of the module docstring."""
    counter = EvaluationCounter(max_evaluations)
    graph.add(gtsam.CustomFactor(gtsam.noiseModel.Unit.Create(1), [0], counter))
    params = gtsam.LevenbergMarquardtParams()
    params.setMaxIterations(max_evaluations)
    optimizer = gtsam.LevenbergMarquardtOptimizer(graph, values, params)
    initial_error = optimizer.error()
    try:
        optimizer.optimize()
        exhausted = False
    except BudgetExhausted:
        exhausted = True
    counter.armed = False
    poses = graph_poses(optimizer.values(), n_poses)
    return PgoResult(
        poses, counter.count, optimizer.iterations(), initial_error, optimizer.error(), exhausted
    )


def optimize_pose_graph(
    odometry: np.ndarray,
    loop_pairs: np.ndarray,
    loop_measurements: np.ndarray,
    *,
    anchor: np.ndarray,
    config: PgoConfig,
    loop_noise: gtsam.noiseModel.Base | None = None,
) -> PgoResult:
    """Optimise the SE(2) graph of (N, 3) odometry poses and (M, 2) loop pairs (q, t) with measurements.

    ``loop_measurements`` are poses of t in the frame of q (x, y metres, yaw
    radians); M = 0 gives the odometry-only trajectory. ``anchor`` (3,) is
    where keyframe 0 is fixed (the reference's first pose). ``loop_noise``
    replaces the Gaussian loop noise (the robust back ends' M-estimators).
    """
    graph, values = pose_graph(
        odometry, loop_pairs, loop_measurements, anchor=anchor, config=config, loop_noise=loop_noise
    )
    return capped_levenberg_marquardt(graph, values, len(odometry), config.max_evaluations)
