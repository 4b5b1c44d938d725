"""Pairwise consistency maximisation (PCM) of loop factors: the ``pcm`` robust back end's selection.

Two loop factors are consistent when the cycle they close through the odometry chain has squared Mahalanobis
norm at most chi2_3(probability) under the first-order covariance of both loop noises and every odometry step on
the cycle (:func:`cycle_distances`, :func:`pairwise_consistency`); the largest set of mutually consistent loop
factors (:func:`maximum_consistent_set`, an exact maximum clique with networkx) is kept and goes to the
Gaussian back end (:mod:`qcsa.pgo.robust_backends`). Noise sigmas are ``pgo.odometry_sigma`` and
``pgo.loop_sigma`` (metres, degrees). Every product and solve is BLAS- and LAPACK-free (:mod:`qcsa.linalg`).
"""

from __future__ import annotations

import networkx as nx
import numpy as np
from scipy.special import gammaincinv

from qcsa.config import PgoConfig
from qcsa.linalg import stacked_matmul, symmetric_3x3_quadratic_inverse
from qcsa.poses import se2_adjoint, se2_compose, se2_inverse, se2_log


def _sandwich(outer: np.ndarray, inner: np.ndarray) -> np.ndarray:
    """A C A^T for stacked (..., 3, 3) A (BLAS-free products, :func:`qcsa.linalg.stacked_matmul`)."""
    return stacked_matmul(stacked_matmul(outer, inner), np.swapaxes(outer, -1, -2))


def _covariance(sigma: list[float]) -> np.ndarray:
    metres, degrees = sigma
    return np.diag([metres**2, metres**2, np.deg2rad(degrees) ** 2])


def cycle_distances(odometry: np.ndarray, pairs: np.ndarray, measurements: np.ndarray, config: PgoConfig) -> np.ndarray:
    """(M, M) symmetric squared Mahalanobis norms of the cycles closed by two loop factors (diagonal 0).

    With odometry poses X, loop i's world correction is D_i = X_q Z_i X_t^-1 (identity when the loop agrees
    with the odometry). Loops i and j close the cycle q_i -> t_i -> t_j -> q_j -> q_i (loop i, odometry,
    loop j reversed, odometry), which conjugated into the world frame is D_i D_j^-1. Its residual
    r = Log(D_i D_j^-1) has, to first order, the covariance of
    w = Ad(D_j X_ti) zeta_i - Ad(D_j X_tj) zeta_j + Ad(D_j) (eta_tj - eta_ti) + (eta_qi - eta_qj),
    where zeta are the loop noises and eta_k the world-frame odometry error at keyframe k, a random walk with
    step covariance Ad(X_k+1) Sigma_odo Ad(X_k+1)^T (odometry steps shared by both chains count once, with
    both signs). The norm is r^T Cov(w)^-1 r, evaluated for i < j (table order) and mirrored.
    """
    odometry = np.asarray(odometry, dtype=np.float64)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    measurements = np.asarray(measurements, dtype=np.float64).reshape(-1, 3)
    m = len(pairs)
    distances = np.zeros((m, m))
    loop_cov, odometry_cov = _covariance(config.loop_sigma), _covariance(config.odometry_sigma)
    step_adjoint = se2_adjoint(odometry[1:])
    walk = np.concatenate([np.zeros((1, 3, 3)), np.cumsum(_sandwich(step_adjoint, odometry_cov), axis=0)])
    q, t = pairs[:, 0], pairs[:, 1]
    corrections = se2_compose(se2_compose(odometry[q], measurements), se2_inverse(odometry[t]))
    for i in range(m - 1):
        j = np.arange(i + 1, m)
        residual = se2_log(se2_compose(np.broadcast_to(corrections[i], (len(j), 3)), se2_inverse(corrections[j])))
        ad_j = se2_adjoint(corrections[j])
        loop_i = se2_adjoint(se2_compose(corrections[j], np.broadcast_to(odometry[t[i]], (len(j), 3))))
        loop_j = se2_adjoint(se2_compose(corrections[j], odometry[t[j]]))
        t_lo, t_hi = np.minimum(t[i], t[j]), np.maximum(t[i], t[j])
        q_lo, q_hi = np.minimum(q[i], q[j]), np.maximum(q[i], q[j])
        lo, hi = np.maximum(t_lo, q_lo), np.minimum(t_hi, q_hi)
        shared = walk[np.maximum(hi, lo)] - walk[lo]  # the steps on both chains (none: zero)
        sign = (np.sign(t[j] - t[i]) * np.sign(q[i] - q[j]))[:, None, None]
        cross = stacked_matmul(ad_j, shared)
        covariance = (
            _sandwich(ad_j, walk[t_hi] - walk[t_lo])
            + (walk[q_hi] - walk[q_lo])
            + sign * (cross + cross.transpose(0, 2, 1))
            + _sandwich(loop_i, loop_cov)
            + _sandwich(loop_j, loop_cov)
        )
        distance = symmetric_3x3_quadratic_inverse(covariance, residual)
        distances[i, j] = distances[j, i] = distance
    return distances


def pairwise_consistency(
    odometry: np.ndarray, pairs: np.ndarray, measurements: np.ndarray, config: PgoConfig, probability: float
) -> np.ndarray:
    """(M, M) symmetric bool: the cycle of loop factors i and j (:func:`cycle_distances`) is within the
    chi-square bound chi2_3(probability) (diagonal True)."""
    return cycle_distances(odometry, pairs, measurements, config) <= chi_square_quantile(probability, 3)


def chi_square_quantile(probability: float, dof: int) -> float:
    """The chi-square quantile chi2_dof(probability), as ``scipy.stats.chi2.ppf`` computes it (2 P^-1(dof/2,
    probability), the inverse regularised lower incomplete gamma), without importing scipy.stats (0.7 s)."""
    return float(2.0 * gammaincinv(dof / 2.0, probability))


def maximum_consistent_set(consistent: np.ndarray) -> np.ndarray:
    """(M,) bool: a maximum clique of the (M, M) consistency graph, exact.

    Solved per connected component of the inconsistency graph (the complement): factors in different
    components are all pairwise consistent, so the union of the components' maximum cliques (networkx's
    ``max_weight_clique``, unit weights) is a maximum clique. A factor consistent with every other is kept.
    """
    inconsistent = nx.from_numpy_array((~consistent).astype(np.int8))  # the diagonal is consistent: no loops
    kept = np.zeros(len(consistent), dtype=bool)
    for component in nx.connected_components(inconsistent):
        nodes = sorted(component)
        graph = nx.Graph()
        graph.add_nodes_from(nodes)
        graph.add_edges_from((a, b) for a in nodes for b in nodes if a < b and consistent[a, b])
        clique, _ = nx.max_weight_clique(graph, weight=None)
        kept[clique] = True
    return kept
