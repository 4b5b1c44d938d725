"""Robust back ends for the same loop factors (beyond the paper; docs/architecture.md).

Every back end optimises the SE(2) graph of :mod:`qcsa.pgo.graph`: the same prior, odometry factors, initial
estimate (the odometry chain started at the anchor) and noise (``pgo.odometry_sigma``, ``pgo.loop_sigma``).
They differ only in how they treat the loop factors. Back ends by name (``robust_backends.backends``):

* ``gaussian``: the paper's back end, :func:`qcsa.pgo.evaluation.optimise_sequence` unchanged (Table I's ATE).
* ``huber``, ``cauchy``, ``dcs``: each loop factor's Gaussian noise wrapped in ``gtsam.noiseModel.Robust``
  with ``mEstimator.Huber(huber_k)``, ``Cauchy(cauchy_k)`` or ``DCS(dcs_phi)``, block reweighting: the loss
  acts on the norm e of the loop's whitened 3-vector residual. GTSAM's weights w(e): Huber 1 for |e| <= k,
  else k / |e|; Cauchy k^2 / (k^2 + e^2); DCS 1 for e^2 <= Phi, else (2 Phi / (Phi + e^2))^2. Prior and
  odometry stay Gaussian. No hard decision: every factor counts as kept.
* ``gnc_tls``, ``gnc_gm``: ``gtsam.GncLMOptimizer`` with the truncated-least-squares or Geman-McClure loss
  (GTSAM's defaults otherwise: linear scheduler, mu step 1.4). Prior and odometry factors are known inliers;
  the loop factors are the candidates. Inlier threshold: the loop-noise chi-square bound, a loop factor is an
  inlier while its cost 0.5 ||r||^2 (whitened by the loop noise) is at most 0.5 chi2_3(inlier_probability)
  (``setInlierCostThresholdsAtProbability``). A loop factor is kept when its final GNC weight is at least
  :data:`GNC_KEPT_WEIGHT` (TLS weights end at 0 or 1).
* ``pcm``: pairwise consistency (:func:`qcsa.pgo.pcm.pairwise_consistency`): two loop factors are consistent when the
  cycle they close through the odometry chain has squared Mahalanobis norm at most chi2_3(inlier_probability)
  under the first-order covariance of both loop noises and every odometry step on the cycle; the largest set
  of mutually consistent loop factors (maximum clique, networkx) is kept and goes to the ``gaussian`` back end.

Evaluation cap per back end (the paper caps LM at ``pgo.max_evaluations`` nonlinear error evaluations):

* ``gaussian``, ``pcm``: exactly the paper's cap (:mod:`qcsa.pgo.graph`); PCM's clique search is not an optimiser.
* M-estimators: the same cap, enforced the same way (an error-evaluation counter factor in the graph).
* GNC: GTSAM offers no evaluation cap inside ``GncOptimizer``. Each inner LM solve has ``maxIterations =
  pgo.max_evaluations`` (GTSAM's defaults otherwise) and GNC runs at most ``gnc_max_iterations`` outer steps;
  nothing caps the total. Counted and reported through the inner LM's ``iterationHook``: ``iterations``, the
  LM iterations summed over every inner solve, and ``solves``, the inner solves (GNC's initial solve plus one
  per outer iteration). Error evaluations are not observable (GNC re-weights by cloning factors, which the
  counter factor of :mod:`qcsa.pgo.graph` does not support) and are reported as missing.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from pathlib import Path

import gtsam
import numpy as np
import pandas as pd

from qcsa.admission.factors import FactorSet
from qcsa.config import DiagnosticsConfig, PgoConfig, RobustBackendsConfig
from qcsa.io.atomic import atomic_write
from qcsa.io.files import read_csv
from qcsa.io.sequence import planar_poses
from qcsa.metrics.factor_quality import harmful
from qcsa.metrics.trajectory import ate_xy_rmse, max_xy_error
from qcsa.pgo.evaluation import loop_arrays, optimise_sequence
from qcsa.pgo.graph import diagonal_noise, graph_poses, optimize_pose_graph, pose_graph
from qcsa.pgo.pcm import maximum_consistent_set, pairwise_consistency

log = logging.getLogger(__name__)

M_ESTIMATORS = {"huber": "huber_k", "cauchy": "cauchy_k", "dcs": "dcs_phi"}
GNC_LOSSES = {"gnc_tls": gtsam.GncLossType.TLS, "gnc_gm": gtsam.GncLossType.GM}
#: Back ends that decide which loop factors to keep (the others keep every factor).
DECIDING_BACKENDS = ("gnc_tls", "gnc_gm", "pcm")
#: A loop factor survives GNC when its final weight is at least this.
GNC_KEPT_WEIGHT = 0.5
#: Columns of a run file (one row per (descriptor, sequence)), see :func:`evaluate_backend`.
RUN_COLUMNS = (
    "descriptor", "seq", "backend", "factors", "kept", "true_factors", "true_kept", "false_factors",
    "false_rejected", "harmful_factors", "harmful_rejected", "ate_m", "max_error_m", "evaluations",
    "iterations", "solves", "budget_exhausted", "seconds",
)  # fmt: skip


@dataclass(frozen=True)
class BackendResult:
    """Optimised (N, 3) planar poses (m, rad), the loop factors kept and the optimiser's effort."""

    poses: np.ndarray
    kept: np.ndarray  # (M,) bool: loop factors the back end kept (all of them for gaussian and M-estimators)
    evaluations: int | None  # nonlinear error evaluations of the whole graph (None: GNC, not observable)
    iterations: int  # LM iterations (GNC: summed over every inner solve)
    budget_exhausted: bool  # stopped by the evaluation cap (never for GNC, which has none)
    solves: int = 1  # LM solves: GNC's initial solve and one per outer iteration


# --------------------------------------------------------------------------- M-estimators


def m_estimator_noise(
    backend: str, pgo_config: PgoConfig, robust_config: RobustBackendsConfig
) -> gtsam.noiseModel.Robust:
    """The loop factors' robust noise of an M-estimator back end: its loss on the whitened loop noise."""
    parameter = getattr(robust_config, M_ESTIMATORS[backend])
    loss = {
        "huber": gtsam.noiseModel.mEstimator.Huber,
        "cauchy": gtsam.noiseModel.mEstimator.Cauchy,
        "dcs": gtsam.noiseModel.mEstimator.DCS,
    }[backend].Create(parameter)
    return gtsam.noiseModel.Robust.Create(loss, diagonal_noise(pgo_config.loop_sigma))


def optimize_with_loop_noise(
    odometry: np.ndarray,
    pairs: np.ndarray,
    measurements: np.ndarray,
    *,
    anchor: np.ndarray,
    config: PgoConfig,
    loop_noise: gtsam.noiseModel.Base,
) -> BackendResult:
    """LM on the :mod:`qcsa.pgo.graph` graph with ``loop_noise`` on the loop factors, under the paper's evaluation
    cap (:func:`qcsa.pgo.graph.optimize_pose_graph`); every factor counts as kept."""
    result = optimize_pose_graph(odometry, pairs, measurements, anchor=anchor, config=config, loop_noise=loop_noise)
    return BackendResult(
        result.poses, np.ones(len(pairs), bool), result.evaluations, result.iterations, result.budget_exhausted
    )


# --------------------------------------------------------------------------- GNC


class _SolveLog:
    """An LM ``iterationHook``: counts iterations, and solves (a solve's first iteration is iteration 1)."""

    def __init__(self):
        self.iterations = 0
        self.solves = 0

    def __call__(self, iteration: int, error_before: float, error_after: float) -> None:
        self.iterations += 1
        self.solves += iteration == 1


def optimize_gnc(
    odometry: np.ndarray,
    pairs: np.ndarray,
    measurements: np.ndarray,
    *,
    anchor: np.ndarray,
    config: PgoConfig,
    loss: gtsam.GncLossType,
    inlier_probability: float,
    max_iterations: int,
) -> BackendResult:
    """GTSAM's GNC (LM inner solver) with the loop factors as outlier candidates (see the module docstring)."""
    graph, values = pose_graph(odometry, pairs, measurements, anchor=anchor, config=config)
    n_fixed = graph.size() - len(pairs)  # prior and odometry factors
    solve_log = _SolveLog()
    inner = gtsam.LevenbergMarquardtParams()
    inner.setMaxIterations(config.max_evaluations)
    inner.iterationHook = solve_log
    params = gtsam.GncLMParams(inner)
    params.setLossType(loss)
    params.maxIterations = max_iterations  # the attribute: setMaxIterations prints a warning to stdout
    params.setKnownInliers(list(range(n_fixed)))
    optimizer = gtsam.GncLMOptimizer(graph, values, params)
    optimizer.setInlierCostThresholdsAtProbability(inlier_probability)
    result = optimizer.optimize()
    weights = np.asarray(optimizer.getWeights())[n_fixed:]
    return BackendResult(
        graph_poses(result, len(odometry)), weights >= GNC_KEPT_WEIGHT, None, solve_log.iterations, False,
        solve_log.solves,
    )  # fmt: skip


# --------------------------------------------------------------------------- by name


def optimise_with_backend(
    backend: str,
    factors: pd.DataFrame,
    odometry: np.ndarray,
    reference: np.ndarray,
    pgo_config: PgoConfig,
    robust_config: RobustBackendsConfig,
) -> BackendResult:
    """One sequence's graph ((N, 3) odometry and the factor table's loops, anchored at the first (N, 3)
    reference pose) under the named back end. ``robust_config`` needs only that back end's keys."""
    pairs, measurements = loop_arrays(factors)
    anchor = np.asarray(reference[0], dtype=np.float64)
    if backend in ("gaussian", "pcm"):
        kept = np.ones(len(factors), dtype=bool)
        if backend == "pcm":
            probability = robust_config.inlier_probability
            kept = maximum_consistent_set(pairwise_consistency(odometry, pairs, measurements, pgo_config, probability))
        result = optimise_sequence(factors[kept], odometry, reference, pgo_config)
        return BackendResult(result.poses, kept, result.evaluations, result.iterations, result.budget_exhausted)
    if backend in M_ESTIMATORS:
        noise = m_estimator_noise(backend, pgo_config, robust_config)
        return optimize_with_loop_noise(
            odometry, pairs, measurements, anchor=anchor, config=pgo_config, loop_noise=noise
        )
    if backend in GNC_LOSSES:
        return optimize_gnc(
            odometry, pairs, measurements, anchor=anchor, config=pgo_config, loss=GNC_LOSSES[backend],
            inlier_probability=robust_config.inlier_probability, max_iterations=robust_config.gnc_max_iterations,
        )  # fmt: skip
    raise ValueError(f"unknown back end {backend!r}")


def evaluate_backend(
    backend: str,
    factor_sets: dict[str, FactorSet],
    keyframes: dict[str, pd.DataFrame],
    pgo_config: PgoConfig,
    robust_config: RobustBackendsConfig,
    diagnostics_config: DiagnosticsConfig,
) -> pd.DataFrame:
    """One back end on one policy's factors: a row (:data:`RUN_COLUMNS`) per descriptor and sequence.

    Factors are true when ``reference_positive`` (the paper's label) and harmful by the diagnostics thresholds
    (:func:`qcsa.metrics.factor_quality.harmful`); ``true_kept``, ``false_rejected`` and
    ``harmful_rejected`` count those factors the back end kept or rejected. ATE in metres, ``seconds`` the
    back end's wall time on the graph, ``evaluations`` empty for GNC.
    """
    rows = []
    poses = {seq: (planar_poses(table, "ref"), planar_poses(table, "odo")) for seq, table in keyframes.items()}
    for descriptor, factor_set in factor_sets.items():
        for seq, (reference, odometry) in poses.items():
            factors = factor_set.of(seq)
            start = time.perf_counter()
            result = optimise_with_backend(backend, factors, odometry, reference, pgo_config, robust_config)
            seconds = time.perf_counter() - start
            true = factors["reference_positive"].to_numpy(dtype=bool)
            bad = harmful(factors, diagnostics_config.harmful_error_m, diagnostics_config.harmful_error_deg)
            rows.append({
                "descriptor": descriptor, "seq": seq, "backend": backend, "factors": len(factors),
                "kept": int(result.kept.sum()), "true_factors": int(true.sum()),
                "true_kept": int((result.kept & true).sum()), "false_factors": int((~true).sum()),
                "false_rejected": int((~result.kept & ~true).sum()), "harmful_factors": int(bad.sum()),
                "harmful_rejected": int((~result.kept & bad).sum()),
                "ate_m": ate_xy_rmse(reference[:, :2], result.poses[:, :2]),
                "max_error_m": max_xy_error(reference[:, :2], result.poses[:, :2]),
                "evaluations": result.evaluations, "iterations": result.iterations,
                "solves": result.solves, "budget_exhausted": result.budget_exhausted, "seconds": seconds,
            })  # fmt: skip
            log.info(
                "%s %s/%s: kept %d of %d, ATE %.3f m, %s evaluations, %d iterations in %d solves, %.2f s",
                backend, descriptor, seq, result.kept.sum(), len(factors), rows[-1]["ate_m"], result.evaluations,
                result.iterations, result.solves, seconds,
            )  # fmt: skip
    return pd.DataFrame(rows, columns=list(RUN_COLUMNS))


def write_run(table: pd.DataFrame, path: str | Path) -> None:
    """Write one (policy, back end) run file (:data:`RUN_COLUMNS`) as CSV atomically."""
    with atomic_write(path) as handle:
        handle.write(table.to_csv(index=False).encode())


def read_run(path: str | Path) -> pd.DataFrame:
    """Read a run file written by :func:`write_run`; a missing column raises ValueError naming the file."""
    table = read_csv(path, "robust back-end run file", dtype={"seq": str, "descriptor": str})
    missing = [column for column in RUN_COLUMNS if column not in table.columns]
    if missing:
        raise ValueError(f"{path}: missing columns {missing}")
    return table
