"""NDT-Map-Code (Liao et al., IROS 2024): NDT-cell entropy and dominant-shape channels, 1 - |correlation|.

Variant: the KITTI path of the official code (SlamCabbage/NDTMC, brute-force
retrieval over all column shifts; the online histogram-KD-tree variant of
NDTMC-LIO-SAM is not used), with PCL ``VoxelGridCovariance`` semantics:

* Heights above the floor h = z + ``height_offset_m`` (metres). Voxels of
  ``cell_m`` aligned to the integer grid (floor(p / cell_m)); a voxel with at
  least ``min_points`` points (PCL's 6; the code's later n >= 5 filter is then
  implied) gets mean and covariance Sigma = (n - 1) / n * population covariance
  (PCL's scaling). Eigenvalues l1 <= l2 <= l3 (cyclic Jacobi rotations in
  plain float64 arithmetic, :func:`symmetric_eigenvalues`, so the codes do not
  follow the LAPACK kernel a CPU selects): voxels with l1 < 0 or l3 <= 0
  are dropped; l1, l2 are floored to 0.01 * l3 (PCL) and Sigma rebuilt.
* Cells whose mean lies within ``max_radius_m`` and at 0 <= h <= ``max_height_m``
  are binned by their mean into ``rings`` x ``sectors`` x ``layers`` as the C++
  ScanContext (ceil, 1-based, clamped); layer k = ceil(h / max_height_m * layers).
* Shape value v = l3 * l1 / l2**2; cells with 0 < v < 2.4 get shape id
  floor(v / 0.3) + 1 in 1..8, other cells are ignored for both channels.
* Channel 1 (rings x sectors): sum over the bin's cells of H * k / layers, H =
  3/2 (1 + ln 2 pi) + 1/2 ln det Sigma (differential entropy, nats).
* Channel 2 (rings x sectors): sum over layers of dominant_k * k / layers. The
  code keeps a dominant shape per (ring, sector, layer) online, in ascending PCL
  leaf index (z, then y, then x voxel index): a shape takes over when its count
  exceeds the current maximum and is at least 1/8 of the cells. With 8 shape ids
  the maximum count is always at least 1/8 of the cells, so the dominant shape
  is the id that first reached the final maximum count; that is computed here.
* Descriptor: float32 (2 * rings, sectors) = [channel 1; channel 2].
* Distance: each matrix minus its global mean, entries that were 0 kept at 0;
  dist = 1 - |sum(a * b)| / sqrt(sum(a^2) sum(b^2)) for the database matrix
  shifted by s columns, minimised over all shifts (1 when a matrix is all
  zero). Deviation: the code skips shifts whose distance is exactly 0, which
  only removes self-matches from its brute-force loop; they are kept here, so
  a scan scores 0 against itself. Scores lie in [0, 1].
"""

from __future__ import annotations

import numpy as np
from pydantic import PositiveFloat, PositiveInt, validate_call

from qcsa.descriptors.base import Descriptor, as_points, check_stack
from qcsa.descriptors.correlation import chunks, correlate, rows_per_block, shift_to_yaw, spectra

#: PCL's floor of the two smaller covariance eigenvalues, as a fraction of the largest.
MIN_EIGENVALUE_RATIO = 0.01
#: Width of one shape-value bin and the number of shape ids (values 0 < v < 2.4).
SHAPE_BIN = 0.3
SHAPE_IDS = 8
#: Differential entropy of a 3-D Gaussian without the log-determinant term, nats.
ENTROPY_CONSTANT = 1.5 * (1.0 + np.log(2.0 * np.pi))


#: Cyclic Jacobi sweeps of :func:`symmetric_eigenvalues`: convergence is quadratic, a 3 x 3 matrix reaches
#: machine precision in about four; the extra sweeps leave converged matrices unchanged (zero rotations).
JACOBI_SWEEPS = 8


def symmetric_eigenvalues(matrices: np.ndarray) -> np.ndarray:
    """(C, 3) ascending eigenvalues of (C, 3, 3) symmetric float64 matrices.

    Cyclic Jacobi rotations over the pairs (0, 1), (0, 2), (1, 2), vectorised over the matrices, in additions,
    multiplications, divisions and square roots only: each is exactly rounded, so the result is the same bits on
    every CPU, unlike ``np.linalg.eigvalsh``, whose LAPACK kernel (and last bits) follows the CPU's OpenBLAS
    core type. Rotation t = sign(theta) / (|theta| + sqrt(theta^2 + 1)), theta = (a_qq - a_pp) / (2 a_pq),
    the textbook form that keeps |t| <= 1.
    """
    a = np.array(matrices, dtype=np.float64, copy=True)
    for _ in range(JACOBI_SWEEPS):
        for p, q in ((0, 1), (0, 2), (1, 2)):
            apq = a[:, p, q]
            rotate = apq != 0.0
            if not rotate.any():
                continue
            safe_apq = np.where(rotate, apq, 1.0)
            with np.errstate(over="ignore", divide="ignore"):  # a negligible a_pq: theta = inf, t = 0
                theta = (a[:, q, q] - a[:, p, p]) / (2.0 * safe_apq)
                t = np.where(theta >= 0.0, 1.0, -1.0) / (np.abs(theta) + np.sqrt(theta * theta + 1.0))
            t = np.where(rotate, t, 0.0)
            c = (1.0 / np.sqrt(t * t + 1.0))[:, None]
            s = t[:, None] * c
            column_p, column_q = a[:, :, p].copy(), a[:, :, q].copy()  # A <- A J (columns p, q)
            a[:, :, p] = c * column_p - s * column_q
            a[:, :, q] = s * column_p + c * column_q
            row_p, row_q = a[:, p, :].copy(), a[:, q, :].copy()  # A <- J^T A (rows p, q)
            a[:, p, :] = c * row_p - s * row_q
            a[:, q, :] = s * row_p + c * row_q
    return np.sort(np.stack([a[:, 0, 0], a[:, 1, 1], a[:, 2, 2]], axis=1), axis=1)


class NdtMapCode(Descriptor):
    """NDT-Map-Code matrix of one scan; 1 - |correlation coefficient| over all column shifts."""

    label = "NDT-MC"

    @validate_call
    def __init__(
        self,
        *,
        cell_m: PositiveFloat,
        min_points: PositiveInt,
        rings: PositiveInt,
        sectors: PositiveInt,
        layers: PositiveInt,
        max_radius_m: PositiveFloat,
        max_height_m: PositiveFloat,
        height_offset_m: float,
    ):
        if min_points < 4:
            raise ValueError(f"min_points must be at least 4 for a full-rank covariance, got {min_points}")
        self.cell_m, self.min_points = cell_m, min_points
        self.rings, self.sectors, self.layers = rings, sectors, layers
        self.max_radius_m, self.max_height_m, self.height_offset_m = max_radius_m, max_height_m, height_offset_m
        self.shape = (2 * rings, sectors)

    # ------------------------------------------------------------------ description

    def cells(self, points: np.ndarray) -> dict[str, np.ndarray]:
        """The valid NDT cells of one scan, in PCL leaf order.

        Keys: ``mean`` (C, 3) metres (z as height above the floor) and
        ``eigenvalues`` (C, 3) of the covariance, ascending, floored as PCL does.
        """
        xyz = as_points(points)
        xyz[:, 2] += self.height_offset_m
        inverse, counts = voxel_groups(xyz, self.cell_m)
        voxels = len(counts)
        coordinates = np.ascontiguousarray(xyz.T)
        sums = np.stack([np.bincount(inverse, weights=axis, minlength=voxels) for axis in coordinates], 1)
        means = sums / counts[:, None]
        centred = coordinates - means[inverse].T
        population = np.empty((voxels, 3, 3))
        for i, j in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)):
            population[:, i, j] = np.bincount(inverse, weights=centred[i] * centred[j], minlength=voxels) / counts
            population[:, j, i] = population[:, i, j]
        enough = counts >= self.min_points
        covariance = population[enough] * ((counts[enough] - 1.0) / counts[enough])[:, None, None]
        eigenvalues = symmetric_eigenvalues(covariance)
        valid = (eigenvalues[:, 0] >= 0) & (eigenvalues[:, 2] > 0)
        eigenvalues = eigenvalues[valid]
        floor = MIN_EIGENVALUE_RATIO * eigenvalues[:, 2:3]
        eigenvalues[:, :2] = np.maximum(eigenvalues[:, :2], floor)
        return {"mean": means[enough][valid], "eigenvalues": eigenvalues}

    def compute(self, points: np.ndarray) -> np.ndarray:
        """(2 * rings, sectors) float32 NDT-Map-Code: [entropy channel; dominant-shape channel]."""
        cells = self.cells(points)
        mean, eigen = cells["mean"], cells["eigenvalues"]
        radius = np.hypot(mean[:, 0], mean[:, 1])
        height = mean[:, 2]
        shape_value = eigen[:, 2] * eigen[:, 0] / eigen[:, 1] ** 2
        keep = (
            (radius <= self.max_radius_m)
            & (height >= 0)
            & (height <= self.max_height_m)
            & (shape_value > 0)
            & (shape_value < SHAPE_BIN * SHAPE_IDS)
        )
        radius, height, mean, eigen = radius[keep], height[keep], mean[keep], eigen[keep]
        shape_value = shape_value[keep]
        shape_id = np.floor(shape_value / SHAPE_BIN).astype(np.int64) + 1
        ring = np.clip(np.ceil(radius / self.max_radius_m * self.rings), 1, self.rings).astype(np.int64) - 1
        theta = np.mod(np.degrees(np.arctan2(mean[:, 1], mean[:, 0])), 360.0)
        sector = np.clip(np.ceil(theta / 360.0 * self.sectors), 1, self.sectors).astype(np.int64) - 1
        layer = np.clip(np.ceil(height / self.max_height_m * self.layers), 1, self.layers).astype(np.int64)
        weight = layer / self.layers
        entropy = ENTROPY_CONSTANT + 0.5 * np.log(np.prod(eigen, axis=1))
        bins = self.rings * self.sectors
        column = ring * self.sectors + sector
        entropy_channel = np.bincount(column, weights=entropy * weight, minlength=bins)
        dominant_bin = column * self.layers + (layer - 1)
        occupied, dominant = _dominant_shape(dominant_bin, shape_id)
        shape_channel = np.bincount(
            occupied // self.layers, weights=dominant * ((occupied % self.layers) + 1) / self.layers, minlength=bins
        )
        return np.concatenate(
            [entropy_channel.reshape(self.rings, self.sectors), shape_channel.reshape(self.rings, self.sectors)]
        ).astype(np.float32)

    # ------------------------------------------------------------------ distances

    def distances(self, queries: np.ndarray, database: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(Q, D) float32 distances 1 - |correlation| in [0, 1] and yaw (radians)."""
        import torch

        q = _centred(check_stack(queries, self.shape, "NdtMapCode queries"))
        d = _centred(check_stack(database, self.shape, "NdtMapCode database"))
        q_norm = torch.from_numpy(np.linalg.norm(q.reshape(len(q), -1), axis=1)).float()
        d_norm = torch.from_numpy(np.linalg.norm(d.reshape(len(d), -1), axis=1)).float()
        q_spectra, d_spectra = spectra(q), spectra(d)
        scores = np.empty((len(q), len(d)), dtype=np.float32)
        shifts = np.empty(scores.shape, dtype=np.int64)
        for rows in chunks(len(q), rows_per_block(len(d) * self.sectors * 4 * 4)):
            product = correlate(q_spectra[:, rows], d_spectra, self.sectors)
            norms = q_norm[rows, None] * d_norm[None, :]
            distance = torch.where(norms > 0, 1.0 - product.abs() / norms.clamp(min=1e-30), 1.0)
            best, shift = distance.min(dim=0)
            scores[rows] = best.clamp(min=0.0).numpy()
            shifts[rows] = shift.numpy()
        return scores, shift_to_yaw(shifts, self.sectors)

    def pair_distance(self, query: np.ndarray, candidate: np.ndarray) -> tuple[float, float]:
        """Distance and yaw of one pair by an explicit loop over column shifts (reference for tests)."""
        a, b = _centred(np.asarray(query)[None])[0], _centred(np.asarray(candidate)[None])[0]
        norms = np.linalg.norm(a) * np.linalg.norm(b)
        best, best_shift = np.inf, 0
        for s in range(self.sectors):
            distance = 1.0 - abs((a * np.roll(b, -s, axis=1)).sum()) / norms if norms > 0 else 1.0
            if distance < best:
                best, best_shift = distance, s
        return float(max(best, 0.0)), float(shift_to_yaw(best_shift, self.sectors))


def voxel_groups(points: np.ndarray, size_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Voxel of each of the (n, 3) ``points`` (an index into the occupied voxels) and the points per voxel.

    Voxels of ``size_m`` metres are aligned to the integer grid (floor(p / size_m)) and
    numbered in lexicographic order of their (z, y, x) index, PCL's leaf-index order,
    through one packed int64 key per point (one 1-D sort instead of sorting index rows).
    """
    index = np.floor(points.T / size_m).astype(np.int64)
    index -= index.min(axis=1, keepdims=True, initial=0)
    span = index.max(axis=1, initial=0) + 1
    key = (index[2] * span[1] + index[1]) * span[0] + index[0]
    _, inverse, counts = np.unique(key, return_inverse=True, return_counts=True)
    return inverse, counts


def _dominant_shape(bins: np.ndarray, shape_id: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per occupied bin (sorted), the shape id that first reached the bin's maximum count.

    ``bins`` and ``shape_id`` list the cells in iteration order.
    """
    order = np.arange(len(bins))
    by_group = np.lexsort((order, shape_id, bins))
    group_key = bins[by_group] * (SHAPE_IDS + 1) + shape_id[by_group]
    group_start = np.r_[True, group_key[1:] != group_key[:-1]]
    start_index = np.maximum.accumulate(np.where(group_start, np.arange(len(bins)), 0))
    occurrence = np.arange(len(bins)) - start_index + 1
    occupied, bin_index = np.unique(bins, return_inverse=True)
    most = np.zeros(len(occupied), dtype=np.int64)
    np.maximum.at(most, bin_index[by_group], occurrence)
    reached = occurrence == most[bin_index[by_group]]
    first = np.full(len(occupied), len(bins), dtype=np.int64)
    np.minimum.at(first, bin_index[by_group][reached], order[by_group][reached])
    return occupied, shape_id[first]


def _centred(matrices: np.ndarray) -> np.ndarray:
    """Each matrix minus its global mean, entries that were zero kept at zero (float64)."""
    matrices = np.asarray(matrices, dtype=np.float64)
    means = matrices.reshape(len(matrices), -1).mean(axis=1)[:, None, None]
    return np.where(matrices != 0, matrices - means, 0.0)
