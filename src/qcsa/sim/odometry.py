"""Odometry for simulated sequences: integrated noisy keyframe motion, or KISS-ICP on a scan stream."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from qcsa.config import DriftOdometryConfig, KissIcpOdometryConfig
from qcsa.io.keyframes import select_keyframes
from qcsa.io.scans import points_from_range_image
from qcsa.poses import se2_compose, se2_integrate, se2_relative
from qcsa.progress import progress_bar
from qcsa.sim.lidar import RaycastLidar
from qcsa.sim.route import Route


def drift_odometry(reference: np.ndarray, cfg: DriftOdometryConfig, rng: np.random.Generator) -> np.ndarray:
    """(K, 3) odometry poses (x, y, yaw) drifting away from the (K, 3) reference keyframe poses.

    Model: for each keyframe step i -> i+1 the true SE(2) motion
    (dx, dy, dyaw) = reference_i^-1 reference_{i+1} is corrupted as

    * dx += N(0, (k_t |d|)^2), dy += N(0, (k_t |d|)^2), with |d| the step length
      in metres and k_t = ``translation_noise_per_m``;
    * dyaw += N(0, yaw_noise_deg^2) + b |d|, with b = +-``yaw_bias_deg_per_m``
      and one random sign per call (per sequence): a gyro-like heading bias.

    The noisy steps are chained from the reference's first pose (no alignment),
    so the error is zero at keyframe 0 and grows with the distance travelled.
    """
    reference = np.asarray(reference, dtype=np.float64)
    steps = se2_relative(reference[:-1], reference[1:])
    length = np.hypot(steps[:, 0], steps[:, 1])
    bias_sign = rng.choice([-1.0, 1.0])
    noise_xy = rng.standard_normal((len(steps), 2)) * (cfg.translation_noise_per_m * length)[:, None]
    noise_yaw = np.deg2rad(cfg.yaw_noise_deg) * rng.standard_normal(len(steps))
    bias_yaw = bias_sign * np.deg2rad(cfg.yaw_bias_deg_per_m) * length
    noisy = steps + np.column_stack([noise_xy, noise_yaw + bias_yaw])
    return se2_integrate(reference[0], noisy)


def kiss_icp_odometry(
    route: Route,
    keyframe_index: np.ndarray,
    lidar: RaycastLidar,
    cfg: KissIcpOdometryConfig,
    scan_rng: Callable[[int], np.random.Generator],
    progress: bool = True,
) -> np.ndarray:
    """(K, 3) KISS-ICP odometry at the keyframes ``keyframe_index`` (indices into the dense route).

    The stream is every dense sample where the reference has moved
    ``frame_spacing_m`` or turned ``max_yaw_step_deg`` since the last stream
    frame, plus every keyframe. Each stream frame f is ray-cast with
    ``scan_rng(f)`` and registered by KISS-ICP (no deskewing: simulated scans
    are instantaneous); its pose relative to the first frame is composed onto
    the reference's first pose.
    """
    from kiss_icp.config import load_config  # imported here: only this optional model needs it
    from kiss_icp.kiss_icp import KissICP

    sensor = route.sensor_poses()
    stream = select_keyframes(sensor[:, :3], sensor[:, 3:], cfg.frame_spacing_m, cfg.max_yaw_step_deg)
    stream = np.union1d(stream, keyframe_index)
    kiss_cfg = load_config(None)
    kiss_cfg.data.max_range = cfg.max_range_m
    kiss_cfg.data.min_range = cfg.min_range_m
    kiss_cfg.data.deskew = False
    kiss_cfg.mapping.voxel_size = cfg.voxel_size_m  # load_config derived it from the default range
    odometry = KissICP(kiss_cfg)
    relative = np.empty((len(stream), 3))
    for i, frame in enumerate(progress_bar(stream, desc="kiss-icp", unit="frame", disable=not progress)):
        ranges = lidar.scan(route.poses[frame], scan_rng(int(frame)))
        points = points_from_range_image(ranges, lidar.elevation, lidar.azimuth).astype(np.float64)
        odometry.register_frame(points, np.zeros(len(points)))
        pose = odometry.last_pose
        relative[i] = pose[0, 3], pose[1, 3], np.arctan2(pose[1, 0], pose[0, 0])
    at_keyframes = relative[np.searchsorted(stream, keyframe_index)]
    return se2_compose(route.poses[stream[0]], at_keyframes)
