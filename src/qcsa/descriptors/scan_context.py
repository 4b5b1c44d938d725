"""ScanContext (Kim & Kim, IROS 2018): polar max-height context, column-cosine distance.

Variant: the polar context of the reference C++ implementation with the Python
flavour of empty bins (bins start at 0, so heights below the floor clip to 0),
ring = floor(r / max_radius * rings) with points beyond ``max_radius`` dropped,
sector = floor(theta / 360 deg * sectors) with theta = atan2(y, x) in [0, 360).
The distance is 1 - mean column cosine over columns non-empty in both contexts,
minimised over all circular column shifts (exact brute force, no ring-key
pre-alignment). Heights are measured from the floor: z + ``height_offset_m``.
"""

from __future__ import annotations

import numpy as np

from qcsa.descriptors.base import Descriptor


class ScanContext(Descriptor):
    """Polar context of ``rings`` x ``sectors`` bins within ``max_radius_m`` (metres)."""

    def __init__(self, rings: int, sectors: int, max_radius_m: float, height_offset_m: float):
        self.rings = rings
        self.sectors = sectors
        self.max_radius_m = max_radius_m
        self.height_offset_m = height_offset_m

    def compute(self, points: np.ndarray) -> np.ndarray:
        """(rings, sectors) float32 context: max height above the floor per bin, 0 if empty."""
        x, y = points[:, 0].astype(np.float64), points[:, 1].astype(np.float64)
        height = points[:, 2].astype(np.float64) + self.height_offset_m
        radius = np.hypot(x, y)
        keep = (radius < self.max_radius_m) & (radius > 0)
        ring = np.floor(radius[keep] / self.max_radius_m * self.rings).astype(np.int64)
        theta = np.mod(np.arctan2(y[keep], x[keep]), 2.0 * np.pi)
        sector = np.minimum(np.floor(theta / (2.0 * np.pi) * self.sectors).astype(np.int64), self.sectors - 1)
        context = np.zeros(self.rings * self.sectors)
        np.maximum.at(context, ring * self.sectors + sector, height[keep])
        return context.reshape(self.rings, self.sectors).astype(np.float32)

    def distances(self, queries: np.ndarray, database: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Column-cosine distance in [0, 1] (1 where no column pair is comparable) and yaw.

        One matrix product per shift: for shift s, database column (j + s) mod S
        is compared with query column j; the best shift s* gives the yaw
        ``-s* * 2 pi / S`` wrapped to [-pi, pi) (rotating the database scan by
        it aligns it with the query).
        """
        q_cols, q_valid = _unit_columns(queries)
        d_cols, d_valid = _unit_columns(database)
        q_flat = q_cols.reshape(len(queries), -1)
        q_valid = q_valid.astype(np.float32)
        best = np.full((len(queries), len(database)), np.inf, dtype=np.float32)
        best_shift = np.zeros(best.shape, dtype=np.int64)
        for shift in range(self.sectors):
            shifted = np.roll(d_cols, -shift, axis=2).reshape(len(database), -1)
            cosine_sum = q_flat @ shifted.T
            comparable = q_valid @ np.roll(d_valid, -shift, axis=1).astype(np.float32).T
            with np.errstate(invalid="ignore", divide="ignore"):
                distance = np.where(comparable > 0, 1.0 - cosine_sum / comparable, 1.0)
            better = distance < best
            best = np.where(better, distance, best)
            best_shift = np.where(better, shift, best_shift)
        yaw = np.mod(-best_shift * (2.0 * np.pi / self.sectors) + np.pi, 2.0 * np.pi) - np.pi
        return np.clip(best, 0.0, 1.0).astype(np.float32), yaw


def _unit_columns(contexts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, R, S) contexts -> columns scaled to unit norm (zero if empty) and (N, S) non-empty mask."""
    contexts = np.asarray(contexts, dtype=np.float32)
    norms = np.linalg.norm(contexts, axis=1)
    valid = norms > 0
    unit = contexts / np.where(valid, norms, 1.0)[:, None, :]
    return unit, valid
