"""Small synthetic scans shared by the descriptor tests."""

import numpy as np
import yaml

from tests.conftest import ROOT


def default_params(family: str) -> dict:
    """The constructor arguments of a descriptor family in config/config.yaml."""
    return yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["descriptors"][family]["params"]


def pillars(seed: int, n: int = 40, points_per_pillar: int = 150) -> np.ndarray:
    """Points on vertical cylinders of random radius and height around the sensor (0.8 m above the floor)."""
    rng = np.random.default_rng(seed)
    centre, radius = rng.uniform(-14, 14, (n, 1, 2)), rng.uniform(0.2, 1.2, (n, 1, 1))
    angle = rng.uniform(0, 2 * np.pi, (n, points_per_pillar, 1))
    xy = centre + radius * np.concatenate([np.cos(angle), np.sin(angle)], axis=2)
    z = -0.8 + rng.uniform(0, 1, (n, points_per_pillar, 1)) * rng.uniform(0.3, 3.0, (n, 1, 1))
    return np.concatenate([xy, z], axis=2).reshape(-1, 3)


def rotated(points: np.ndarray, angle: float) -> np.ndarray:
    """The points rotated by ``angle`` (radians) about +z."""
    c, s = np.cos(angle), np.sin(angle)
    return np.column_stack([c * points[:, 0] - s * points[:, 1], s * points[:, 0] + c * points[:, 1], points[:, 2]])
