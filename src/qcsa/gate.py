"""The shared G-ICP gate: registration of keyframe pairs and the precision decision.

A pair ``(q, t)`` registers the database scan ``t`` (source) onto the query
scan ``q`` (target). The result ``T`` is a 4x4 rigid transform, metres, that
maps database-frame points into the query frame, i.e. the pose of keyframe t in
the frame of keyframe q (``T_q^-1 T_t``). The initial guess is a rotation about
+z by the descriptor's yaw estimate (rotating the database scan by it aligns it
with the query scan) with zero translation; a NaN yaw (a family without a yaw
estimate) starts from the identity.

Both backends register the voxelised clouds with G-ICP (plane-regularised
covariances, epsilon 1e-3 in both libraries) and the same correspondence
distance and iteration cap:

* ``small_gicp`` (default): ``preprocess_points`` (voxel grid + covariances from
  its default 10 neighbours), then ``align`` with the target's KD-tree;
  convergence at its default 0.1 deg / 1 mm update.
* ``open3d`` (reference): ``voxel_down_sample``, normals from 20 neighbours (what
  ``registration_generalized_icp`` estimates itself when none are given), then
  ``registration_generalized_icp``; convergence at its default relative
  fitness/RMSE change of 1e-6. Open3D's thread count is the process-wide
  ``OMP_NUM_THREADS``.

Fitness and inlier RMSE follow Open3D's definitions for both backends and are
computed by one exact KD-tree pass at the final pose, on the backend's own
voxelised clouds: fitness is the share of source points whose nearest target
point is closer than the maximum correspondence distance, inlier RMSE (metres)
the root mean squared distance over those points (0 when there are none).

Each scan of a batch is preprocessed once; ``runtime_ms`` of a pair is the wall
time of its alignment plus the fitness pass, without the shared preprocessing.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import importlib

import numpy as np
import pandas as pd
import small_gicp
from scipy.spatial import cKDTree
from tqdm import tqdm

from qcsa.config import GateConfig
from qcsa.io.atomic import atomic_write
from qcsa.io.scans import ScanStore
from qcsa.poses import se2_relative, wrap_angle

# Covariance neighbourhoods of the two libraries' own G-ICP preprocessing.
SMALL_GICP_NEIGHBOURS = 10
OPEN3D_NEIGHBOURS = 20

TRANSFORM_COLUMNS = tuple(f"T_{row}{col}" for row in range(4) for col in range(4))
SETTING_COLUMNS = ("backend", "voxel_m", "max_correspondence_m", "max_iterations")
GATE_COLUMNS = (
    "q", "t", "init_yaw", "fitness", "inlier_rmse", *TRANSFORM_COLUMNS, "runtime_ms", *SETTING_COLUMNS
)


class GateTableError(ValueError):
    """A gate table does not follow the contract; the message names the source."""


@dataclass(frozen=True, eq=False)
class PreparedScan:
    """One scan ready for registration: voxelised points, their KD-tree and the backend's cloud."""

    points: np.ndarray  # (n, 3) float64 voxelised sensor-frame points, metres
    tree: cKDTree  # exact nearest-neighbour search on ``points`` (the fitness pass)
    native: Any  # small_gicp (PointCloud, KdTree) or an open3d PointCloud with normals
    backend: str


@dataclass(frozen=True)
class Registration:
    """Result of registering one pair: ``transform`` (4, 4) maps database points into the query frame."""

    transform: np.ndarray
    fitness: float
    inlier_rmse: float
    runtime_ms: float



def _open3d():
    """The open3d module, imported on first use (it takes ~1 s; the factor and table jobs never need it)."""
    return importlib.import_module("open3d")

def prepare_scan(points: np.ndarray, config: GateConfig, num_threads: int = 1) -> PreparedScan:
    """Voxelise a (n, 3) sensor-frame scan at ``config.voxel_m`` and build what the backend needs."""
    points = np.asarray(points)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f"a scan must be an (n, 3) array of points, got shape {points.shape}")
    if len(points) == 0:
        raise ValueError("the scan is empty")
    points = points.astype(np.float64)
    if not np.isfinite(points).all():
        raise ValueError("the scan contains non-finite coordinates")
    if config.backend == "small_gicp":
        cloud, kdtree = small_gicp.preprocess_points(
            points,
            downsampling_resolution=config.voxel_m,
            num_neighbors=SMALL_GICP_NEIGHBOURS,
            num_threads=num_threads,
        )
        voxelised, native, needed = cloud.points()[:, :3].copy(), (cloud, kdtree), SMALL_GICP_NEIGHBOURS
    else:
        o3d = _open3d()
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
        cloud = cloud.voxel_down_sample(config.voxel_m)
        voxelised, native, needed = np.asarray(cloud.points).copy(), cloud, OPEN3D_NEIGHBOURS
    if len(voxelised) < needed:
        raise ValueError(
            f"the scan has {len(voxelised)} points after voxelisation at {config.voxel_m} m; "
            f"{config.backend} G-ICP estimates covariances from {needed} neighbours and needs that many"
        )
    if config.backend == "open3d":
        cloud.estimate_normals(_open3d().geometry.KDTreeSearchParamKNN(OPEN3D_NEIGHBOURS))
    return PreparedScan(voxelised, cKDTree(voxelised), native, config.backend)


def alignment_quality(
    source_points: np.ndarray,
    target_tree: cKDTree,
    transform: np.ndarray,
    max_correspondence_m: float,
    num_threads: int = 1,
) -> tuple[float, float]:
    """Open3D-definition (fitness, inlier RMSE in m) of (n, 3) source points moved by ``transform``."""
    moved = source_points @ transform[:3, :3].T + transform[:3, 3]
    distance, _ = target_tree.query(
        moved, k=1, distance_upper_bound=max_correspondence_m, workers=num_threads
    )
    inlier = distance < max_correspondence_m
    n_inliers = int(inlier.sum())
    rmse = float(np.sqrt(np.mean(distance[inlier] ** 2))) if n_inliers else 0.0
    return n_inliers / len(source_points), rmse


def initial_guess(init_yaw: float) -> np.ndarray:
    """(4, 4) rotation about +z by ``init_yaw`` radians (identity for NaN), zero translation."""
    yaw = 0.0 if np.isnan(init_yaw) else float(init_yaw)
    guess = np.eye(4)
    guess[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    return guess


def register(
    query: PreparedScan,
    database: PreparedScan,
    init_yaw: float,
    config: GateConfig,
    num_threads: int = 1,
) -> Registration:
    """G-ICP of the database scan onto the query scan from the yaw guess, then the fitness pass."""
    if query.backend != config.backend or database.backend != config.backend:
        raise ValueError(
            f"scans prepared for {query.backend}/{database.backend} "
            f"cannot be registered with {config.backend}"
        )
    start = time.perf_counter()
    guess = initial_guess(init_yaw)
    if config.backend == "small_gicp":
        result = small_gicp.align(
            query.native[0],
            database.native[0],
            query.native[1],
            init_T_target_source=guess,
            registration_type="GICP",
            max_correspondence_distance=config.max_correspondence_m,
            num_threads=num_threads,
            max_iterations=config.max_iterations,
        )
        transform = np.array(result.T_target_source, dtype=np.float64)
    else:
        o3d = _open3d()
        result = o3d.pipelines.registration.registration_generalized_icp(
            database.native,
            query.native,
            config.max_correspondence_m,
            guess,
            o3d.pipelines.registration.TransformationEstimationForGeneralizedICP(),
            o3d.pipelines.registration.ICPConvergenceCriteria(max_iteration=config.max_iterations),
        )
        transform = np.array(result.transformation, dtype=np.float64)
    fitness, rmse = alignment_quality(
        database.points, query.tree, transform, config.max_correspondence_m, num_threads
    )
    return Registration(transform, fitness, rmse, 1e3 * (time.perf_counter() - start))


def passes_gate(fitness: np.ndarray, inlier_rmse: np.ndarray, config: GateConfig) -> np.ndarray:
    """The precision gate: fitness >= ``fitness_min`` and inlier RMSE <= ``rmse_max_m`` (bool array)."""
    return (np.asarray(fitness) >= config.fitness_min) & (np.asarray(inlier_rmse) <= config.rmse_max_m)


def _requests(pairs: np.ndarray, init_yaw: np.ndarray, n_scans: int) -> tuple[np.ndarray, np.ndarray]:
    """Validated (M, 2) int64 pairs and (M,) float64 yaws, one row per unique pair, sorted by (q, t)."""
    pairs = np.asarray(pairs)
    init_yaw = np.asarray(init_yaw, dtype=np.float64)
    if pairs.size == 0:
        pairs = pairs.reshape(0, 2).astype(np.int64)
        init_yaw = init_yaw.reshape(0)
    if pairs.ndim != 2 or pairs.shape[1] != 2 or pairs.dtype.kind not in "iu":
        raise ValueError(
            f"pairs must be an integer (M, 2) array of (q, t), got {pairs.dtype} {pairs.shape}"
        )
    if init_yaw.shape != (len(pairs),):
        raise ValueError(f"init_yaw must have shape ({len(pairs)},), got {init_yaw.shape}")
    pairs = pairs.astype(np.int64)
    if len(pairs) and (pairs.min() < 0 or pairs.max() >= n_scans):
        raise ValueError(f"pair indices must lie in [0, {n_scans})")
    if (pairs[:, 0] == pairs[:, 1]).any():
        raise ValueError("a pair (q, t) needs two different keyframes")
    order = np.lexsort((pairs[:, 1], pairs[:, 0]))
    pairs, init_yaw = pairs[order], init_yaw[order]
    first = np.ones(len(pairs), dtype=bool)
    first[1:] = (pairs[1:] != pairs[:-1]).any(axis=1)
    group = np.cumsum(first) - 1
    if not _same_yaw(init_yaw, init_yaw[first][group]).all():
        raise ValueError("a pair is requested twice with different initial yaws")
    return pairs[first], init_yaw[first]


def _same_yaw(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Element-wise equality that treats two NaNs (no yaw estimate) as equal."""
    return (a == b) | (np.isnan(a) & np.isnan(b))


def gate_pairs(
    scans: ScanStore,
    pairs: np.ndarray,
    init_yaw: np.ndarray,
    config: GateConfig,
    *,
    num_threads: int = 1,
    progress: bool = True,
) -> pd.DataFrame:
    """Register every unique (q, t) of ``pairs`` (M, 2) with yaws (M,); the gate table (GATE_COLUMNS).

    Scans are loaded and preprocessed once each and released after their last
    pair. Rows are sorted by (q, t). A tqdm bar on stderr shows the progress.
    """
    pairs, init_yaw = _requests(pairs, init_yaw, len(scans))
    last_use = np.full(len(scans), -1, dtype=np.int64)
    np.maximum.at(last_use, pairs.ravel(), np.repeat(np.arange(len(pairs)), 2))
    prepared: dict[int, PreparedScan] = {}

    def scan(k: int) -> PreparedScan:
        if k not in prepared:
            try:
                prepared[k] = prepare_scan(scans.load(k), config, num_threads)
            except ValueError as exc:
                raise ValueError(f"{getattr(scans, 'folder', 'scans')}: scan {k}: {exc}") from None
        return prepared[k]

    results = []
    bar = tqdm(
        zip(pairs, init_yaw), total=len(pairs), desc=f"G-ICP gate ({config.backend})", disable=not progress
    )
    for i, ((q, t), yaw) in enumerate(bar):
        results.append(register(scan(int(q)), scan(int(t)), yaw, config, num_threads))
        for k in (q, t):
            if last_use[k] == i:
                del prepared[int(k)]
    return _table(pairs, init_yaw, results, config)


def _table(
    pairs: np.ndarray, init_yaw: np.ndarray, results: list[Registration], config: GateConfig
) -> pd.DataFrame:
    """The gate table of registered pairs in GATE_COLUMNS order."""
    transforms = np.array([r.transform for r in results]).reshape(len(results), 16)
    table = pd.DataFrame({"q": pairs[:, 0], "t": pairs[:, 1], "init_yaw": init_yaw})
    table["fitness"] = np.array([r.fitness for r in results], dtype=np.float64)
    table["inlier_rmse"] = np.array([r.inlier_rmse for r in results], dtype=np.float64)
    for i, name in enumerate(TRANSFORM_COLUMNS):
        table[name] = transforms[:, i]
    table["runtime_ms"] = np.array([r.runtime_ms for r in results], dtype=np.float64)
    table["backend"] = config.backend
    table["voxel_m"] = config.voxel_m
    table["max_correspondence_m"] = config.max_correspondence_m
    table["max_iterations"] = np.int64(config.max_iterations)
    return table


def update_gate_table(
    existing: pd.DataFrame | None,
    scans: ScanStore,
    pairs: np.ndarray,
    init_yaw: np.ndarray,
    config: GateConfig,
    *,
    num_threads: int = 1,
    progress: bool = True,
) -> tuple[pd.DataFrame, int]:
    """Merge the requested pairs into ``existing`` (None = empty); registers only pairs not yet in it.

    Returns the merged table sorted by (q, t) and the number of newly registered
    pairs. The existing rows must come from the same backend, voxel size,
    correspondence distance and iteration cap, and a pair already present must
    be requested with the same initial yaw; otherwise the cache is stale and a
    ValueError says so.
    """
    pairs, init_yaw = _requests(pairs, init_yaw, len(scans))
    if existing is None or len(existing) == 0:
        table = gate_pairs(scans, pairs, init_yaw, config, num_threads=num_threads, progress=progress)
        return table, len(table)
    existing = validate_gate_table(existing, "existing gate table")
    settings = (config.backend, config.voxel_m, config.max_correspondence_m, config.max_iterations)
    stale = existing[list(SETTING_COLUMNS)].drop_duplicates()
    if len(stale) != 1 or tuple(stale.iloc[0]) != settings:
        raise ValueError(
            f"the existing gate table was registered with {stale.to_dict('records')}, "
            f"the configuration asks for {dict(zip(SETTING_COLUMNS, settings))}"
        )
    n_keyframes = max(len(scans), int(existing[["q", "t"]].to_numpy().max()) + 1)
    key = pairs[:, 0] * n_keyframes + pairs[:, 1]
    known_key = existing["q"].to_numpy() * n_keyframes + existing["t"].to_numpy()
    known = np.isin(key, known_key)
    known_yaw = existing.set_index(known_key)["init_yaw"].reindex(key[known]).to_numpy()
    if not _same_yaw(init_yaw[known], known_yaw).all():
        raise ValueError("a pair already in the gate table is requested with a different initial yaw")
    new = gate_pairs(
        scans, pairs[~known], init_yaw[~known], config, num_threads=num_threads, progress=progress
    )
    merged = pd.concat([existing, new], ignore_index=True) if len(new) else existing
    return merged.sort_values(["q", "t"], ignore_index=True), len(new)


def validate_gate_table(table: pd.DataFrame, source: str | Path) -> pd.DataFrame:
    """Check columns, pair uniqueness and finiteness; return the table in GATE_COLUMNS order."""
    missing = [c for c in GATE_COLUMNS if c not in table.columns]
    if missing:
        raise GateTableError(f"{source}: missing columns {missing} (expected {list(GATE_COLUMNS)})")
    table = table[list(GATE_COLUMNS)].reset_index(drop=True)
    if table.duplicated(["q", "t"]).any():
        raise GateTableError(f"{source}: a pair (q, t) appears more than once")
    numeric = table[["fitness", "inlier_rmse", *TRANSFORM_COLUMNS, "runtime_ms"]].to_numpy(np.float64)
    if not np.isfinite(numeric).all():
        raise GateTableError(f"{source}: non-finite fitness, RMSE, transform or runtime")
    return table


def write_gate_table(table: pd.DataFrame, path: str | Path) -> None:
    """Validate and write a gate table to parquet atomically (no partial file on failure)."""
    path = Path(path)
    table = validate_gate_table(table, path)
    with atomic_write(path) as handle:
        table.to_parquet(handle, index=False)


def read_gate_table(path: str | Path) -> pd.DataFrame:
    """Read and validate ``gate/{descriptor}/{seq}.parquet``."""
    path = Path(path)
    if not path.is_file():
        raise GateTableError(f"{path}: gate table not found")
    try:
        table = pd.read_parquet(path)
    except Exception as exc:  # pyarrow raises several types for unreadable files
        raise GateTableError(f"{path}: not a readable parquet file ({exc})") from None
    return validate_gate_table(table, path)


def lookup(table: pd.DataFrame, pairs: np.ndarray) -> pd.DataFrame:
    """The gate rows of the (M, 2) ``pairs`` (q, t), in that order; KeyError if one was never gated."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    indexed = table.set_index(["q", "t"])
    wanted = pd.MultiIndex.from_arrays([pairs[:, 0], pairs[:, 1]], names=["q", "t"])
    absent = ~wanted.isin(indexed.index)
    if absent.any():
        example = tuple(int(k) for k in pairs[absent][0])
        raise KeyError(f"{int(absent.sum())} pairs were never gated, e.g. (q, t) = {example}")
    return indexed.loc[wanted].reset_index()


def gate_transforms(table: pd.DataFrame) -> np.ndarray:
    """(M, 4, 4) registered transforms (database points into the query frame) of a gate table."""
    return table[list(TRANSFORM_COLUMNS)].to_numpy(dtype=np.float64).reshape(-1, 4, 4)


def transform_to_se2(transform: np.ndarray) -> np.ndarray:
    """(..., 4, 4) rigid transforms -> (..., 3) planar poses (x, y, yaw of the rotated x axis)."""
    transform = np.asarray(transform, dtype=np.float64)
    yaw = np.arctan2(transform[..., 1, 0], transform[..., 0, 0])
    return np.stack([transform[..., 0, 3], transform[..., 1, 3], yaw], axis=-1)


def relative_pose_error(measured: np.ndarray, reference: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Translation (m) and rotation (deg) error of (M, 3) planar relative poses against the reference.

    Both are poses of t in the frame of q. The error is the relative motion
    between the two: its translation norm and absolute yaw.
    """
    error = se2_relative(reference, measured)
    return np.hypot(error[..., 0], error[..., 1]), np.rad2deg(np.abs(wrap_angle(error[..., 2])))


def reference_relative_poses(reference_poses: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """(M, 3) reference pose of t in the frame of q for (M, 2) pairs, from (N, 3) planar poses."""
    reference_poses = np.asarray(reference_poses, dtype=np.float64)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    return se2_relative(reference_poses[pairs[:, 0]], reference_poses[pairs[:, 1]])
