"""MulRan reader: Ouster scans named by stamp, base poses interpolated at the scan stamps, the base -> LiDAR
extrinsic."""

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from qcsa.config import validate_config
from qcsa.io.errors import SequenceFormatError
from qcsa.io.mulran import MulranReader
from qcsa.io.registry import open_reader
from qcsa.io.sources import parse_source
from qcsa.io.trajectory import Trajectory, euler_pose_matrix, matrices_to_poses, poses_to_matrices
from tests.test_io_kitti import scene_points, template_config

START_NS = 1_566_535_000_000_000_000
EXTRINSIC = euler_pose_matrix(1.7042, -0.021, 1.8047, 0.0001, 0.0003, 179.6654)


def base_pose(t: np.ndarray) -> np.ndarray:
    """(N, 4, 4) base poses at t seconds: a straight line at (3, 1, 0.1) m/s turning 10 deg/s (exactly interpolable)."""
    return np.stack(
        [euler_pose_matrix(3.5e5 + 3 * s, 4.0e6 + s, 0.1 * s, 0.0, 0.0, 10.0 * s) for s in np.atleast_1d(t)]
    )


def write_mulran_sequence(folder, scan_seconds, pose_seconds, world, zeros_per_scan=5, seed=0):
    """Ouster/<t_ns>.bin scans of ``world`` (plus no-return zero rows) and global_pose.csv base poses."""
    rng = np.random.default_rng(seed)
    (folder / "Ouster").mkdir(parents=True)
    counts = []
    for s in scan_seconds:
        lidar = base_pose(s)[0] @ EXTRINSIC
        chosen = world[rng.random(len(world)) < 0.5]
        local = (chosen - lidar[:3, 3]) @ lidar[:3, :3]
        records = np.vstack([np.column_stack([local, rng.random(len(local))]), np.zeros((zeros_per_scan, 4))])
        records.astype("<f4").tofile(folder / "Ouster" / f"{START_NS + round(s * 1e9)}.bin")
        counts.append(len(local))
    poses = base_pose(pose_seconds)[:, :3, :].reshape(-1, 12)
    lines = [
        f"{START_NS + round(s * 1e9)}," + ",".join(f"{v:.10f}" for v in row) for s, row in zip(pose_seconds, poses)
    ]
    (folder / "global_pose.csv").write_text("\n".join(lines) + "\n")
    return counts


@pytest.fixture()
def mulran(tmp_path):
    world = scene_points(2000, seed=3) + [3.5e5, 4.0e6, 0.0]
    scan_seconds = 0.013 + 0.1 * np.arange(10)  # between the 20 Hz pose samples
    counts = write_mulran_sequence(tmp_path / "KAIST01", scan_seconds, 0.05 * np.arange(1, 21), world)
    return tmp_path, scan_seconds, world, counts


def _odometry(scan_seconds):
    lidar = base_pose(scan_seconds) @ EXTRINSIC
    relative = matrices_to_poses(np.linalg.inv(lidar[0]) @ lidar)
    return Trajectory(Path("odometry.tum"), START_NS / 1e9 + scan_seconds, relative)


def test_reference_is_the_lidar_at_the_scan_stamps(mulran):
    root, scan_seconds, _, _ = mulran
    reader = MulranReader(root / "KAIST01", EXTRINSIC, _odometry(scan_seconds), 0.03, 0.0)
    frame_ids, stamps, ref, odo = reader.poses()
    # The first scan (0.013 s) precedes the first pose (0.05 s): dropped and counted.
    np.testing.assert_array_equal(frame_ids, np.arange(1, 10))
    assert reader.dropped == 1
    np.testing.assert_allclose(stamps - START_NS / 1e9, scan_seconds[1:], atol=1e-6)
    expected = base_pose(scan_seconds[1:]) @ EXTRINSIC
    np.testing.assert_allclose(poses_to_matrices(ref), expected, atol=1e-6)
    np.testing.assert_allclose(poses_to_matrices(odo), expected, atol=1e-6)


def test_scans_drop_no_returns_and_map_the_scene(mulran):
    root, scan_seconds, world, counts = mulran
    reader = MulranReader(root / "KAIST01", EXTRINSIC, _odometry(scan_seconds), 0.03, 0.0)
    for frame in reader.frames(np.array([2, 9])):
        assert len(frame.points) == counts[frame.frame_id]
        pose = poses_to_matrices(frame.ref_pose[None])[0]
        distance, _ = cKDTree(world).query(frame.points @ pose[:3, :3].T + pose[:3, 3])
        assert distance.max() < 2e-2  # float32 sensor coordinates; world offsets of 4e6 m stay in float64


def test_extrinsic_from_the_template(mulran, default_config):
    root, scan_seconds, _, _ = mulran
    source = parse_source(validate_config(template_config("mulran.yaml", default_config, root)).model_dump()["source"])
    reader = open_reader(source, "KAIST01", _odometry(scan_seconds))
    assert isinstance(reader, MulranReader)
    # The Ouster faces backwards on the roof: its x axis is the base's -x, 1.8 m up.
    np.testing.assert_allclose(reader.sensor_in_body()[:3, 0], [-0.99998, 0.00584, 0.0], atol=1e-5)
    np.testing.assert_allclose(reader.sensor_in_body()[:3, 3], [1.7042, -0.021, 1.8047])


def test_bin_size_must_be_a_multiple_of_the_record(mulran):
    root, scan_seconds, _, _ = mulran
    path = sorted((root / "KAIST01" / "Ouster").glob("*.bin"))[4]
    path.write_bytes(path.read_bytes() + b"\x00" * 6)
    reader = MulranReader(root / "KAIST01", EXTRINSIC, _odometry(scan_seconds), 0.03, 0.0)
    message = rf"{path.name}: \d+ bytes is not a multiple of the 16-byte point record"
    with pytest.raises(SequenceFormatError, match=message):
        list(reader.frames(np.arange(1, 10)))


def test_pose_gap_beyond_the_tolerance(mulran):
    root, scan_seconds, _, _ = mulran
    csv = root / "KAIST01" / "global_pose.csv"
    lines = csv.read_text().splitlines()
    csv.write_text("\n".join(lines[:6] + lines[14:]) + "\n")  # no poses between 0.30 s and 0.75 s
    reader = MulranReader(root / "KAIST01", EXTRINSIC, _odometry(scan_seconds), 0.03, 0.0)
    message = r"global_pose\.csv: no pose within 0\.03 s of the scan at .* \(frame 4; nearest pose 0\.113 s away\)"
    with pytest.raises(SequenceFormatError, match=message):
        reader.poses()


def _swap_lines(path, a, b):
    lines = path.read_text().splitlines()
    lines[a - 1], lines[b - 1] = lines[b - 1], lines[a - 1]
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize(
    ("corrupt", "message"),
    [
        (lambda seq: (seq / "global_pose.csv").unlink(), r"global_pose\.csv: file not found"),
        (
            lambda seq: _swap_lines(seq / "global_pose.csv", 3, 4),
            r"global_pose\.csv: timestamps not strictly increasing at line 4",
        ),
        (
            lambda seq: (seq / "global_pose.csv").write_text("1.5,1,0,0,0,0,1,0,0,0,0,1,0\n"),
            r"global_pose\.csv: line 1 has no integer nanosecond stamp",
        ),
        (
            lambda seq: (seq / "Ouster" / "scan.bin").write_bytes(b""),
            r"Ouster: scan file scan\.bin is not named by its nanosecond stamp",
        ),
    ],
)
def test_bad_files_are_named(mulran, corrupt, message):
    root, scan_seconds, _, _ = mulran
    corrupt(root / "KAIST01")
    with pytest.raises(SequenceFormatError, match=message):
        MulranReader(root / "KAIST01", EXTRINSIC, _odometry(scan_seconds), 0.03, 0.0).poses()
