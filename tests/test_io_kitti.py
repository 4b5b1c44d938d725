"""KITTI odometry reader: a hand-made calibration and a known scene written in the KITTI layout."""

import copy

import numpy as np
import pytest
import yaml
from scipy.spatial import cKDTree

from qcsa.config import KeyframeConfig, validate_config
from qcsa.io.errors import SequenceFormatError
from qcsa.io.keyframes import minimum_keyframes
from qcsa.io.kitti import KittiReader
from qcsa.io.registry import open_reader
from qcsa.io.sequence import load_sequence
from qcsa.io.sources import import_real_sequence, parse_source, stream_settings
from qcsa.io.trajectory import Trajectory, euler_pose_matrix, matrices_to_poses, poses_to_matrices, read_kitti_poses
from tests.conftest import ROOT

# Velodyne (x forward, y left, z up) -> camera 0 (x right, y down, z forward), with a lever arm.
TR = np.array(
    [
        [0.0, -1.0, 0.0, -0.01],
        [0.0, 0.0, -1.0, -0.08],
        [1.0, 0.0, 0.0, -0.27],
        [0.0, 0.0, 0.0, 1.0],
    ]
)


def circle_poses(n: int, radius: float = 5.0, roll_deg: float = 2.0) -> np.ndarray:
    """(n, 4, 4) LiDAR poses on a circle, heading along it, with a small roll (3-D conventions matter)."""
    angles = np.linspace(0.0, 1.5 * np.pi, n)
    return np.stack(
        [
            euler_pose_matrix(radius * np.sin(a), radius * (1 - np.cos(a)), 0.1 * a, roll_deg, 0.0, np.rad2deg(a))
            for a in angles
        ]
    )


def scene_points(count: int, seed: int = 0) -> np.ndarray:
    """(count, 3) world points of a known scene: walls of a 30 m box around the route."""
    rng = np.random.default_rng(seed)
    u = rng.uniform(-15.0, 15.0, count)
    z = rng.uniform(-1.0, 3.0, count)
    side = rng.integers(0, 4, count)
    x = np.where(side == 0, 15.0, np.where(side == 1, -15.0, u))
    y = np.where(side == 2, 15.0, np.where(side == 3, -15.0, u))
    return np.column_stack([x, y, z])


def sensor_scans(lidar_poses: np.ndarray, world: np.ndarray, seed: int = 1) -> list[np.ndarray]:
    """Each scan: a random subset of the scene in that LiDAR's frame, float32 (n, 4) with reflectance."""
    rng = np.random.default_rng(seed)
    scans = []
    for pose in lidar_poses:
        chosen = world[rng.random(len(world)) < 0.6]
        local = (chosen - pose[:3, 3]) @ pose[:3, :3]
        scans.append(np.column_stack([local, rng.random(len(local))]).astype(np.float32))
    return scans


def write_kitti_sequence(root, seq, lidar_poses, scans, times, tr=TR):
    """Write sequence ``seq`` in the KITTI odometry layout: velodyne bins, times, calib, camera-0 poses."""
    folder = root / "sequences" / seq
    (folder / "velodyne").mkdir(parents=True)
    for i, scan in enumerate(scans):
        np.asarray(scan, dtype="<f4").tofile(folder / "velodyne" / f"{i:06d}.bin")
    np.savetxt(folder / "times.txt", times, fmt="%.6e")
    projection = " ".join(["7.0e+02"] + ["0.0"] * 11)
    values = " ".join(f"{v:.12e}" for v in tr[:3].ravel())
    (folder / "calib.txt").write_text("".join(f"P{i}: {projection}\n" for i in range(4)) + f"Tr: {values}\n")
    camera = tr @ lidar_poses @ np.linalg.inv(tr)
    (root / "poses").mkdir(exist_ok=True)
    np.savetxt(root / "poses" / f"{seq}.txt", camera[:, :3, :].reshape(-1, 12), fmt="%.12e")


@pytest.fixture()
def kitti(tmp_path):
    poses = circle_poses(12)
    world = scene_points(3000)
    scans = sensor_scans(poses, world)
    write_kitti_sequence(tmp_path, "00", poses, scans, np.arange(12) * 0.1)
    return tmp_path, poses, world, scans


def _exact_odometry(poses, stamps):
    """The reference expressed relative to its first pose, as an odometry file would hold it."""
    relative = np.linalg.inv(poses[0]) @ poses
    return Trajectory(ROOT / "odometry.tum", stamps, matrices_to_poses(relative))


def test_hand_made_calibration_moves_the_camera_along_its_z_axis(tmp_path):
    # One metre forward for the LiDAR (its x axis) is one metre forward for the camera (its z axis).
    step = np.stack([np.eye(4), np.eye(4)])
    step[1, 0, 3] = 1.0
    write_kitti_sequence(tmp_path, "07", step, [np.ones((1, 4))] * 2, [0.0, 0.1])
    camera = read_kitti_poses(tmp_path / "poses" / "07.txt")
    np.testing.assert_allclose(camera[1, :3, 3], [0.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(camera[1, :3, :3], np.eye(3), atol=1e-12)


def test_reference_poses_are_brought_into_the_lidar_frame(kitti):
    root, poses, _, _ = kitti
    stamps = np.arange(12) * 0.1
    reader = KittiReader(root, "00", _exact_odometry(poses, stamps), 0.01, 0.0)
    frame_ids, read_stamps, ref, odo = reader.poses()
    np.testing.assert_array_equal(frame_ids, np.arange(12))
    np.testing.assert_allclose(read_stamps, stamps)
    np.testing.assert_allclose(poses_to_matrices(ref), poses, atol=1e-9)
    # Odometry relative to its first scan is re-anchored on the reference's first pose.
    np.testing.assert_allclose(poses_to_matrices(odo), poses, atol=1e-9)
    assert reader.dropped == 0


def test_scans_map_the_known_scene_with_the_reference(kitti):
    root, poses, world, scans = kitti
    reader = KittiReader(root, "00", _exact_odometry(poses, np.arange(12) * 0.1), 0.01, 0.0)
    frames = list(reader.frames(np.array([0, 5, 11])))
    assert [f.frame_id for f in frames] == [0, 5, 11]
    for frame, index in zip(frames, [0, 5, 11]):
        assert frame.points.shape == (len(scans[index]), 3) and frame.points.dtype == np.float32
        pose = poses_to_matrices(frame.ref_pose[None])[0]
        in_world = frame.points.astype(np.float64) @ pose[:3, :3].T + pose[:3, 3]
        distance, _ = cKDTree(world).query(in_world)
        assert distance.max() < 1e-4


def test_import_writes_the_standard_format(kitti, tmp_path_factory):
    root, poses, _, scans = kitti
    reader = KittiReader(root, "00", _exact_odometry(poses, np.arange(12) * 0.1), 0.01, 0.0)
    out = tmp_path_factory.mktemp("seq")
    summary = import_real_sequence(reader, out, KeyframeConfig(min_translation_m=5.0, min_rotation_deg=90.0), 4)
    sequence = load_sequence(out)
    assert summary == {"scans": 12, "dropped": 0, "keyframes": 4}
    # Steps of 24.5 degrees on a 5 m circle: chords of 2.12, 4.15 and 5.99 m for 1, 2 and 3 steps (73.6 deg).
    np.testing.assert_array_equal(sequence.keyframes["frame_id"], [0, 3, 6, 9])
    assert len(sequence.scans.load(2)) == len(scans[6])
    np.testing.assert_allclose(sequence.keyframes[["ref_x", "ref_y"]].to_numpy(), poses[[0, 3, 6, 9], :2, 3], atol=1e-9)


def test_too_short_for_the_segment_horizon(kitti, tmp_path_factory):
    root, poses, _, _ = kitti
    reader = KittiReader(root, "00", _exact_odometry(poses, np.arange(12) * 0.1), 0.01, 0.0)
    need = minimum_keyframes(25, 11)
    assert need == 36
    with pytest.raises(SequenceFormatError, match=r"sequences/00: 4 keyframes, too short for the segment horizon"):
        keyframes = KeyframeConfig(min_translation_m=5.0, min_rotation_deg=90.0)
        import_real_sequence(reader, tmp_path_factory.mktemp("seq"), keyframes, need)


def test_bin_size_must_be_a_multiple_of_the_record(kitti):
    root, poses, _, _ = kitti
    path = root / "sequences" / "00" / "velodyne" / "000003.bin"
    path.write_bytes(path.read_bytes()[:-4])
    reader = KittiReader(root, "00", _exact_odometry(poses, np.arange(12) * 0.1), 0.01, 0.0)
    message = r"000003\.bin: \d+ bytes is not a multiple of the 16-byte point record"
    with pytest.raises(SequenceFormatError, match=message):
        list(reader.frames(np.arange(12)))


@pytest.mark.parametrize(
    ("corrupt", "message"),
    [
        (lambda root: (root / "poses" / "00.txt").unlink(), r"poses/00\.txt: file not found"),
        (
            lambda root: (root / "poses" / "00.txt").write_text("1 2 3\n"),
            r"poses/00\.txt: line 1 has 3 values, expected 12",
        ),
        (lambda root: (root / "poses" / "00.txt").write_bytes(b"\xff\xfe\x00"), r"poses/00\.txt: unreadable"),
        (lambda root: (root / "sequences/00/calib.txt").write_text("P0: 1 2\n"), r"calib\.txt: no 'Tr:' line"),
        (lambda root: (root / "sequences/00/times.txt").write_text("0.0\n0.1\n"), r"times\.txt: 2 stamps for 12 scans"),
        (
            lambda root: (root / "sequences/00/times.txt").write_text(
                "".join(f"{t}\n" for t in [0, 1, 2, 2.5, 2.4, 3, 4, 5, 6, 7, 8, 9])
            ),
            r"times\.txt: timestamps not strictly increasing at line 5",
        ),
        (
            lambda root: (root / "poses" / "00.txt").write_text("1 0 0 0 0 1 0 0 0 0 1 0\n"),
            r"poses/00\.txt: 1 poses for 12 scans",
        ),
        (
            lambda root: (root / "poses" / "00.txt").write_text(
                "1 0 0 0 0 1 0 0 0 0 1 0\n" + " ".join(["0"] * 12) + "\n"
            ),
            r"poses/00\.txt: the pose at line 2 has no rotation matrix",
        ),
    ],
)
def test_bad_files_are_named(kitti, corrupt, message):
    root, poses, _, _ = kitti
    corrupt(root)
    reader = KittiReader(root, "00", _exact_odometry(poses, np.arange(12) * 0.1), 0.01, 0.0)
    with pytest.raises(SequenceFormatError, match=message):
        reader.poses()


def test_missing_scan_folder(tmp_path):
    with pytest.raises(SequenceFormatError, match=r"sequences/00/velodyne: scan folder not found"):
        KittiReader(tmp_path, "00", None, 0.01, 0.0)


def template_config(name: str, default_config: dict, root) -> dict:
    """config/config.yaml overlaid with config/<name> (Snakemake's merge), its source root set to ``root``."""
    merged = copy.deepcopy(default_config)
    _deep_merge(merged, yaml.safe_load((ROOT / "config" / name).read_text()))
    merged["source"]["root"] = str(root)
    return merged


def _deep_merge(base: dict, overlay: dict) -> None:
    for key, value in overlay.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            _deep_merge(base[key], value)
        else:
            base[key] = value


def test_template_validates_and_opens_a_reader(kitti, default_config):
    root, poses, _, _ = kitti
    config = validate_config(template_config("kitti.yaml", default_config, root))
    assert config.source.kind == "kitti" and config.keyframes.min_translation_m == 1.0
    reader = open_reader(parse_source(config.model_dump()["source"]), "00", _exact_odometry(poses, np.arange(12) * 0.1))
    assert isinstance(reader, KittiReader) and len(reader.poses()[0]) == 12


def test_kiss_icp_depends_only_on_the_stream_settings(default_config, tmp_path):
    source = validate_config(template_config("kitti.yaml", default_config, tmp_path)).model_dump()["source"]
    stream = stream_settings(source)
    assert stream == {"kind": "kitti", "root": str(tmp_path), "kiss_icp": source["odometry"]["kiss_icp"]}
    changed = copy.deepcopy(source)
    changed.update(scan_voxel_m=0.2, interpolation_tolerance_s=0.5)
    changed["odometry"]["format"] = "kitti"
    assert stream_settings(changed) == stream
