"""RING++ (Xu et al., T-RO 2023): BEV feature maps, Radon sinogram, translation-invariant |FFT|.

Variant: the evaluation path of the official code (lus6-Jenny/RING, ``bev_type``
feat / occ), re-implemented for the CPU (the official BEV code needs CUDA):

* Points with |x|, |y| < ``range_m`` and ``ground_m`` < h < ``max_height_m``
  are kept, h = z + ``height_offset_m`` being the height above the floor
  (reference: KITTI z > -1.0 m, z < 10 m in the sensor frame, |x|, |y| < 70 m).
  Deviation: they are reduced to one centroid per ``voxel_m`` voxel (the
  reference only removes duplicates, which ``voxel_m`` = 0 reproduces) to keep
  the neighbourhood features affordable on 64 x 1024 scans.
* Coordinates are normalised (x / range_m, y / range_m, h / max_height_m) and
  binned into a ``cells`` x ``cells`` BEV (row from x, column from y).
  ``bev="occupancy"`` (RING): one binary channel. ``bev="features"`` (RING++):
  six channels, per cell the maximum over its points (cells start at 0) of the
  LPD-Net features of the point's ``neighbours`` nearest neighbours on the
  normalised coordinates: change of curvature l3 / sum(l), omnivariance
  (l1 l2 l3)^(1/3) / sum(l), eigen-entropy -sum(e ln e) with e = l / sum(l),
  2-D eigen ratio of the xy covariance, maximum height difference and height
  variance (population covariances, l1 >= l2 >= l3, eigenvalues in closed form).
* Sinogram: own vectorised Radon transform (a fixed sparse operator, applied
  to the occupied BEV cells only: the others are 0), ``angles``
  projections over 360 degrees without the endpoint (the official CPU path;
  the GPU path's linspace(0, 2 pi) includes it), ``cells`` detector bins of one
  cell, each pixel centre inside the inscribed circle splatted linearly onto
  the two nearest bins (skimage rotates and sums instead; both ignore the
  corners, which are not rotation-safe).
* TIRING = |FFT| of each projection along the detector axis (translation
  invariant). A yaw change is a circular shift along the angle axis. Because
  projection theta + 180 deg is projection theta mirrored, TIRING repeats after
  180 degrees and columns k and cells - k are equal, so only angles in [0, 180)
  and frequencies 0..cells/2 are stored; sums over the full map are weighted
  accordingly (exact).
* Distance: each (scan, channel) TIRING map instance-normalised (zero mean,
  unit population variance over the full map; a constant map becomes 0);
  dist = 1 - max over shifts s of sum_c sum(a_c * shift_s(b_c)) / (C * angles *
  cells), i.e. 1 - the normalised cross-correlation, in [0, 2]. Deviation: the
  official ``batch_circorr`` takes the magnitude of each (channel, detector)
  correlation before summing and divides by 0.15 C H W, so identical scans
  score 1 - 1/(0.15 sqrt(120)) = 0.39 there; the bilinear form used here is
  what makes one matrix product per frequency possible, and identical scans
  score 0.
* Yaw: TIRING fixes the yaw only modulo 180 degrees (the reference resolves it
  later, with BEV correlations at theta and theta - pi). Here the first moment
  of each projection, m(theta) = sum_t t p_theta(t) (t in cells; it flips sign
  at theta + 180), picks the half-turn whose moment profiles correlate positively.

Descriptor array: float32 (C, angles / 2, cells / 2 + 2): TIRING for angles in
[0, 180) and frequencies 0..cells/2, then the first moment of each projection.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
import small_gicp
from pydantic import Field, NonNegativeFloat, PositiveFloat, validate_call
from scipy import sparse

from qcsa.descriptors.base import Descriptor, as_points, check_stack
from qcsa.descriptors.correlation import chunks, correlate, rows_per_block, shift_to_yaw, spectra
from qcsa.descriptors.ndt_map_code import voxel_groups

#: LPD-Net features kept by RING++ (indices 0, 1, 3, 10, 11, 12 of the 13).
FEATURES = (
    "change_of_curvature",
    "omnivariance",
    "eigen_entropy",
    "eigen_ratio_2d",
    "max_height_difference",
    "height_variance",
)


class RingPP(Descriptor):
    """RING++ (feature BEV) or RING (occupancy BEV): Radon |FFT| maps, circular cross-correlation over yaw."""

    label = "RING++"

    @validate_call
    def __init__(
        self,
        *,
        bev: Literal["features", "occupancy"],
        cells: Annotated[int, Field(ge=2, multiple_of=2)],
        angles: Annotated[int, Field(ge=2, multiple_of=2)],
        range_m: PositiveFloat,
        ground_m: float,
        max_height_m: PositiveFloat,
        height_offset_m: float,
        neighbours: Annotated[int, Field(ge=3)],
        voxel_m: NonNegativeFloat,
    ):
        if ground_m >= max_height_m:
            raise ValueError(f"ground_m ({ground_m}) must be below max_height_m ({max_height_m})")
        self.bev, self.cells, self.angles, self.range_m = bev, cells, angles, range_m
        self.ground_m, self.max_height_m, self.height_offset_m = ground_m, max_height_m, height_offset_m
        self.neighbours, self.voxel_m = neighbours, voxel_m
        self.channels = len(FEATURES) if bev == "features" else 1
        self.half_angles, self.frequencies = angles // 2, cells // 2 + 1
        self.shape = (self.channels, self.half_angles, self.frequencies + 1)
        self.radon, self.detector = _radon_operator(cells, angles)
        # Weight of each stored frequency in sums over the full map (k and cells - k are equal).
        self.frequency_weight = np.full(self.frequencies, 2.0)
        self.frequency_weight[[0, -1]] = 1.0

    # ------------------------------------------------------------------ description

    def normalised_points(self, points: np.ndarray) -> np.ndarray:
        """(n, 3) kept points in normalised coordinates (x / range, y / range, h / max height)."""
        xyz = as_points(points)
        height = xyz[:, 2] + self.height_offset_m
        keep = (
            (np.abs(xyz[:, 0]) < self.range_m)
            & (np.abs(xyz[:, 1]) < self.range_m)
            & (height > self.ground_m)
            & (height < self.max_height_m)
        )
        kept = np.stack([xyz[keep, 0], xyz[keep, 1], height[keep]])  # (3, n), metres
        if self.voxel_m > 0:
            inverse, counts = voxel_groups(kept.T, self.voxel_m)
            kept = np.stack([np.bincount(inverse, weights=axis) for axis in kept]) / counts
        else:
            kept = np.unique(kept.T, axis=0).T
        return (kept / np.array([[self.range_m], [self.range_m], [self.max_height_m]])).T

    def bev_cells(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The occupied BEV cells of one scan (sorted flat indices row * cells + column) and their (m, C) values.

        Values: occupancy 1, or per cell the maxima of the six point features
        (cells start at 0, so a negative maximum would read 0); every other cell is 0.
        """
        normalised = self.normalised_points(points)
        row = np.clip(np.floor((normalised[:, 0] + 1.0) * 0.5 * self.cells), 0, self.cells - 1).astype(np.int64)
        col = np.clip(np.floor((normalised[:, 1] + 1.0) * 0.5 * self.cells), 0, self.cells - 1).astype(np.int64)
        cell = row * self.cells + col
        if self.bev == "occupancy" or not len(normalised):
            occupied = np.unique(cell)
            return occupied, np.ones((len(occupied), self.channels))
        order = np.argsort(cell, kind="stable")
        cell = cell[order]
        starts = np.flatnonzero(np.r_[True, cell[1:] != cell[:-1]])
        features = point_features(normalised, self.neighbours)[order]
        return cell[starts], np.maximum(np.maximum.reduceat(features, starts, axis=0), 0.0)

    def compute(self, points: np.ndarray) -> np.ndarray:
        """float32 (C, angles / 2, cells / 2 + 2): TIRING half-map and the projection moments."""
        occupied, values = self.bev_cells(points)
        sinogram = (self.radon[:, occupied] @ values).T.reshape(self.channels, self.half_angles, self.cells)
        tiring = np.abs(np.fft.rfft(sinogram, axis=-1))
        moment = (sinogram * self.detector).sum(axis=-1)  # not BLAS (matmul), whose last bits follow the CPU
        return np.concatenate([tiring, moment[..., None]], axis=-1).astype(np.float32)

    # ------------------------------------------------------------------ distances

    def _normalised_maps(self, descriptors: np.ndarray) -> np.ndarray:
        """(N, C, angles / 2, frequencies) instance-normalised TIRING, weighted for full-map sums."""
        tiring = np.asarray(descriptors[..., :-1], dtype=np.float64)
        weight = self.frequency_weight
        count = self.half_angles * self.cells
        mean = (tiring * weight).sum(axis=(2, 3)) / count
        centred = tiring - mean[..., None, None]
        variance = (centred**2 * weight).sum(axis=(2, 3)) / count
        scale = np.where(variance > 0, 1.0 / np.sqrt(np.where(variance > 0, variance, 1.0)), 0.0)
        return centred * scale[..., None, None] * np.sqrt(weight)

    def _full_moments(self, descriptors: np.ndarray) -> np.ndarray:
        """(N, C, angles) projection moments over the full turn (sign flips after 180 degrees)."""
        moment = np.asarray(descriptors[..., -1], dtype=np.float64)
        return np.concatenate([moment, -moment], axis=-1)

    def distances(self, queries: np.ndarray, database: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(Q, D) float32 distances 1 - NCC in [0, 2] and yaw (radians)."""
        import torch

        queries = check_stack(queries, self.shape, "RingPP queries")
        database = check_stack(database, self.shape, "RingPP database")
        q_maps, d_maps = self._normalised_maps(queries), self._normalised_maps(database)
        q_spectra = spectra(q_maps.transpose(0, 1, 3, 2).reshape(len(queries), -1, self.half_angles))
        d_spectra = spectra(d_maps.transpose(0, 1, 3, 2).reshape(len(database), -1, self.half_angles))
        q_moments = spectra(self._full_moments(queries))
        d_moments = spectra(self._full_moments(database))
        normaliser = 0.5 * self.channels * self.angles * self.cells  # full-map sum = 2 x half-map sum
        scores = np.empty((len(queries), len(database)), dtype=np.float32)
        shifts = np.empty(scores.shape, dtype=np.int64)
        for rows in chunks(len(queries), rows_per_block(len(database) * self.angles * 4 * 4)):
            similarity = correlate(q_spectra[:, rows], d_spectra, self.half_angles) / normaliser
            best, shift = similarity.max(dim=0)
            moment = correlate(q_moments[:, rows], d_moments, self.angles)
            flipped = torch.gather(moment, 0, shift[None])[0] < 0
            scores[rows] = (1.0 - best).clamp(min=0.0).numpy()
            shifts[rows] = (shift + self.half_angles * flipped).numpy()
        return scores, shift_to_yaw(shifts, self.angles)

    def pair_distance(self, query: np.ndarray, candidate: np.ndarray) -> tuple[float, float]:
        """Distance and yaw of one pair from the full 360-degree maps by explicit shifts (reference for tests)."""
        a, b = (self._full_map(np.asarray(x, dtype=np.float64)) for x in (query, candidate))
        similarity = [(a * np.roll(b, -s, axis=1)).sum() / a.size for s in range(self.half_angles)]
        shift = int(np.argmax(similarity))
        m_a, m_b = self._full_moments(np.asarray(query)[None])[0], self._full_moments(np.asarray(candidate)[None])[0]
        if (m_a * np.roll(m_b, -shift, axis=1)).sum() < 0:
            shift += self.half_angles
        return float(max(1.0 - similarity[shift % self.half_angles], 0.0)), float(shift_to_yaw(shift, self.angles))

    def _full_map(self, descriptor: np.ndarray) -> np.ndarray:
        """(C, angles, cells) instance-normalised TIRING over the full turn and all frequencies."""
        half = descriptor[..., :-1]
        mirrored = np.concatenate([half, half[..., -2:0:-1]], axis=-1)
        full = np.concatenate([mirrored, mirrored], axis=1)
        centred = full - full.mean(axis=(1, 2), keepdims=True)
        std = centred.std(axis=(1, 2), keepdims=True)
        return np.where(std > 0, centred / np.where(std > 0, std, 1.0), 0.0)


def point_features(points: np.ndarray, neighbours: int) -> np.ndarray:
    """(n, 6) LPD-Net features (``FEATURES`` order) of each point's ``neighbours`` nearest points (itself included).

    ``points`` (n, 3) in the normalised coordinates; population covariances of each neighbourhood.
    """
    return neighbourhood_features(points, nearest_neighbours(points, min(neighbours, len(points))))


def neighbourhood_features(points: np.ndarray, index: np.ndarray) -> np.ndarray:
    """(n, 6) LPD-Net features of each point's neighbourhood ``points[index[i]]`` ((n, k) indices)."""
    k = index.shape[1]
    hood = [np.ascontiguousarray(points[:, axis])[index] for axis in range(3)]  # 3 x (n, k)
    centred = [axis - axis.mean(axis=1, keepdims=True) for axis in hood]
    covariance = np.empty((len(points), 3, 3))
    for i, j in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)):
        covariance[:, i, j] = covariance[:, j, i] = np.einsum("nk,nk->n", centred[i], centred[j]) / k
    eigen = _symmetric_eigenvalues(covariance).clip(min=0.0)
    total = eigen.sum(axis=1)
    safe_total = np.where(total > 0, total, 1.0)
    share = eigen / safe_total[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        entropy = -np.where(share > 0, share * np.log(share), 0.0).sum(axis=1)
    features = np.column_stack(
        [
            eigen[:, 2] / safe_total,
            np.cbrt(eigen.prod(axis=1)) / safe_total,
            entropy,
            _eigen_ratio_2d(covariance[:, 0, 0], covariance[:, 0, 1], covariance[:, 1, 1]),
            hood[2].max(axis=1) - hood[2].min(axis=1),
            covariance[:, 2, 2],
        ]
    )
    return np.where(total[:, None] > 0, features, 0.0)


def nearest_neighbours(points: np.ndarray, k: int) -> np.ndarray:
    """(n, k) indices of the ``k`` nearest of the (n, 3) ``points`` to each of them (itself included), nearest first.

    Exact Euclidean k-d tree search, one thread: small_gicp's tree, about two thirds
    of the time of scipy's cKDTree. Where two points tie for the k-th place either
    may be kept (the k-nearest set is not unique there), and the two trees can
    choose differently: on the default run 1 point of 11,646 in one lib03 scan.
    """
    return small_gicp.KdTree(points, num_threads=1).batch_knn_search(points, k, num_threads=1)[0].astype(np.int64)


def _symmetric_eigenvalues(matrices: np.ndarray) -> np.ndarray:
    """(n, 3) eigenvalues, descending, of (n, 3, 3) symmetric matrices in closed form (trigonometric solution).

    With q = trace / 3, p = sqrt(|A - q I|_F^2 / 6) and r = det((A - q I) / p) / 2 in [-1, 1],
    the eigenvalues are q + 2 p cos(arccos(r) / 3 + 2 pi j / 3), j = 0, 2, 1 in descending order.
    Absolute error about 1e-16 |A| (1e-8 |A| when two eigenvalues nearly coincide), against
    a LAPACK call per matrix that costs more than the rest of the point features.
    """
    xx, yy, hh = matrices[:, 0, 0], matrices[:, 1, 1], matrices[:, 2, 2]
    xy, xh, yh = matrices[:, 0, 1], matrices[:, 0, 2], matrices[:, 1, 2]
    q = (xx + yy + hh) / 3.0
    a, b, c = xx - q, yy - q, hh - q
    p = np.sqrt((a * a + b * b + c * c + 2.0 * (xy * xy + xh * xh + yh * yh)) / 6.0)
    determinant = a * b * c + 2.0 * xy * xh * yh - a * yh * yh - b * xh * xh - c * xy * xy
    safe_p = np.where(p > 0, p, 1.0)
    r = np.clip(0.5 * determinant / safe_p**3, -1.0, 1.0)
    phi = np.arccos(r) / 3.0
    largest = q + 2.0 * p * np.cos(phi)
    smallest = q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    return np.column_stack([largest, 3.0 * q - largest - smallest, smallest])


def _eigen_ratio_2d(xx: np.ndarray, xy: np.ndarray, yy: np.ndarray) -> np.ndarray:
    """Smaller over larger eigenvalue of each 2-D covariance [[xx, xy], [xy, yy]] (0 when the larger is 0)."""
    half_trace = 0.5 * (xx + yy)
    radius = np.hypot(0.5 * (xx - yy), xy)
    larger = half_trace + radius
    smaller = np.clip(half_trace - radius, 0.0, None)
    return np.where(larger > 0, smaller / np.where(larger > 0, larger, 1.0), 0.0)


def _radon_operator(cells: int, angles: int) -> tuple[sparse.csc_matrix, np.ndarray]:
    """Sparse (angles / 2 * cells, cells**2) Radon operator for angles in [0, 180) and the detector positions.

    Pixel (i, j) has centre (x, y) = (i + 0.5 - cells / 2, j + 0.5 - cells / 2)
    in cell units (row = x, column = y); only centres inside the inscribed
    circle contribute. Projection a is at theta = a * 360 / angles degrees and
    detector coordinate t = x cos(theta) + y sin(theta), bins of one cell
    centred at ``detector`` (the second return value, cells wide).
    """
    centre = np.arange(cells) + 0.5 - cells / 2
    x, y = np.meshgrid(centre, centre, indexing="ij")
    inside = np.flatnonzero(np.hypot(x, y).ravel() <= cells / 2)
    theta = np.arange(angles // 2) * (2.0 * np.pi / angles)
    t = x.ravel()[inside][None, :] * np.cos(theta)[:, None] + y.ravel()[inside][None, :] * np.sin(theta)[:, None]
    position = t + cells / 2 - 0.5
    lower = np.floor(position).astype(np.int64)
    upper_weight = position - lower
    rows, cols, weights = [], [], []
    for offset, weight in ((0, 1.0 - upper_weight), (1, upper_weight)):
        bin_index = lower + offset
        ok = (bin_index >= 0) & (bin_index < cells)
        angle_index = np.broadcast_to(np.arange(angles // 2)[:, None], bin_index.shape)
        rows.append((angle_index * cells + bin_index)[ok])
        cols.append(np.broadcast_to(inside[None, :], bin_index.shape)[ok])
        weights.append(weight[ok])
    operator = sparse.csc_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
        shape=(angles // 2 * cells, cells * cells),
    )
    return operator, centre
