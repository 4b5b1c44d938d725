"""Descriptors defined outside the package, loaded through the registry as ``tests.plugin_descriptor:<Class>``."""

import numpy as np

from qcsa.descriptors import Descriptor


class RangeHistogram(Descriptor):
    """Normalised histogram of horizontal point ranges; score = half the L1 distance (in [0, 1]); no yaw."""

    def __init__(self, bins: int, max_range_m: float):
        if bins <= 0 or max_range_m <= 0:
            raise ValueError("bins and max_range_m must be positive")
        self.bins, self.max_range_m = bins, max_range_m

    def compute(self, points: np.ndarray) -> np.ndarray:
        ranges = np.hypot(points[:, 0], points[:, 1])
        counts, _ = np.histogram(ranges, bins=self.bins, range=(0.0, self.max_range_m))
        return (counts / max(counts.sum(), 1)).astype(np.float32)

    def distances(self, queries: np.ndarray, database: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        scores = 0.5 * np.abs(queries[:, None, :] - database[None, :, :]).sum(axis=2)
        return scores.astype(np.float32), np.full(scores.shape, np.nan)


class Unfinished(Descriptor):
    """Implements compute only: the registry must refuse it."""

    def compute(self, points: np.ndarray) -> np.ndarray:
        return np.zeros(1, np.float32)
