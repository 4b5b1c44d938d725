"""Robust back ends (qcsa.pgo.robust_backends) on hand-built SE(2) graphs with planted outlier loops."""

import gtsam
import numpy as np
import pandas as pd
import pytest

from qcsa.config import PgoConfig, RobustBackendsConfig
from qcsa.pgo.graph import optimize_pose_graph
from qcsa.pgo.pcm import chi_square_quantile, cycle_distances, maximum_consistent_set, pairwise_consistency
from qcsa.pgo.robust_backends import m_estimator_noise, optimise_with_backend, optimize_with_loop_noise
from qcsa.poses import se2_adjoint, se2_compose, se2_integrate, se2_log, se2_relative
from qcsa.report.claims import claim_rows, robust_backend_findings

PGO = PgoConfig(odometry_sigma=[0.05, 2.0], loop_sigma=[0.10, 5.0], max_evaluations=30)
ROBUST = RobustBackendsConfig(
    policies=["qcsa"],
    backends=["gaussian", "huber", "cauchy", "dcs", "gnc_tls", "gnc_gm", "pcm"],
    huber_k=1.345,
    cauchy_k=2.3849,
    dcs_phi=1.0,
    inlier_probability=0.99,
    gnc_max_iterations=100,
)


def _two_laps() -> tuple[np.ndarray, np.ndarray]:
    """Reference: two laps of a 10 m x 6 m rectangle in 1 m steps, turning left at each corner (65 keyframes;
    keyframe k + 32 is keyframe k); odometry: the same steps with a heading drift of 0.3 deg and a 1 % scale
    error per step."""
    steps = []
    for _ in range(2):
        for length in (10, 6, 10, 6):
            steps += [[1.0, 0.0, 0.0]] * (length - 1) + [[1.0, 0.0, np.pi / 2]]
    steps = np.array(steps)
    reference = se2_integrate(np.zeros(3), steps)
    drifted = steps * np.array([1.01, 1.01, 1.0]) + np.array([0.0, 0.0, np.deg2rad(0.3)])
    return reference, se2_integrate(np.zeros(3), drifted)


def _factors(reference: np.ndarray, pairs: list[tuple[int, int]], measurements: np.ndarray | None = None):
    pairs = np.array(pairs, dtype=np.int64)
    if measurements is None:
        measurements = se2_relative(reference[pairs[:, 0]], reference[pairs[:, 1]])
    return pd.DataFrame({
        "q": pairs[:, 0], "t": pairs[:, 1],
        "meas_x": measurements[:, 0], "meas_y": measurements[:, 1], "meas_yaw": measurements[:, 2],
    })  # fmt: skip


def _arrays(factors: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    return factors[["q", "t"]].to_numpy(), factors[["meas_x", "meas_y", "meas_yaw"]].to_numpy()


def _graph_with_outliers():
    """The two-lap graph with 6 true revisits (lap 2 keyframe k + 32 at lap 1 keyframe k) and 3 planted
    outliers: pairs 4.5-6 m apart measured as if in the same place (aliased look-alikes)."""
    reference, odometry = _two_laps()
    inliers = [(32 + k, k) for k in (2, 8, 14, 20, 26, 30)]
    outliers = [(40, 35), (50, 8), (60, 22)]
    aliased = np.array([[0.05, 0.0, 0.0], [0.0, 0.05, 0.0], [-0.05, 0.0, 0.02]])
    measurements = np.vstack([se2_relative(reference[[q for q, _ in inliers]], reference[[t for _, t in inliers]]),
                              aliased])  # fmt: skip
    factors = _factors(reference, inliers + outliers, measurements)
    planted = np.array([False] * len(inliers) + [True] * len(outliers))
    return reference, odometry, factors, planted


def test_the_planted_outliers_are_far_from_their_true_relative_pose():
    reference, _, factors, planted = _graph_with_outliers()
    true_relative = se2_relative(reference[factors["q"]], reference[factors["t"]])
    gap = np.hypot(*(true_relative[:, :2] - factors[["meas_x", "meas_y"]].to_numpy()).T)
    assert (gap[planted] > 3.0).all() and (gap[~planted] < 1e-9).all()


@pytest.mark.parametrize("backend", ["gnc_tls", "gnc_gm", "pcm"])
def test_deciding_backends_reject_the_planted_outliers_and_keep_the_inliers(backend):
    reference, odometry, factors, planted = _graph_with_outliers()
    result = optimise_with_backend(backend, factors, odometry, reference, PGO, ROBUST)
    np.testing.assert_array_equal(result.kept, ~planted)
    # Without the outliers the graph closes the loops: the ATE is the inlier-only Gaussian graph's.
    pairs, measurements = _arrays(factors[~planted])
    inliers_only = optimize_pose_graph(odometry, pairs, measurements, anchor=reference[0], config=PGO)
    np.testing.assert_allclose(result.poses, inliers_only.poses, atol=0.05)


def test_the_gaussian_backend_is_bent_by_the_outliers():
    reference, odometry, factors, planted = _graph_with_outliers()
    with_outliers = optimise_with_backend("gaussian", factors, odometry, reference, PGO, ROBUST)
    pcm = optimise_with_backend("pcm", factors, odometry, reference, PGO, ROBUST)
    error = [np.abs(r.poses[:, :2] - reference[:, :2]).max() for r in (with_outliers, pcm)]
    assert with_outliers.kept.all() and error[0] > 2 * error[1]


def test_gnc_counts_its_inner_solves_and_iterations():
    reference, odometry, factors, _ = _graph_with_outliers()
    result = optimise_with_backend("gnc_tls", factors, odometry, reference, PGO, ROBUST)
    assert result.evaluations is None and not result.budget_exhausted
    assert result.solves >= 2  # the initial solve and at least one outer iteration
    assert result.iterations >= result.solves


def test_gaussian_backend_through_the_interface_equals_qcsa_pgo():
    reference, odometry, factors, _ = _graph_with_outliers()
    pairs, measurements = _arrays(factors)
    expected = optimize_pose_graph(odometry, pairs, measurements, anchor=reference[0], config=PGO)
    result = optimise_with_backend("gaussian", factors, odometry, reference, PGO, ROBUST)
    np.testing.assert_array_equal(result.poses, expected.poses)
    assert (result.evaluations, result.iterations) == (expected.evaluations, expected.iterations)
    # The M-estimators' graph with the Gaussian loop noise is the same graph, optimised the same way.
    gaussian = gtsam.noiseModel.Diagonal.Sigmas(np.array([0.10, 0.10, np.deg2rad(5.0)]))
    same_graph = optimize_with_loop_noise(
        odometry, pairs, measurements, anchor=reference[0], config=PGO, loop_noise=gaussian
    )
    np.testing.assert_array_equal(same_graph.poses, expected.poses)
    assert same_graph.evaluations == expected.evaluations


def test_m_estimator_backends_obey_the_evaluation_cap():
    reference, odometry, factors, _ = _graph_with_outliers()
    capped = PgoConfig(odometry_sigma=[0.05, 2.0], loop_sigma=[0.10, 5.0], max_evaluations=2)
    result = optimise_with_backend("cauchy", factors, odometry, reference, capped, ROBUST)
    assert result.budget_exhausted and result.evaluations == 2


def _huber(e, k):
    return (1.0 if e <= k else k / e), (e**2 / 2 if e <= k else k * (e - k / 2))


def _cauchy(e, k):
    return k**2 / (k**2 + e**2), k**2 / 2 * np.log1p(e**2 / k**2)


def _dcs(e, phi):
    return (1.0 if e**2 <= phi else (2 * phi / (phi + e**2)) ** 2), None


@pytest.mark.parametrize(("backend", "formula", "parameter"), [
    ("huber", _huber, ROBUST.huber_k), ("cauchy", _cauchy, ROBUST.cauchy_k), ("dcs", _dcs, ROBUST.dcs_phi),
])  # fmt: skip
def test_m_estimator_weights_and_losses_match_gtsams_formulas(backend, formula, parameter):
    noise = m_estimator_noise(backend, PGO, ROBUST)
    sigmas = np.array([0.10, 0.10, np.deg2rad(5.0)])
    measured = gtsam.Pose2(1.0, 2.0, 0.3)
    for residual in ([0.01, -0.02, 0.01], [0.15, 0.0, 0.05], [0.5, -0.4, 0.3], [2.0, 1.0, -0.8]):
        e = float(np.linalg.norm(np.array(residual) / sigmas))  # block scheme: the whitened residual norm
        weight, loss = formula(e, parameter)
        assert noise.robust().weight(e) == pytest.approx(weight, rel=1e-12)
        # A loop factor with this residual: t at the measurement perturbed by Exp(residual), q at the origin.
        factor = gtsam.BetweenFactorPose2(0, 1, measured, noise)
        values = gtsam.Values()
        values.insert(0, gtsam.Pose2())
        values.insert(1, measured.compose(gtsam.Pose2.Expmap(np.array(residual))))
        if loss is not None:
            assert factor.error(values) == pytest.approx(loss, rel=1e-9)
        assert factor.error(values) == pytest.approx(noise.robust().loss(e), rel=1e-9)


def test_se2_helpers_match_gtsam():
    rng = np.random.default_rng(3)
    for x, y, yaw in rng.uniform([-20, -20, -3.1], [20, 20, 3.1], size=(10, 3)).tolist() + [[1.0, -2.0, 1e-9]]:
        pose = gtsam.Pose2(x, y, yaw)
        np.testing.assert_allclose(se2_log(np.array([x, y, yaw])), gtsam.Pose2.Logmap(pose), atol=1e-9)
        np.testing.assert_allclose(se2_adjoint(np.array([x, y, yaw])), pose.AdjointMap(), atol=1e-12)


def _exp(xi: np.ndarray) -> np.ndarray:
    pose = gtsam.Pose2.Expmap(xi)
    return np.array([pose.x(), pose.y(), pose.theta()])


def _cycle_perturbation(odometry, pairs, measurements, i, j, noise):
    """Log(C0^-1 C(noise)) and Log(C0) for the cycle q_i -> t_i -> t_j -> q_j -> q_i of loops i and j (in the
    frame of q_i), with the odometry steps and the two loop measurements perturbed on the right by ``noise``
    (3 per step, then 3 for loop i and 3 for loop j)."""
    steps = se2_relative(odometry[:-1], odometry[1:])
    n_steps = len(steps)
    (q_i, t_i), (q_j, t_j) = pairs[i], pairs[j]

    def cycle(noise):
        perturbed = np.array([se2_compose(s, _exp(noise[3 * k : 3 * k + 3])) for k, s in enumerate(steps)])
        poses = se2_integrate(odometry[0], perturbed)
        z_i = se2_compose(measurements[i], _exp(noise[3 * n_steps : 3 * n_steps + 3]))
        z_j = se2_compose(measurements[j], _exp(noise[3 * n_steps + 3 :]))
        chain = se2_compose(z_i, se2_relative(poses[t_i], poses[t_j]))
        chain = se2_compose(chain, se2_relative(z_j, np.zeros(3)))
        return se2_compose(chain, se2_relative(poses[q_j], poses[q_i]))

    nominal = cycle(np.zeros_like(noise))
    return se2_log(se2_relative(nominal, cycle(noise))), se2_log(nominal)


def test_cycle_distances_match_a_numerical_jacobian():
    """Brute force: the cycle's Jacobian in every odometry step and both loop noises by central differences."""
    _, odometry = _two_laps()
    odometry = odometry[:18]
    # Interleaved and nested pairs, so the two odometry chains of a cycle overlap in both directions; the
    # measurements are near the odometry's relative poses, so the cycles are nearly closed.
    pairs = np.array([[8, 1], [14, 10], [5, 12], [16, 2]])
    offsets = np.array([[0.05, -0.03, 0.01], [-0.1, 0.02, -0.03], [0.2, 0.1, 0.02], [0.0, -0.15, 0.05]])
    measurements = se2_relative(odometry[pairs[:, 0]], odometry[pairs[:, 1]]) + offsets
    distances = cycle_distances(odometry, pairs, measurements, PGO)
    n_steps = len(odometry) - 1
    step_variance = [0.05**2, 0.05**2, np.deg2rad(2.0) ** 2]
    loop_variance = [0.10**2, 0.10**2, np.deg2rad(5.0) ** 2]
    variance = np.diag(step_variance * n_steps + loop_variance * 2)
    for i in range(len(pairs)):
        for j in range(i + 1, len(pairs)):
            columns, residual = [], None
            for k in range(len(variance)):
                h = np.zeros(len(variance))
                h[k] = 1e-6
                plus, residual = _cycle_perturbation(odometry, pairs, measurements, i, j, h)
                minus, _ = _cycle_perturbation(odometry, pairs, measurements, i, j, -h)
                columns.append((plus - minus) / 2e-6)
            jacobian = np.array(columns).T
            covariance = jacobian @ variance @ jacobian.T
            expected = residual @ np.linalg.solve(covariance, residual)
            assert distances[i, j] == pytest.approx(expected, rel=1e-5)
            assert distances[j, i] == distances[i, j]


def test_pairwise_consistency_separates_true_from_aliased_loops_and_the_clique_keeps_the_true_ones():
    reference, odometry, factors, planted = _graph_with_outliers()
    pairs, measurements = _arrays(factors)
    consistent = pairwise_consistency(odometry, pairs, measurements, PGO, ROBUST.inlier_probability)
    assert consistent[np.ix_(~planted, ~planted)].all()
    assert not consistent[np.ix_(planted, ~planted)].any()
    np.testing.assert_array_equal(maximum_consistent_set(consistent), ~planted)


def test_maximum_consistent_set_of_a_hand_built_graph():
    # 0-1-2 a triangle, 3-4 an edge, 2-3 a bridge: the maximum clique is {0, 1, 2}.
    consistent = np.eye(5, dtype=bool)
    for a, b in [(0, 1), (1, 2), (0, 2), (3, 4), (2, 3)]:
        consistent[a, b] = consistent[b, a] = True
    np.testing.assert_array_equal(maximum_consistent_set(consistent), [True, True, True, False, False])


def test_maximum_consistent_set_joins_the_components_of_the_inconsistency_graph():
    # Inconsistent pairs: 0 with 1 and 2, 3 with 4 and 5; 6 is consistent with every factor. Best: {1, 2, 4, 5, 6}.
    consistent = np.ones((7, 7), dtype=bool)
    for a, b in [(0, 1), (0, 2), (3, 4), (3, 5)]:
        consistent[a, b] = consistent[b, a] = False
    np.testing.assert_array_equal(maximum_consistent_set(consistent), [False, True, True, False, True, True, True])


def test_robust_backend_findings_read_the_table_rows():
    table = pd.DataFrame({
        "policy": ["qcsa", "qcsa", "top1", "top1", "top1"],
        "backend": ["gaussian", "pcm", "gaussian", "gnc_tls", "huber"],
        "ate_max": [0.5, 0.5, 1.2, 0.6, 0.4],
        "harmful_rejected_share": [np.nan, 0.5, np.nan, 0.8, np.nan],
        "true_kept_share": [np.nan, 0.95, np.nan, 0.99, np.nan],
    })  # fmt: skip
    rows = claim_rows({"robust_backends": table}, robust_backend_findings())
    # QCSA + Gaussian 0.5 <= Top1 + GNC-TLS 0.6; but not <= Top1 + Huber 0.4 (the best); GNC-TLS helps Top1;
    # it rejects 80% of the harmful factors; PCM keeps 95% of QCSA's true factors.
    assert rows["holds"].tolist() == ["yes", "no", "yes", "yes", "yes"]
    assert rows["ours"].iloc[1] == "0.500 vs 0.400 m (huber)"
    assert claim_rows({}, robust_backend_findings())["holds"].eq("n.a.").all()
    # Top1 inserted no harmful factor: the share rejected is 0/0, n.a. and said so (not "nan").
    table.loc[3, "harmful_rejected_share"] = np.nan
    rows = claim_rows({"robust_backends": table}, robust_backend_findings())
    assert rows["holds"].iloc[3] == "n.a." and rows["ours"].iloc[3] == "none to count (share of 0)"


def test_chi_square_quantile_is_scipys_bit_for_bit():
    from scipy.stats import chi2

    for probability in (0.5, 0.9, 0.95, 0.99, 0.999, 1e-6):
        for dof in (1, 2, 3):
            assert chi_square_quantile(probability, dof) == chi2.ppf(probability, dof)
    assert chi_square_quantile(0.95, 3) == pytest.approx(7.814727903251178, abs=1e-12)
