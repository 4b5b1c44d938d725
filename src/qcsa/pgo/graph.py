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

import functools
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


def _check_odometry(odometry: np.ndarray, anchor: np.ndarray) -> None:
    if odometry.ndim != 2 or odometry.shape[1] != 3 or len(odometry) < 2:
        raise ValueError(f"odometry must be (N, 3) planar poses with N >= 2, got shape {odometry.shape}")
    if anchor.shape != (3,):
        raise ValueError(f"anchor must be one (3,) planar pose, got shape {anchor.shape}")
    for name, value in (("odometry", odometry), ("anchor", anchor)):
        if not np.isfinite(value).all():
            raise ValueError(f"{name} contains non-finite values")


def _loop_inputs(loop_pairs, loop_measurements, n_poses: int) -> tuple[np.ndarray, np.ndarray]:
    """(M, 2) int64 keyframe pairs and (M, 3) float64 measurements, checked against ``n_poses`` keyframes."""
    loop_pairs = np.asarray(loop_pairs).reshape(-1, 2)
    if loop_pairs.size and loop_pairs.dtype.kind not in "iu":
        raise ValueError(f"loop_pairs must be integer keyframe indices, got {loop_pairs.dtype}")
    loop_pairs = loop_pairs.astype(np.int64)
    loop_measurements = np.asarray(loop_measurements, dtype=np.float64).reshape(-1, 3)
    if loop_measurements.shape != (len(loop_pairs), 3):
        raise ValueError(f"loop_measurements must be ({len(loop_pairs)}, 3), got {loop_measurements.shape}")
    if len(loop_pairs) and (loop_pairs.min() < 0 or loop_pairs.max() >= n_poses):
        raise ValueError(f"loop keyframe indices must lie in [0, {n_poses})")
    if (loop_pairs[:, 0] == loop_pairs[:, 1]).any():
        raise ValueError("a loop factor needs two different keyframes")
    if not np.isfinite(loop_measurements).all():
        raise ValueError("loop_measurements contains non-finite values")
    return loop_pairs, loop_measurements


class OdometryGraph:
    """The loop-free part of one sequence's graph: the prior and the odometry factors (factors 0..N-1 of the
    module docstring) and the initial estimate. :meth:`with_loops` copies both and adds the loops, so a graph
    is factor for factor and value for value the one built from scratch; :func:`odometry_graph` builds it
    once per sequence, which saves the Python-side construction of every further graph of that sequence."""

    def __init__(self, odometry: np.ndarray, anchor: np.ndarray, odometry_sigma: tuple[float, float]):
        """(N, 3) odometry poses and the (3,) anchor (m, rad, checked by :func:`odometry_graph`); sigma (m, deg)."""
        steps = se2_relative(odometry[:-1], odometry[1:])
        self.n_poses = len(odometry)
        self.values = gtsam.Values()
        for k, (x, y, yaw) in enumerate(se2_integrate(anchor, steps)):
            self.values.insert(k, gtsam.Pose2(x, y, yaw))
        odometry_noise = diagonal_noise(list(odometry_sigma))
        self.graph = gtsam.NonlinearFactorGraph()
        self.graph.add(gtsam.PriorFactorPose2(0, gtsam.Pose2(*anchor), odometry_noise))
        for k, (x, y, yaw) in enumerate(steps):
            self.graph.add(gtsam.BetweenFactorPose2(k, k + 1, gtsam.Pose2(x, y, yaw), odometry_noise))

    def with_loops(
        self, loop_pairs: np.ndarray, loop_measurements: np.ndarray, loop_noise: gtsam.noiseModel.Base
    ) -> tuple[gtsam.NonlinearFactorGraph, gtsam.Values]:
        """Copies of the graph, with the (M, 2) loop pairs (q, t) and their (M, 3) measurements added as
        factors N..N+M-1 with ``loop_noise``, and of the initial estimate. ValueError on malformed loops."""
        loop_pairs, loop_measurements = _loop_inputs(loop_pairs, loop_measurements, self.n_poses)
        graph = gtsam.NonlinearFactorGraph(self.graph)
        for (q, t), (x, y, yaw) in zip(loop_pairs, loop_measurements):
            graph.add(gtsam.BetweenFactorPose2(int(q), int(t), gtsam.Pose2(x, y, yaw), loop_noise))
        return graph, gtsam.Values(self.values)


@functools.lru_cache(maxsize=8)
def _cached_odometry_graph(odometry: bytes, anchor: bytes, odometry_sigma: tuple[float, float]) -> OdometryGraph:
    return OdometryGraph(
        np.frombuffer(odometry, dtype=np.float64).reshape(-1, 3), np.frombuffer(anchor, dtype=np.float64),
        odometry_sigma,
    )  # fmt: skip


def odometry_graph(odometry: np.ndarray, anchor: np.ndarray, config: PgoConfig) -> OdometryGraph:
    """The :class:`OdometryGraph` of (N, 3) odometry poses anchored at the (3,) ``anchor`` (m, rad), built once
    for the last few (odometry, anchor, odometry sigma) seen: the graphs of one sequence share it."""
    odometry = np.ascontiguousarray(odometry, dtype=np.float64)
    anchor = np.ascontiguousarray(anchor, dtype=np.float64)
    _check_odometry(odometry, anchor)
    return _cached_odometry_graph(odometry.tobytes(), anchor.tobytes(), tuple(config.odometry_sigma))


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
    malformed or non-finite ones. Several graphs of one sequence: :class:`OdometryGraph`.
    """
    loop_noise = loop_noise if loop_noise is not None else diagonal_noise(config.loop_sigma)
    return odometry_graph(odometry, anchor, config).with_loops(loop_pairs, loop_measurements, loop_noise)


def graph_poses(values: gtsam.Values, n_poses: int) -> np.ndarray:
    """(N, 3) planar poses (x, y metres, yaw radians) of keys 0..N-1 of ``values``, which hold those N poses."""
    poses = gtsam.utilities.extractPose2(values)
    if poses.shape != (n_poses, 3) or list(values.keys()) != list(range(n_poses)):
        raise ValueError(f"the graph's values are not the poses of keys 0..{n_poses - 1}")
    return poses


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
