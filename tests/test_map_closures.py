"""MapClosures as a loop-closure engine (qcsa.admission.map_closures) and as the policies map_closures and
map_closures_gicp (qcsa.admission.map_closures_factors, qcsa.report.map_closures): local maps along the odometry,
the closure-to-factor conversion on hand-computed cases, the worker in the map-closures venv on a tiny synthetic
sequence with its fixed std::random_device (the same bytes on every run), the factor sets and the table on
hand-made inputs, and the rules' dry-run planning."""

import ast
import ctypes
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import yaml

from qcsa.admission import map_closures as mc
from qcsa.admission import map_closures_factors as mcf
from qcsa.admission.factors import FACTOR_COLUMNS
from qcsa.config import DiagnosticsConfig, GateConfig, MapClosuresConfig
from qcsa.gate.table import GATE_COLUMNS, TRANSFORM_COLUMNS
from qcsa.io.scans import PointCloudWriter, open_scans
from qcsa.io.sequence import keyframe_table
from qcsa.labels import ReferenceLabels
from qcsa.metrics.counts import FactorCounts, MeasurementCheck
from qcsa.metrics.harm import HarmCounts
from qcsa.poses import se2_relative, yaw_to_quaternion
from qcsa.report import map_closures as report
from tests.conftest import ROOT
from tests.metric_records import record

VENV_PYTHON = mc.default_python()
needs_venv = pytest.mark.skipif(
    not VENV_PYTHON.is_file(),
    reason=f"no map-closures venv at {VENV_PYTHON.parent.parent} (make setup / tools/setup.sh builds it; CI does)",
)


def pose_rows(planar: np.ndarray, z: float = 0.8) -> np.ndarray:
    """(N, 7) poses (x, y, z, qw, qx, qy, qz) of (N, 3) planar poses at height z."""
    planar = np.asarray(planar, dtype=np.float64).reshape(-1, 3)
    return np.column_stack([planar[:, :2], np.full(len(planar), z), yaw_to_quaternion(planar[:, 2])])


def matrix(x: float, y: float, yaw: float, z: float = 0.0) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    transform = np.eye(4)
    transform[:2, :2] = [[c, -s], [s, c]]
    transform[:3, 3] = x, y, z
    return transform


def apply(transform: np.ndarray, points: np.ndarray) -> np.ndarray:
    return points @ transform[:3, :3].T + transform[:3, 3]


def write_sequence(folder, reference: np.ndarray, odometry: np.ndarray, scans: list[np.ndarray]):
    """A keyframe table (reference and odometry planar poses) and a point-cloud scan store of ``scans``."""
    writer = PointCloudWriter(folder / "scans")
    for scan in scans:
        writer.append(scan)
    writer.close()
    n = len(scans)
    table = keyframe_table(np.arange(n), np.arange(n, dtype=np.float64), pose_rows(reference), pose_rows(odometry))
    return table, open_scans(folder / "scans")


# --------------------------------------------------------------------------- the conversion, hand-computed


def test_a_hand_computed_closure_becomes_the_pose_of_t_in_the_frame_of_q():
    # Anchor t (the earlier map's) at (2, 1) facing +y, anchor q (the later map's) at (5, 1) facing -x. By hand:
    # t lies 3 m behind q, i.e. at +3 m along q's x axis (q faces -x), and t's heading is q's minus 90 deg.
    expected = np.array([3.0, 0.0, -np.pi / 2])
    # MapClosures' pose maps reference-map (t-frame) points into the query map's (q-frame): a landmark at world
    # (2, 3) is 2 m straight ahead of t, (2, 0) in t's frame, and at (3, -2) in q's.
    pose = np.array([[0.0, 1.0, 0.0, 3.0], [-1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
    np.testing.assert_allclose(apply(pose, np.array([[2.0, 0.0, 0.0]])), [[3.0, -2.0, 0.0]], atol=1e-12)
    anchors = np.array([1, 7, 13, 19, 25])
    factors = mc.closure_factors([4], [0], pose[None], anchors)
    assert factors[["q", "t"]].to_numpy().tolist() == [[25, 1]]
    np.testing.assert_allclose(factors[["meas_x", "meas_y", "meas_yaw"]].to_numpy()[0], expected, atol=1e-12)
    # The factor files' convention (qcsa.poses.se2_relative: the pose of t in q's frame) gives the same.
    by_poses = se2_relative(np.array([5.0, 1.0, np.pi]), np.array([2.0, 1.0, np.pi / 2]))
    np.testing.assert_allclose(by_poses, expected, atol=1e-12)


def test_two_local_maps_of_a_known_scene_convert_to_their_known_relative_pose(tmp_path):
    # A scene of five landmarks; keyframes 0-2 (map 0, anchor 1) and 3-5 (map 1, anchor 4) each see all of them.
    # The odometry is the reference moved by one rigid transform (a different world frame), so only relative
    # odometry may enter the maps. Aligning map 0's points onto map 1's (Kabsch on the known correspondences,
    # the alignment MapClosures estimates from its density maps) and converting must give the reference pose of
    # anchor 1 in anchor 4's frame: (3, 0, -90 deg), as in the hand-computed case above.
    # (Off the 0.125 m thinning grid of every anchor frame, so each landmark stays one point.)
    landmarks = np.array([[2.0, 3.0, 0.5], [4.0, 4.5, 1.0], [0.0, 2.0, 0.2], [6.0, -1.0, 1.5], [3.0, -2.0, 0.0]])
    landmarks += [0.013, 0.029, 0.007]
    reference = np.array(
        [[1.0, 1.0, np.pi / 2], [2.0, 1.0, np.pi / 2], [3.0, 1.0, np.pi / 2], [4.0, 1.0, np.pi], [5.0, 1.0, np.pi],
         [6.0, 1.0, np.pi]]
    )  # fmt: skip
    world_to_odometry = matrix(10.0, -4.0, 0.7)
    moved = apply(world_to_odometry, np.column_stack([reference[:, :2], np.zeros(len(reference))]))
    odometry = np.column_stack([moved[:, :2], reference[:, 2] + 0.7])
    sensors = [matrix(x, y, yaw, 0.8) for x, y, yaw in reference]
    scans = [apply(np.linalg.inv(sensor), landmarks) for sensor in sensors]
    table, store = write_sequence(tmp_path, reference, odometry, scans)
    maps = mc.integrate_local_maps(table, store, length_m=2.9, density_map_resolution_m=0.5)
    assert maps.start.tolist() == [0, 3] and maps.stop.tolist() == [3, 6] and maps.anchor.tolist() == [1, 4]
    # Each map holds one point per landmark, in landmark order (the first sighting is kept).
    source, target = maps.map_points(0).astype(np.float64), maps.map_points(1).astype(np.float64)
    np.testing.assert_allclose(source, apply(np.linalg.inv(sensors[1]), landmarks), atol=1e-5)
    np.testing.assert_allclose(target, apply(np.linalg.inv(sensors[4]), landmarks), atol=1e-5)
    # Least-squares rigid alignment in the plane of the reference map onto the query map (rows correspond).
    source_mean, target_mean = source.mean(axis=0), target.mean(axis=0)
    u, _, vt = np.linalg.svd((source - source_mean)[:, :2].T @ (target - target_mean)[:, :2])
    rotation = vt.T @ u.T
    pose = np.eye(4)
    pose[:2, :2] = rotation
    pose[:2, 3] = target_mean[:2] - rotation @ source_mean[:2]
    np.testing.assert_allclose(apply(pose, source)[:, :2], target[:, :2], atol=1e-5)
    factors = mc.closure_factors([1], [0], pose[None], maps.anchor)
    assert factors[["q", "t"]].to_numpy().tolist() == [[4, 1]]
    measurement = factors[["meas_x", "meas_y", "meas_yaw"]].to_numpy()[0]
    np.testing.assert_allclose(measurement, [3.0, 0.0, -np.pi / 2], atol=1e-5)


def test_closures_must_join_a_later_query_map_to_an_earlier_reference_map():
    with pytest.raises(ValueError, match="earlier reference map"):
        mc.closure_factors([0], [4], np.eye(4)[None], np.arange(5))
    empty = mc.closure_factors([], [], np.zeros((0, 4, 4)), np.arange(5))
    assert list(empty.columns) == ["q", "t", "meas_x", "meas_y", "meas_yaw"] and len(empty) == 0


# --------------------------------------------------------------------------- local maps


def test_local_maps_are_cut_by_odometry_travel_and_anchored_at_their_middle_keyframe():
    # Travel 0, 1, 2, 3, 4, 5, 6, 6.5 (the last step half a metre) with 3 m maps: [0, 3), [3, 6), [6, ...).
    positions = np.column_stack([[0, 1, 2, 3, 4, 5, 6, 6.5], np.zeros(8), np.zeros(8)])
    start, stop, anchor = mc.split_local_maps(positions, 3.0)
    assert start.tolist() == [0, 3, 6] and stop.tolist() == [3, 6, 8]
    assert anchor.tolist() == [1, 4, 6]  # travel midpoints 1, 4 and 6.25 (a tie: the earlier keyframe)
    # A step longer than a map leaves no empty map behind.
    start, stop, _ = mc.split_local_maps(np.array([[0.0, 0, 0], [0.5, 0, 0], [20.0, 0, 0]]), 3.0)
    assert start.tolist() == [0, 2] and stop.tolist() == [2, 3]


def test_scan_points_land_where_they_are_in_the_anchor_frame_along_the_odometry(tmp_path):
    # Six keyframes, 1 m apart along the odometry; each sees one point 1 m ahead of the sensor. Keyframe 2 turned
    # left by 90 deg, so its point is at odometry (2, 1); in the frame of anchor 1 at (1, 0) that is (1, 1). The
    # reference trajectory is elsewhere (shifted and rotated, with another turn): only the odometry counts.
    odometry = np.array([[0, 0, 0], [1, 0, 0], [2, 0, np.pi / 2], [3, 0, 0], [4, 0, 0], [5, 0, -np.pi / 2]], float)
    reference = odometry + np.array([7.0, 3.0, 0.4]) * np.arange(1, 7)[:, None]
    ahead = np.array([[1.0, 0.0, 0.0]])
    table, store = write_sequence(tmp_path, reference, odometry, [ahead] * 6)
    maps = mc.integrate_local_maps(table, store, length_m=3.0, density_map_resolution_m=0.5)
    assert maps.anchor.tolist() == [1, 4]
    # Map 0 (anchor 1 at (1, 0)): points at (1, 0), (2, 0) and (2, 1) in the world -> (0, 0), (1, 0), (1, 1).
    np.testing.assert_allclose(maps.map_points(0), [[0, 0, 0], [1, 0, 0], [1, 1, 0]], atol=1e-6)
    # Map 1 (anchor 4 at (4, 0)): (4, 0), (5, 0), (5, -1) in the world -> (0, 0), (1, 0), (1, -1).
    np.testing.assert_allclose(maps.map_points(1), [[0, 0, 0], [1, 0, 0], [1, -1, 0]], atol=1e-6)
    np.testing.assert_allclose(maps.anchor_pose[1][:3, 3], [4.0, 0.0, 0.8])


def test_thinning_keeps_the_first_point_of_each_cube_in_order():
    points = np.array([[0.01, 0.01, 0.0], [0.3, 0.0, 0.0], [0.02, 0.05, 0.06], [-0.01, 0.0, 0.0], [0.31, 0.01, 0]])
    np.testing.assert_array_equal(mc.thin_points(points, 0.125), points[[0, 1, 3]])


# --------------------------------------------------------------------------- the worker in the second venv


def box_scene(seed: int) -> np.ndarray:
    """World points of a floor (0.2 m grid) and 900 random boxes (walls sampled every 5 cm) over 120 x 40 m."""
    rng = np.random.default_rng(seed)
    parts = []
    for _ in range(900):
        centre, size = rng.uniform([-10, -10], [110, 30]), rng.uniform(0.3, 2.0, 2)
        height, yaw = rng.uniform(0.5, 3.0), rng.uniform(0, np.pi)
        corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]]) * size / 2
        heights = np.arange(0.0, height, 0.05)
        for a, b in zip(corners[:-1], corners[1:]):
            along = np.linspace(0, 1, max(2, int(np.linalg.norm(b - a) / 0.05)))[:, None]
            xy = np.repeat(a + (b - a) * along, len(heights), axis=0)
            parts.append(np.column_stack([xy, np.tile(heights, len(along))]))
        c, s = np.cos(yaw), np.sin(yaw)
        parts[-4:] = [np.column_stack([p[:, :2] @ np.array([[c, s], [-s, c]]) + centre, p[:, 2]]) for p in parts[-4:]]
    x, y = np.meshgrid(np.arange(-10, 110, 0.2), np.arange(-10, 30, 0.2))
    parts.append(np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)]))
    return np.concatenate(parts)


PLACES = np.array([[5, 5, 0.3], [30, 10, 1.0], [55, 5, -0.5], [80, 15, 2.0]])


def box_revisit(tmp_path, reference: np.ndarray | None = None):
    """One keyframe per local map (10 m maps, 25-30 m apart), each scan the box scene within 30 m in the sensor
    frame; by default places A, B, C, D, then A again 0.8 m off and turned by 25 deg. Returns (reference, table,
    scans)."""
    if reference is None:
        reference = np.vstack([PLACES, [5.7, 5.4, 0.3 + np.deg2rad(25)]])
    world = box_scene(seed=3)
    scans = []
    for x, y, yaw in reference:
        local = apply(np.linalg.inv(matrix(x, y, yaw, 0.8)), world)
        scans.append(local[np.hypot(local[:, 0], local[:, 1]) < 30.0])
    table, store = write_sequence(tmp_path, reference, reference, scans)
    return reference, table, store


@needs_venv
def test_the_worker_finds_the_revisit_of_a_synthetic_sequence_with_its_relative_pose(tmp_path):
    # Five keyframes, one per local map (10 m maps, 25-30 m apart): places A, B, C, D, then A again 0.8 m off and
    # turned by 25 deg. Each scan is the scene within 30 m, in the sensor frame. MapClosures compares map 4 with
    # map 0 (4 ids earlier); the factor (4, 0) must carry the reference pose of keyframe 0 in keyframe 4's frame.
    reference, table, store = box_revisit(tmp_path)
    config = MapClosuresConfig(local_map_length_m=10.0, density_map_resolution_m=0.5, inlier_threshold=5)
    result = mc.sequence_closures("syn", table, store, config)
    assert result.map_anchor.tolist() == [0, 1, 2, 3, 4] and (result.map_points > 10_000).all()
    assert result.map_closures_version == "2.2.0"
    factors = result.factors()
    assert factors[["q", "t"]].to_numpy().tolist() == [[4, 0]], result.factors(passed_only=False)
    truth = se2_relative(reference[4], reference[0])  # about (-0.79, 0.17, -25 deg): a wrong sign shows
    error = se2_relative(truth, factors[["meas_x", "meas_y", "meas_yaw"]].to_numpy()[0])
    assert np.hypot(error[0], error[1]) < 0.35 and abs(np.rad2deg(error[2])) < 2.0, (factors, truth)
    saved = tmp_path / "closures" / "syn.npz"
    result.save(saved)
    loaded = mc.MapClosuresResult.load(saved)
    pd.testing.assert_frame_equal(loaded.factors(passed_only=False), result.factors(passed_only=False))
    assert loaded.seq == "syn" and loaded.inlier_threshold == 5 and loaded.local_map_length_m == 10.0


# --------------------------------------------------------------------------- determinism: the fixed random_device


def splitmix64_high(n: int) -> list[int]:
    """The first n values of envs/map_closures_random_device.c: the high 32 bits of SplitMix64 of 1, 2, ..."""
    mask, values = (1 << 64) - 1, []
    for counter in range(1, n + 1):
        z = (counter * 0x9E3779B97F4A7C15) & mask
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & mask
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & mask
        values.append((z ^ (z >> 31)) >> 32)
    return values


@needs_venv
def test_the_fixed_random_device_draws_the_same_sequence_in_every_process():
    # In a process of its own (loaded here, the symbol would stay local to the library anyway): std::random_device's
    # _M_getval gives SplitMix64's sequence from the start, and the counter counts the draws.
    shim = mc.shim_path(VENV_PYTHON)
    program = (
        "import ctypes, sys\n"
        f"lib = ctypes.CDLL({str(shim)!r})\n"
        "get = lib._ZNSt13random_device9_M_getvalEv\n"
        "get.restype, get.argtypes = ctypes.c_uint, [ctypes.c_void_p]\n"
        "draws = lib.qcsa_random_device_draws\n"
        "draws.restype = ctypes.c_uint64\n"
        "print(*[get(None) for _ in range(5)], draws())\n"
    )
    outputs = [subprocess.run([sys.executable, "-c", program], capture_output=True, text=True, check=True).stdout
               for _ in range(2)]  # fmt: skip
    assert outputs[0] == outputs[1]
    assert [int(v) for v in outputs[0].split()] == [*splitmix64_high(5), 5]
    assert ctypes.c_uint(splitmix64_high(1)[0]).value == splitmix64_high(1)[0]  # fits MapClosures' unsigned int


def extension_imports_random_device() -> bool | None:
    """Whether MapClosures' extension imports std::random_device::_M_getval dynamically (None: no nm to ask)."""
    extensions = sorted((VENV_PYTHON.parent.parent / "lib").glob("python3*/site-packages/map_closures/pybind/*.so"))
    try:
        symbols = subprocess.run(["nm", "-D", str(extensions[0])], capture_output=True, text=True, check=True).stdout
    except (FileNotFoundError, IndexError):
        return None
    return any(line.split()[:2] == ["U", "_ZNSt13random_device9_M_getvalEv@GLIBCXX_3.4.18"]
               for line in symbols.splitlines())  # fmt: skip


@needs_venv
def test_the_extension_draws_through_the_symbol_the_shim_replaces():
    found = extension_imports_random_device()
    if found is None:
        pytest.skip("no nm (binutils) to list the extension's dynamic symbols")
    assert found


def comparable(result: mc.MapClosuresResult) -> dict[str, bytes]:
    """The bytes of every field of a closures result but the wall-clock timings."""
    return {name: np.asarray(getattr(result, name)).tobytes() for name in mc._MAP_KEYS + mc._CLOSURE_KEYS
            if not name.endswith("_ms")}  # fmt: skip


@needs_venv
def test_two_runs_of_the_worker_on_the_same_maps_give_the_same_bytes(tmp_path, monkeypatch):
    # Two laps of the four places, the second 0.8 m off and turned by 25 deg: six candidates, two of them weak
    # (3-4 inliers, wrong places), the kind whose RANSAC pose changed between runs with the system's
    # std::random_device (module docstring: one candidate in four runs on train02). With the fixed one, twice the
    # same bytes and draws (688 RANSAC trials per compared map pair with matches); and the same again with every
    # OpenCV kernel above its baseline off (the run on a CPU without AVX2/AVX-512).
    _, table, store = box_revisit(tmp_path, np.vstack([PLACES, PLACES + [0.7, 0.4, np.deg2rad(25)]]))
    config = MapClosuresConfig(local_map_length_m=10.0, density_map_resolution_m=0.5, inlier_threshold=3)
    maps = mc.integrate_local_maps(table, store, config.local_map_length_m, config.density_map_resolution_m)
    runs = [mc.run_map_closures(maps, config.density_map_resolution_m) for _ in range(2)]
    baseline = {"OPENCV_CPU_DISABLE": "SSE4_1,SSE4_2,AVX,FP16,AVX2,AVX512_SKX"}
    monkeypatch.setattr(mc, "WORKER_ENVIRONMENT", mc.WORKER_ENVIRONMENT | baseline)
    runs.append(mc.run_map_closures(maps, config.density_map_resolution_m))
    assert len(runs[0]["inliers"]) >= 4 and (runs[0]["inliers"] <= 4).sum() >= 1, runs[0]["inliers"]
    assert int(runs[0]["random_device_draws"]) % 688 == 0 and int(runs[0]["random_device_draws"]) >= 688 * 4
    for run in runs[1:]:
        for key in ("query_map", "reference_map", "pose", "inliers", "map_points", "random_device_draws"):
            assert np.asarray(run[key]).tobytes() == np.asarray(runs[0][key]).tobytes(), key
    # And through the whole per-sequence step (local maps, worker, factors).
    results = [mc.sequence_closures("syn", table, store, config) for _ in range(2)]
    assert comparable(results[0]) == comparable(results[1])


@needs_venv
def test_the_worker_refuses_to_run_without_the_fixed_random_device(tmp_path):
    maps = tmp_path / "maps.npz"
    np.savez(maps, points=np.zeros((0, 3)), offsets=np.array([0]), anchor_pose=np.zeros((0, 4, 4)),
             density_map_resolution=np.float64(0.5))  # fmt: skip
    done = subprocess.run([str(VENV_PYTHON), "-I", str(mc.WORKER), str(maps), str(tmp_path / "out.npz")],
                          capture_output=True, text=True)  # fmt: skip
    assert done.returncode != 0 and "fixed std::random_device is not preloaded" in done.stderr
    assert not (tmp_path / "out.npz").exists()


def test_a_missing_venv_is_named_in_the_error(tmp_path, monkeypatch):
    maps = mc.LocalMaps(*(np.zeros(1, np.int64),) * 3, np.eye(4)[None], np.zeros((1, 3), np.float32),
                        np.array([0, 1]), np.zeros(1))  # fmt: skip
    missing = tmp_path / "venv-map-closures" / "bin" / "python"
    with pytest.raises(mc.MapClosuresEnvironmentError, match="make setup") as error:
        mc.run_map_closures(maps, 0.5, python=missing)
    assert str(missing) in str(error.value) and str(missing.parent.parent) in str(error.value)
    monkeypatch.setenv(mc.PYTHON_VARIABLE, str(missing))
    assert mc.default_python() == missing
    monkeypatch.delenv(mc.PYTHON_VARIABLE)
    assert mc.default_python() == mc.Path(sys.prefix + "-map-closures") / "bin" / "python"
    # An interpreter without the fixed std::random_device beside it: the library is named.
    python = tmp_path / "venv" / "bin" / "python"
    python.parent.mkdir(parents=True)
    python.write_text("")
    with pytest.raises(mc.MapClosuresEnvironmentError, match="make setup") as error:
        mc.run_map_closures(maps, 0.5, python=python)
    assert str(tmp_path / "venv" / "lib" / mc.SHIM_NAME) in str(error.value)
    environment = mc.worker_environment(python)
    assert environment["LD_PRELOAD"] == str(tmp_path / "venv" / "lib" / mc.SHIM_NAME)
    assert environment["OPENCV_FOR_THREADS_NUM"] == "1"


def test_a_worker_failure_reports_its_interpreter_and_error(tmp_path, monkeypatch):
    # The main venv has no map_closures. Run isolated (-I), the worker cannot import this folder's
    # map_closures.py (qcsa.admission.map_closures) in place of the package either. (No shim beside this venv's
    # python: an empty stand-in, which the loader ignores.)
    stand_in = tmp_path / mc.SHIM_NAME
    stand_in.write_bytes(b"")
    monkeypatch.setattr(mc, "shim_path", lambda python: stand_in)
    maps = mc.LocalMaps(*(np.zeros(1, np.int64),) * 3, np.eye(4)[None], np.zeros((1, 3), np.float32),
                        np.array([0, 1]), np.zeros(1))  # fmt: skip
    with pytest.raises(mc.MapClosuresEnvironmentError, match="No module named 'map_closures'") as error:
        mc.run_map_closures(maps, 0.5, python=sys.executable)
    assert sys.executable in str(error.value)


def test_the_worker_imports_only_numpy_map_closures_and_the_standard_library():
    tree = ast.parse(mc.WORKER.read_text())
    nodes = list(ast.walk(tree))
    modules = {alias.name.split(".")[0] for node in nodes if isinstance(node, ast.Import) for alias in node.names}
    modules |= {node.module.split(".")[0] for node in nodes if isinstance(node, ast.ImportFrom)}
    assert "numpy" in modules and "map_closures" in modules
    assert modules - {"numpy", "map_closures"} <= set(sys.stdlib_module_names), modules


def test_a_closures_file_with_a_missing_key_is_a_format_error(tmp_path):
    path = tmp_path / "x.npz"
    np.savez(path, map_start=np.zeros(1))
    with pytest.raises(mc.MapClosuresFormatError, match=str(path)):
        mc.MapClosuresResult.load(path)


# --------------------------------------------------------------------------- the policies' factors, by hand

GATE = GateConfig.model_validate(yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["gate"])


@pytest.fixture()
def toy():
    """Ten keyframes, one local map each (map m = keyframe m, its anchor); reference keyframe k at (k, 0) heading 0
    except 6 and 7 back at (0, 0) and (1, 0); labels: clusters of two keyframes, positive cluster pairs (3, 0) and
    (4, 1). Closures (query map, reference map, inliers, measured pose of t in q's frame): (7, 1, 12, (0.1, 0, 0)),
    (9, 1, 7, (-8, 0.5, 0)), (9, 2, 9, (-7, 0, 0)) and (8, 3, 3, ...) below the threshold 5."""
    reference = np.column_stack([np.arange(10.0), np.zeros(10), np.zeros(10)])
    reference[6:8, 0] = [0.0, 1.0]
    table = keyframe_table(np.arange(10), np.arange(10.0), pose_rows(reference), pose_rows(reference))
    labels = ReferenceLabels(cluster_id=np.repeat(np.arange(5), 2), loop_pairs=np.array([[6, 0], [8, 2]]),
                             positive_cluster_pairs=np.array([[3, 0], [4, 1]]), segment_id=np.array([0, 0]),
                             segment_direction=np.array([1], dtype=np.int8))  # fmt: skip
    query, ref, inliers = np.array([7, 9, 9, 8]), np.array([1, 1, 2, 3]), np.array([12, 7, 9, 3])
    pose = np.stack([matrix(0.1, 0.0, 0.0), matrix(-8.0, 0.5, 0.0), matrix(-7.0, 0.0, 0.0), matrix(1.0, 2.0, 0.3)])
    factors = mc.closure_factors(query, ref, pose, np.arange(10))
    result = mc.MapClosuresResult(
        map_start=np.arange(10), map_stop=np.arange(1, 11), map_anchor=np.arange(10), map_points=np.full(10, 100),
        integration_ms=np.full(10, 2.0), closure_ms=np.full(10, 3.0), query_map=query, reference_map=ref, pose=pose,
        inliers=inliers, **{k: factors[k].to_numpy() for k in ("q", "t", "meas_x", "meas_y", "meas_yaw")},
        passed=inliers > 5, seq="s1", local_map_length_m=1.0, density_map_resolution_m=0.2, inlier_threshold=5,
        map_closures_version="2.2.0",
    )  # fmt: skip
    return result, table, labels


def toy_gate_table(pairs, fitness, poses) -> pd.DataFrame:
    """A gate table of ``pairs`` registered from yaw 0 with fitness ``fitness``, RMSE 0.05 m and SE(2) ``poses``."""
    transforms = np.stack([matrix(*pose) for pose in poses]).reshape(-1, 16)
    table = pd.DataFrame({"q": [q for q, _ in pairs], "t": [t for _, t in pairs], "init_yaw": 0.0,
                          "fitness": fitness, "inlier_rmse": 0.05})  # fmt: skip
    for i, name in enumerate(TRANSFORM_COLUMNS):
        table[name] = transforms[:, i]
    table["runtime_ms"] = 1.0
    settings = {"backend": GATE.backend, "voxel_m": GATE.voxel_m, "max_correspondence_m": GATE.max_correspondence_m,
                "max_iterations": GATE.max_iterations}  # fmt: skip
    return table.assign(**settings)[list(GATE_COLUMNS)]


def test_closures_above_the_threshold_become_proposals_ranked_by_inliers_within_their_query_map(toy):
    result, _, _ = toy
    proposals = mcf.closure_proposals(result)
    assert proposals[["q", "t", "rank"]].to_numpy().tolist() == [[7, 1, 1], [9, 1, 2], [9, 2, 1]]
    assert proposals["score"].tolist() == [-12.0, -7.0, -9.0] and (proposals["role"] == "map_closure").all()
    np.testing.assert_allclose(proposals["yaw"], 0.0, atol=1e-12)
    assert (proposals["segment_id"] == -1).all() and (proposals["seq"] == "s1").all()


def test_map_closures_inserts_its_closures_with_its_own_measurement_and_no_gate(toy):
    result, table, labels = toy
    factors = mcf.map_closures_factor_set([result], [table], [labels], exclusion=3)
    rows = factors.of("s1")
    assert list(rows.columns) == list(FACTOR_COLUMNS)
    assert rows[["q", "t"]].to_numpy().tolist() == [[7, 1], [9, 1], [9, 2]]
    np.testing.assert_allclose(rows[["meas_x", "meas_y", "meas_yaw"]], [[0.1, 0, 0], [-8, 0.5, 0], [-7, 0, 0]],
                               atol=1e-12)  # fmt: skip
    # Reference pose of t in q's frame: keyframe 1 at (1, 0) from 7 at (1, 0); from 9 at (9, 0): (-8, 0), 2: (-7, 0).
    np.testing.assert_allclose(rows[["ref_x", "ref_y", "ref_yaw"]], [[0, 0, 0], [-8, 0, 0], [-7, 0, 0]], atol=1e-12)
    np.testing.assert_allclose(rows["error_m"], [0.1, 0.5, 0.0], atol=1e-12)
    assert rows["passed"].all() and rows["fitness"].isna().all() and rows["inlier_rmse"].isna().all()
    assert rows["reference_positive"].tolist() == [True, False, True]  # clusters (3, 0), (4, 0), (4, 1)
    assert factors.counter("s1") == (7, 0)  # keyframes 3..9 are query groups; no registration


def test_map_closures_gicp_inserts_the_gate_passing_closures_with_the_gate_measurement(toy, tmp_path):
    result, table, labels = toy
    gate = toy_gate_table([(7, 1), (9, 1), (9, 2)], [0.9, 0.8, 0.3], [(0.02, 0, 0), (-8.0, 0.02, 0), (-7, 0, 0)])
    factors = mcf.map_closures_factor_set([result], [table], [labels], 3, [gate], GATE)
    rows = factors.of("s1")
    assert rows[["q", "t"]].to_numpy().tolist() == [[7, 1], [9, 1]]  # (9, 2) fails the fitness test
    np.testing.assert_allclose(rows[["meas_x", "meas_y", "meas_yaw"]], [[0.02, 0, 0], [-8, 0.02, 0]], atol=1e-12)
    np.testing.assert_allclose(rows["fitness"], [0.9, 0.8])
    assert factors.counter("s1") == (7, 3)  # one gate evaluation per closure
    path = tmp_path / "factors" / "map_closures_gicp" / "map_closures.parquet"
    factors.save(path)
    assert len(pd.read_parquet(path)) == 2
    with pytest.raises(KeyError, match="never gated"):
        mcf.map_closures_factor_set([result], [table], [labels], 3, [gate.iloc[:2]], GATE)


def test_query_groups_without_a_score_file_are_the_keyframes_past_the_exclusion(toy):
    assert mcf.exclusion_query_groups(10, 3) == 7 and mcf.exclusion_query_groups(2, 25) == 0
    result, table, labels = toy
    with pytest.raises(ValueError, match="closures of 10 keyframes, 9 in the table"):
        mcf.map_closures_factor_set([result], [table.iloc[:9]], [labels], 3)
    assert result.n_keyframes == 10 and result.ms_per_keyframe() == (2.0, 3.0)


# --------------------------------------------------------------------------- the table, on hand-made metrics


def test_the_map_closures_table_aggregates_the_families_beside_the_map_closures_rows(tmp_path):
    def run(policy, family, tp, fp, ate, harmful):
        return record(policy, family, FactorCounts(tp + fp, tp, fp, 40, 500, 10 * (tp + fp)), MeasurementCheck(tp, 0),
                      ate, HarmCounts(tp + fp, harmful, tp))  # fmt: skip

    records = {
        "qcsa": [run("qcsa", "d1", 9, 1, [0.1, 0.3], 0), run("qcsa", "d2", 18, 2, [0.2, 0.6], 1)],
        "top1": [run("top1", "d1", 8, 4, [0.1, 0.2], 0), run("top1", "d2", 12, 6, [0.1, 0.4], 2)],
        "map_closures": [run("map_closures", "map_closures", 2, 3, [0.5, 1.5], 3)],
        "map_closures_gicp": [run("map_closures_gicp", "map_closures", 2, 0, [0.3, 0.9], 0)],
    }
    attributions = {policy: [pd.DataFrame({"seq": ["s0", "s1"], "ate_harmful_removed_m": [0.1, 0.2 + i]})
                             for i, _ in enumerate(runs)] for policy, runs in records.items()}  # fmt: skip
    odometry = record("odometry", None, None, None, [0.5, 2.0])
    rows, footer = report.map_closures_rows(records, attributions, odometry)
    by = rows.set_index("policy")
    assert list(by.index) == ["qcsa", "top1", "map_closures", "map_closures_gicp"]
    assert by["label"].tolist() == ["QCSA", "Top1+G-ICP", "MapClosures", "MapClosures+G-ICP"]
    assert by["families"].tolist() == [2, 2, 1, 1] and by["edges"].tolist() == [30, 30, 5, 2]
    assert by.loc["qcsa", "P"] == pytest.approx(27 / 30) and by.loc["map_closures", "P"] == pytest.approx(2 / 5)
    assert by.loc["qcsa", "FA_1k"] == pytest.approx(1000 * 3 / 1000) and by.loc["map_closures", "FA_1k"] == 6.0
    assert by.loc["qcsa", "ate_mean"] == pytest.approx((0.2 + 0.4) / 2) and by.loc["qcsa", "ate_max"] == 0.6
    assert by.loc["map_closures", "ate_max"] == 1.5 and by.loc["map_closures", "harmful_per_family"] == 3
    assert by.loc["top1", "harmful"] == 2 and by.loc["top1", "harmful_per_family"] == 1
    assert by.loc["qcsa", "ate_max_harmless"] == pytest.approx(1.2)
    assert by.loc["map_closures", "ate_max_harmless"] == 0.2
    assert footer["policy"].tolist() == ["odometry"] and footer["ate_max"].tolist() == [2.0]
    diagnostics = DiagnosticsConfig.model_validate(yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
                                                   ["diagnostics"])  # fmt: skip
    settings = {"local_map_length_m": 15.0, "density_map_resolution_m": 0.2, "inlier_threshold": 5}
    caption = report.map_closures_caption("library_sim", 2, 2, settings, GATE, diagnostics)
    assert "library\\_sim" in caption and "more than 5 RANSAC inliers" in caption
    tex, csv = tmp_path / "map_closures.tex", tmp_path / "map_closures.csv"
    report.write_map_closures_table(rows, footer, tex, csv, caption)
    lines = tex.read_text().splitlines()
    assert "QCSA & 2 & 30 & 0.900 & " in next(line for line in lines if line.startswith("QCSA &"))
    assert "MapClosures & 1 & 5 & 0.400 &" in "\n".join(lines) and "Odometry only & -- & 0 &" in "\n".join(lines)
    assert tex.read_text().count("\\midrule") == 2
    written = pd.read_csv(csv)
    assert list(written.columns) == list(report.MAP_CLOSURES_CSV_COLUMNS) and len(written) == 5
    with pytest.raises(ValueError, match="1 ATE attributions for 2 metrics records"):
        report.map_closures_rows(records, attributions | {"qcsa": attributions["qcsa"][:1]}, odometry)


# --------------------------------------------------------------------------- the rule


def dry_run(workdir, *targets):
    command = [sys.executable, "-m", "snakemake", "-n", "--snakefile", str(ROOT / "Snakefile"), "--directory",
               str(workdir), *targets, "--configfile", str(ROOT / "config" / "test.yaml")]  # fmt: skip
    return subprocess.run(command, capture_output=True, text=True, timeout=600)


def planned(output: str) -> dict[str, int]:
    """Job counts of a dry run's job-stats table."""
    lines = output.split("Job stats:")[1].splitlines()[3:]
    counts = {}
    for line in lines:
        if not line.strip() or line.startswith("total"):
            break
        name, count = line.split()
        counts[name] = int(count)
    return counts


def test_the_map_closures_target_plans_one_job_per_sequence_and_all_runs_its_policies(tmp_path):
    result = dry_run(tmp_path, "map_closures")
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    counts = planned(result.stdout)
    assert counts["map_closures_closures"] == 3 and counts["map_closures"] == 1  # t01, t02 and training tt01
    assert "results/library_test/map_closures/closures/t02.npz" in result.stdout
    everything = dry_run(tmp_path, "all")
    assert everything.returncode == 0, everything.stderr[-3000:]
    counts = planned(everything.stdout)
    # The evaluation sequences only; a gate job per sequence; each rule once per policy (both in the robust study).
    assert counts["map_closures_closures"] == 2 and counts["map_closures_gate"] == 2
    assert counts["map_closures_proposals"] == 1 and counts["map_closures_table"] == 1
    for rule in ("map_closures_factors", "map_closures_pgo", "map_closures_robust_backend",
                 "map_closures_ate_attribution"):  # fmt: skip
        assert counts[rule] == 2, rule
    for path in ("factors/map_closures/map_closures.parquet", "metrics/map_closures_gicp/map_closures.json",
                 "gate/map_closures/t01.parquet", "paper_tables/map_closures.tex"):  # fmt: skip
        assert f"results/library_test/{path}" in everything.stdout, path
