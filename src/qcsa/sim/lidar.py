"""A spinning LiDAR simulated by ray casting a triangle mesh with Open3D (Embree).

Sensor frame: x forward, y left, z up. Beam i has elevation ``elevation[i]``
(row 0 is the top beam), column j has azimuth ``azimuth[j] = 2 pi j / W``
counter-clockwise from x. The point of pixel (i, j) with range r is
``r * (cos e_i cos a_j, cos e_i sin a_j, sin e_i)``, the convention of
:mod:`qcsa.io.scans`. Scans are instantaneous (no motion distortion). A scan
may add a second, small scene (the people and carts of the moment) to the
static one: each ray returns the nearer of its two hits.
"""

from __future__ import annotations

import numpy as np
import open3d as o3d

from qcsa.config import LidarConfig
from qcsa.io.scans import beam_directions


def beam_tables(cfg: LidarConfig) -> tuple[np.ndarray, np.ndarray]:
    """(H,) beam elevations, top beam first, and (W,) column azimuths in [0, 2 pi), radians."""
    low, high = np.deg2rad(cfg.vertical_fov_deg)
    elevation = np.linspace(high, low, cfg.beams)
    azimuth = 2.0 * np.pi * np.arange(cfg.columns) / cfg.columns
    return elevation, azimuth


def mesh_scene(vertices: np.ndarray, triangles: np.ndarray) -> o3d.t.geometry.RaycastingScene:
    """An Open3D ray-casting scene of one triangle mesh ((V, 3) vertices in metres, (T, 3) vertex indices)."""
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.ascontiguousarray(vertices, dtype=np.float32)),
        o3d.core.Tensor(np.ascontiguousarray(triangles, dtype=np.uint32)),
    )
    return scene


class RaycastLidar:
    """A LiDAR over one static mesh; the Embree scene is built once and reused for every scan."""

    def __init__(self, vertices: np.ndarray, triangles: np.ndarray, cfg: LidarConfig):
        self.cfg = cfg
        self.scene = mesh_scene(vertices, triangles)
        self.elevation, self.azimuth = beam_tables(cfg)
        self._directions = beam_directions(self.elevation, self.azimuth).reshape(-1, 3)

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) of the range images."""
        return len(self.elevation), len(self.azimuth)

    def scan(
        self, pose: np.ndarray, rng: np.random.Generator, dynamic: o3d.t.geometry.RaycastingScene | None = None
    ) -> np.ndarray:
        """float32 (H, W) range image in metres (0 = no return) from planar sensor pose (x, y, yaw).

        The sensor sits ``mount_height_m`` above the floor. Each ray's first hit
        (in the static scene or, if given, the ``dynamic`` one, whichever is nearer)
        gets Gaussian range noise (sigma ``range_noise_m``); a return is dropped
        with probability ``dropout_rate`` or when its noisy range is outside
        [min_range_m, max_range_m]. ``rng`` supplies all randomness, so a scan is
        reproduced bit-exactly by the same generator state.
        """
        x, y, yaw = np.asarray(pose, dtype=np.float64)
        c, s = np.cos(yaw), np.sin(yaw)
        d = self._directions
        rays = np.empty((len(d), 6), dtype=np.float32)
        rays[:, 0], rays[:, 1], rays[:, 2] = x, y, self.cfg.mount_height_m
        rays[:, 3] = c * d[:, 0] - s * d[:, 1]
        rays[:, 4] = s * d[:, 0] + c * d[:, 1]
        rays[:, 5] = d[:, 2]
        ray_tensor = o3d.core.Tensor(rays)
        hit = self.scene.cast_rays(ray_tensor)["t_hit"].numpy()
        if dynamic is not None:
            hit = np.minimum(hit, dynamic.cast_rays(ray_tensor)["t_hit"].numpy())
        hit = hit.astype(np.float64)
        noisy = hit + self.cfg.range_noise_m * rng.standard_normal(len(hit))
        kept = rng.random(len(hit)) >= self.cfg.dropout_rate
        valid = np.isfinite(hit) & kept & (noisy >= self.cfg.min_range_m) & (noisy <= self.cfg.max_range_m)
        return np.where(valid, noisy, 0.0).astype(np.float32).reshape(self.shape)
