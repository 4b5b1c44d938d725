import numpy as np

from qcsa.config import DriftOdometryConfig
from qcsa.io.keyframes import select_keyframes
from qcsa.poses import wrap_angle
from qcsa.sim.lidar import RaycastLidar
from qcsa.sim.odometry import drift_odometry, kiss_icp_odometry
from qcsa.sim.route import Route
from qcsa.sim.world import build_library_world
from tests.test_sim_route import _route
from tests.test_sim_world import tiny_simulation


def _keyframes(route):
    sensor = route.sensor_poses()
    return route.poses[select_keyframes(sensor[:, :3], sensor[:, 3:], 0.5, 20.0)]


def test_zero_noise_reproduces_the_reference():
    reference = _keyframes(_route(1, 60.0))
    cfg = DriftOdometryConfig(translation_noise_per_m=0.0, yaw_noise_deg=0.0, yaw_bias_deg_per_m=0.0)
    odometry = drift_odometry(reference, cfg, np.random.default_rng(0))
    np.testing.assert_allclose(odometry[:, :2], reference[:, :2], atol=1e-9)
    np.testing.assert_allclose(wrap_angle(odometry[:, 2] - reference[:, 2]), 0.0, atol=1e-9)


def test_drift_starts_at_the_reference_and_grows_with_distance():
    reference = _keyframes(_route(2, 80.0))
    cfg = DriftOdometryConfig(translation_noise_per_m=0.02, yaw_noise_deg=0.2, yaw_bias_deg_per_m=0.05)
    errors, final_yaw = [], []
    for seed in range(40):
        odometry = drift_odometry(reference, cfg, np.random.default_rng(seed))
        np.testing.assert_array_equal(odometry[0, :2], reference[0, :2])
        assert abs(wrap_angle(odometry[0, 2] - reference[0, 2])) < 1e-12
        errors.append(np.linalg.norm(odometry[:, :2] - reference[:, :2], axis=1))
        final_yaw.append(wrap_angle(odometry[-1, 2] - reference[-1, 2]))
    error = np.mean(errors, axis=0)
    quarters = np.array_split(error, 4)
    assert quarters[0].mean() < quarters[1].mean() < quarters[3].mean()
    # The bias sign is drawn per sequence: both signs occur, with about bias * length of yaw error.
    final_yaw = np.array(final_yaw)
    length = np.linalg.norm(np.diff(reference[:, :2], axis=0), axis=1).sum()
    assert (final_yaw > 0).any() and (final_yaw < 0).any()
    np.testing.assert_allclose(np.abs(final_yaw).mean(), np.deg2rad(0.05) * length, rtol=0.3)


def test_drift_is_deterministic_per_generator():
    reference = _keyframes(_route(3, 30.0))
    cfg = DriftOdometryConfig(translation_noise_per_m=0.02, yaw_noise_deg=0.2, yaw_bias_deg_per_m=0.05)
    a = drift_odometry(reference, cfg, np.random.default_rng([5, 1]))
    b = drift_odometry(reference, cfg, np.random.default_rng([5, 1]))
    np.testing.assert_array_equal(a, b)


def test_kiss_icp_tracks_a_short_straight_drive():
    sim = tiny_simulation(lidar={"beams": 64, "columns": 512})
    world = build_library_world(sim.world)
    aisle_y = np.unique(world.graph.nodes[:, 1])[1]
    x = np.arange(1.5, 9.5, 0.02)
    route = Route(np.column_stack([x, np.full_like(x, aisle_y), np.zeros_like(x)]), x - x[0], 0.8)
    sensor = route.sensor_poses()
    keyframes = select_keyframes(sensor[:, :3], sensor[:, 3:], 0.5, 20.0)
    lidar = RaycastLidar(*world.mesh(), sim.lidar)
    odometry = kiss_icp_odometry(
        route, keyframes, lidar, sim.odometry.kiss_icp, lambda f: np.random.default_rng([1, f, 1]), progress=False
    )
    assert odometry.shape == (len(keyframes), 3)
    np.testing.assert_allclose(odometry[0], route.poses[0], atol=1e-9)
    error = np.linalg.norm(odometry[:, :2] - route.poses[keyframes, :2], axis=1)
    assert error.max() < 0.1 * (x[-1] - x[0])
    assert np.abs(odometry[:, 2]).max() < np.deg2rad(2)
