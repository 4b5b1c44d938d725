"""The G-ICP gate on synthetic structured scenes: Open3D's numbers, backend agreement, the table contract."""

from __future__ import annotations

import hashlib
import typing

import numpy as np
import open3d as o3d
import pandas as pd
import pytest
from scipy.spatial import cKDTree

from qcsa.config import GateConfig
from qcsa.gate.cache import cache_key, update_gate_table
from qcsa.gate.registration import BACKENDS, alignment_quality, gate_pairs, prepare_scan, register
from qcsa.gate.table import (
    GATE_COLUMNS,
    GateTableError,
    gate_transforms,
    lookup,
    passes_gate,
    read_gate_table,
    write_gate_table,
)
from qcsa.io.errors import QcsaFormatError
from qcsa.poses import reference_relative_poses, relative_pose_error, se2_relative, transform_to_se2

SHELF_PERIOD_M = 3.0


def gate_config(backend: str, voxel_m: float = 0.25, max_correspondence_m: float = 1.0) -> GateConfig:
    """The paper's thresholds with the given backend and registration settings."""
    return GateConfig(
        backend=backend,
        fitness_min=0.7,
        rmse_max_m=0.15,
        voxel_m=voxel_m,
        max_correspondence_m=max_correspondence_m,
        max_iterations=30,
    )


def box_surface(lo: list[float], hi: list[float], density: float, rng: np.random.Generator) -> np.ndarray:
    """Points drawn uniformly on the six faces of an axis-aligned box, ``density`` per m^2."""
    lo_, hi_ = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    faces = []
    for axis in range(3):
        a, b = [i for i in range(3) if i != axis]
        n = rng.poisson((hi_[a] - lo_[a]) * (hi_[b] - lo_[b]) * density)
        for level in (lo_[axis], hi_[axis]):
            face = np.empty((n, 3))
            face[:, axis] = level
            face[:, a] = rng.uniform(lo_[a], hi_[a], n)
            face[:, b] = rng.uniform(lo_[b], hi_[b], n)
            faces.append(face)
    return np.concatenate(faces)


def library_scene(seed: int = 0, density: float = 100.0) -> np.ndarray:
    """World points of a 40 x 12 x 3 m hall with a shelf pair every 3 m along x (jittered) and a few boxes."""
    rng = np.random.default_rng(seed)
    parts = [box_surface([-2, -6, 0], [38, 6, 3], density / 4, rng)]
    for x0 in np.arange(0.0, 36.0, SHELF_PERIOD_M):
        for y_lo, y_hi in ((-4.0, -1.0), (1.0, 4.0)):
            x = x0 + rng.uniform(-0.2, 0.2)
            parts.append(box_surface([x, y_lo, 0], [x + 1.8, y_hi, rng.uniform(1.8, 2.2)], density, rng))
    for _ in range(6):
        cx, cy = rng.uniform([0, -5.5], [36, 5.5])
        top = rng.uniform(0.5, 1.5)
        parts.append(box_surface([cx - 0.3, cy - 0.3, 0], [cx + 0.3, cy + 0.3, top], density, rng))
    return np.concatenate(parts)


def scan_at(world: np.ndarray, pose: np.ndarray, seed: int, radius_m: float = 8.0) -> np.ndarray:
    """float32 (n, 3) sensor-frame scan at pose (x, y, yaw): half the world points in range, 1 cm noise."""
    rng = np.random.default_rng(seed)
    x, y, yaw = pose
    near = np.hypot(world[:, 0] - x, world[:, 1] - y) < radius_m
    points = world[near & (rng.random(len(world)) < 0.5)] - [x, y, 0.8]
    c, s = np.cos(yaw), np.sin(yaw)
    local = points @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return (local + rng.normal(0.0, 0.01, local.shape)).astype(np.float32)


class ListScans:
    """A ScanStore stand-in over in-memory scans that counts how often each scan is loaded."""

    def __init__(self, scans: list[np.ndarray]):
        self.scans = scans
        self.folder = "memory"
        self.loads = np.zeros(len(scans), dtype=int)

    def __len__(self) -> int:
        return len(self.scans)

    def load(self, k: int) -> np.ndarray:
        self.loads[k] += 1
        return self.scans[k]


@pytest.fixture(scope="module")
def world() -> np.ndarray:
    return library_scene()


@pytest.fixture(scope="module")
def pair_sample(world):
    """32 (kind, query scan, database scan, init yaw, reference relative pose) cases.

    true: 0-0.3 m and up to 10 deg apart, yaw guess within a few degrees;
    alias: one shelf period (3 m) along the rows; far: 7-10 m along the rows;
    flip: a true pair whose yaw guess is off by 180 deg.
    """
    rng = np.random.default_rng(5)
    cases = []
    for i in range(32):
        kind = ("true", "alias", "far", "flip")[i % 4]
        query = np.array([rng.uniform(6, 28), rng.uniform(-0.3, 0.3), rng.uniform(-np.pi, np.pi)])
        step = {"true": 0.0, "flip": 0.0, "alias": SHELF_PERIOD_M, "far": rng.uniform(7, 10)}[kind]
        jitter = 0.3 if step == 0.0 else 0.2
        database = query + [
            step * rng.choice([-1, 1]) + rng.uniform(-jitter, jitter),
            rng.uniform(-jitter, jitter),
            np.deg2rad(rng.uniform(-10, 10)),
        ]
        relative = se2_relative(query, database)
        yaw = relative[2] + np.deg2rad(rng.normal(0, 3)) + (np.pi if kind == "flip" else 0.0)
        cases.append((kind, scan_at(world, query, 2 * i), scan_at(world, database, 2 * i + 1), yaw, relative))
    return cases


def _o3d_cloud(points: np.ndarray) -> o3d.geometry.PointCloud:
    return o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))


@pytest.mark.parametrize("backend", ["open3d", "small_gicp"])
def test_fitness_and_rmse_equal_open3d_evaluate_registration(pair_sample, backend):
    config = gate_config(backend)
    for _, query_scan, database_scan, yaw, _ in pair_sample[:8]:
        query, database = prepare_scan(query_scan, config), prepare_scan(database_scan, config)
        result = register(query, database, yaw, config)
        reference = o3d.pipelines.registration.evaluate_registration(
            _o3d_cloud(database.points),
            _o3d_cloud(query.points),
            config.max_correspondence_m,
            result.transform,
        )
        assert result.fitness == pytest.approx(reference.fitness, abs=1e-12)
        assert result.inlier_rmse == pytest.approx(reference.inlier_rmse, abs=1e-12)


def test_open3d_backend_reports_open3d_own_registration_numbers(pair_sample):
    config = gate_config("open3d")
    _, query_scan, database_scan, yaw, _ = pair_sample[0]
    query, database = prepare_scan(query_scan, config), prepare_scan(database_scan, config)
    result = register(query, database, yaw, config)
    # Open3D estimating the normals itself from the raw voxelised clouds gives the same registration.
    own = o3d.pipelines.registration.registration_generalized_icp(
        _o3d_cloud(database_scan.astype(np.float64)).voxel_down_sample(config.voxel_m),
        _o3d_cloud(query_scan.astype(np.float64)).voxel_down_sample(config.voxel_m),
        config.max_correspondence_m,
        _yaw_matrix(yaw),
        o3d.pipelines.registration.TransformationEstimationForGeneralizedICP(),
        o3d.pipelines.registration.ICPConvergenceCriteria(max_iteration=config.max_iterations),
    )
    np.testing.assert_allclose(result.transform, own.transformation, atol=1e-9)
    assert result.fitness == pytest.approx(own.fitness, abs=1e-9)
    assert result.inlier_rmse == pytest.approx(own.inlier_rmse, abs=1e-9)


def _yaw_matrix(yaw: float) -> np.ndarray:
    matrix = np.eye(4)
    matrix[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    return matrix


def test_backends_agree_on_accept_reject(pair_sample):
    decisions, errors = {}, {}
    for backend in ("small_gicp", "open3d"):
        config = gate_config(backend)
        passed, error = [], []
        for _, query_scan, database_scan, yaw, relative in pair_sample:
            query, database = prepare_scan(query_scan, config), prepare_scan(database_scan, config)
            result = register(query, database, yaw, config)
            passed.append(bool(passes_gate(result.fitness, result.inlier_rmse, config)))
            error.append(relative_pose_error(transform_to_se2(result.transform), relative))
        decisions[backend], errors[backend] = np.array(passed), np.array(error)
    agreement = np.mean(decisions["small_gicp"] == decisions["open3d"])
    assert agreement >= 0.98
    kinds = np.array([case[0] for case in pair_sample])
    for backend in decisions:
        # At voxel 0.25 m / 1.0 m the RMSE term separates true pairs from shifted look-alikes here.
        assert decisions[backend][kinds == "true"].all()
        assert not decisions[backend][(kinds == "alias") | (kinds == "far")].any()
        assert (errors[backend][kinds == "true", 0] < 0.03).all()
        # A 180 deg yaw guess registers to the flipped pose; if it passes, its error says so.
        flipped = decisions[backend] & (kinds == "flip")
        assert (errors[backend][flipped, 1] > 170.0).all()


@pytest.mark.parametrize("backend", ["open3d", "small_gicp"])
def test_transform_is_pose_of_database_in_query_frame(world, backend):
    config = gate_config(backend)
    query_pose, database_pose = np.array([12.0, 0.1, 0.4]), np.array([12.35, -0.15, 0.55])
    relative = se2_relative(query_pose, database_pose)
    result = register(
        prepare_scan(scan_at(world, query_pose, 1), config),
        prepare_scan(scan_at(world, database_pose, 2), config),
        relative[2] + np.deg2rad(4.0),
        config,
    )
    translation_m, rotation_deg = relative_pose_error(transform_to_se2(result.transform), relative)
    assert translation_m < 0.02 and rotation_deg < 0.3
    assert abs(result.transform[2, 3]) < 0.02  # same sensor height


def test_alignment_quality_hand_computed():
    target = np.zeros((1, 3))
    source = np.array([[0.3, 0.0, 0.0], [0.0, 0.4, 0.0], [0.0, 0.0, 2.0], [1.0, 0.0, 0.0]])
    fitness, rmse = alignment_quality(source, cKDTree(target), np.eye(4), 1.0)
    assert fitness == pytest.approx(0.5)  # 1.0 m is not inside the strict radius
    assert rmse == pytest.approx(np.sqrt((0.09 + 0.16) / 2))
    shift = np.eye(4)
    shift[0, 3] = 5.0
    assert alignment_quality(source, cKDTree(target), shift, 1.0) == (0.0, 0.0)


def test_passes_gate_is_inclusive_at_the_thresholds():
    config = gate_config("small_gicp")
    fitness = np.array([0.7, 0.69, 0.9, 0.9])
    rmse = np.array([0.15, 0.1, 0.1501, 0.0])
    np.testing.assert_array_equal(passes_gate(fitness, rmse, config), [True, False, False, True])


@pytest.mark.parametrize("backend", ["open3d", "small_gicp"])
def test_bad_scans_fail_clearly(backend):
    config = gate_config(backend)
    with pytest.raises(ValueError, match="empty"):
        prepare_scan(np.zeros((0, 3), dtype=np.float32), config)
    with pytest.raises(ValueError, match=r"\(n, 3\)"):
        prepare_scan(np.zeros((10, 4), dtype=np.float32), config)
    with pytest.raises(ValueError, match="non-finite"):
        prepare_scan(np.full((30, 3), np.nan, dtype=np.float32), config)
    with pytest.raises(ValueError, match="after voxelisation"):
        prepare_scan(np.random.default_rng(0).uniform(0, 0.1, (200, 3)), config)


def test_gate_table_batch_and_merge(world, tmp_path):
    config = gate_config("small_gicp")
    poses = np.array([[8.0 + 0.2 * k, 0.05 * k, 0.1 * k] for k in range(5)])
    scans = ListScans([scan_at(world, pose, k) for k, pose in enumerate(poses)])
    yaws = reference_relative_poses(poses, [[1, 0], [3, 0], [4, 2], [3, 1]])[:, 2]
    pairs = np.array([[3, 0], [1, 0], [4, 2], [1, 0]])
    table = gate_pairs(scans, pairs, yaws[[1, 0, 2, 0]], config, progress=False)
    assert list(table.columns) == list(GATE_COLUMNS)
    assert table[["q", "t"]].to_numpy().tolist() == [[1, 0], [3, 0], [4, 2]]
    assert scans.loads.tolist() == [1, 1, 1, 1, 1]  # each scan preprocessed once
    assert passes_gate(table["fitness"], table["inlier_rmse"], config).all()
    assert (table["backend"] == "small_gicp").all() and (table["runtime_ms"] > 0).all()
    measured = transform_to_se2(gate_transforms(table))
    translation_m, _ = relative_pose_error(measured, reference_relative_poses(poses, table[["q", "t"]]))
    assert (translation_m < 0.03).all()

    path = tmp_path / "gate" / "sc" / "lib01.parquet"
    write_gate_table(table, path)
    stored = read_gate_table(path)
    pd.testing.assert_frame_equal(stored, table)

    scans.loads[:] = 0
    request = np.array([[1, 0], [3, 1], [3, 0]])
    merged, n_new = update_gate_table(stored, scans, request, yaws[[0, 3, 1]], config, progress=False)
    assert n_new == 1 and scans.loads.tolist() == [0, 1, 0, 1, 0]
    assert merged[["q", "t"]].to_numpy().tolist() == [[1, 0], [3, 0], [3, 1], [4, 2]]
    pd.testing.assert_frame_equal(merged.drop(index=2).reset_index(drop=True), table)
    request = np.array([[3, 1], [4, 2]])
    again, n_again = update_gate_table(merged, scans, request, yaws[[3, 2]], config, progress=False)
    assert n_again == 0
    pd.testing.assert_frame_equal(again, merged)

    rows = lookup(merged, np.array([[4, 2], [1, 0]]))
    assert rows[["q", "t"]].to_numpy().tolist() == [[4, 2], [1, 0]]
    with pytest.raises(KeyError, match="never gated"):
        lookup(merged, np.array([[2, 0]]))
    with pytest.raises(ValueError, match="different initial yaw"):
        update_gate_table(merged, scans, np.array([[1, 0]]), [yaws[0] + 0.1], config, progress=False)
    with pytest.raises(ValueError, match="registered with"):
        finer = gate_config("small_gicp", voxel_m=0.1)
        update_gate_table(merged, scans, np.array([[1, 0]]), [yaws[0]], finer, progress=False)
    with pytest.raises(ValueError, match="different initial yaws"):
        gate_pairs(scans, np.array([[1, 0], [1, 0]]), [0.0, 0.1], config, progress=False)
    with pytest.raises(ValueError, match="two different keyframes"):
        gate_pairs(scans, np.array([[1, 1]]), [0.0], config, progress=False)
    with pytest.raises(ValueError, match=r"\[0, 5\)"):
        gate_pairs(scans, np.array([[7, 1]]), [0.0], config, progress=False)
    with pytest.raises(ValueError, match="scan 1: the scan is empty"):
        empty = ListScans([np.zeros((0, 3), np.float32)] * 2)
        gate_pairs(empty, np.array([[1, 0]]), [0.0], config, progress=False)
    with pytest.raises(GateTableError, match="more than once"):
        write_gate_table(pd.concat([table, table.iloc[:1]]), path)


def test_empty_request_gives_an_empty_table(world):
    no_pairs = np.zeros((0, 2), dtype=np.int64)
    table, n_new = update_gate_table(None, ListScans([]), no_pairs, [], gate_config("open3d"), progress=False)
    assert n_new == 0 and len(table) == 0 and list(table.columns) == list(GATE_COLUMNS)


def test_cache_key_hashes_the_registration_settings_and_scans():
    # The key names cache files already on disk: its input string must not change.
    config = gate_config("small_gicp")
    expected = hashlib.sha256(b"small_gicp|0.25|1.0|30|scan-digest").hexdigest()[:16]
    assert cache_key("scan-digest", config) == expected
    assert cache_key("scan-digest", config.model_copy(update={"fitness_min": 0.5})) == expected  # thresholds: no
    assert cache_key("scan-digest", gate_config("open3d")) != expected


def test_every_configurable_backend_is_implemented():
    assert set(BACKENDS) == set(typing.get_args(GateConfig.model_fields["backend"].annotation))
    assert {name: backend.neighbours for name, backend in BACKENDS.items()} == {"small_gicp": 10, "open3d": 20}


def test_gate_table_errors_are_format_errors(tmp_path):
    with pytest.raises(QcsaFormatError, match="absent.parquet: gate table not found"):
        read_gate_table(tmp_path / "absent.parquet")
