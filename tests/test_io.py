import numpy as np
import pandas as pd
import pytest

from qcsa.io.errors import SequenceFormatError
from qcsa.io.keyframes import select_keyframes
from qcsa.io.reader import Frame, SequenceReader, import_sequence
from qcsa.io.scans import PointCloudWriter, RangeImageWriter, beam_directions, open_scans, points_from_range_image
from qcsa.io.sequence import keyframe_table, load_sequence, read_keyframes, write_keyframes
from qcsa.poses import yaw_to_quaternion


def _poses(xy, yaw):
    return np.column_stack([xy, np.full(len(xy), 0.8), yaw_to_quaternion(yaw)])


def _table(n=5):
    xy = np.column_stack([np.arange(n, dtype=float), np.zeros(n)])
    pose = _poses(xy, np.zeros(n))
    return keyframe_table(np.arange(n) * 3, np.arange(n) * 0.5, pose, pose)


def test_keyframe_table_round_trip(tmp_path):
    table = _table()
    write_keyframes(table, tmp_path / "kf.parquet")
    pd.testing.assert_frame_equal(read_keyframes(tmp_path / "kf.parquet"), table)


@pytest.mark.parametrize(
    ("corrupt", "message"),
    [
        (lambda t: t.drop(columns="odo_qz"), r"missing columns \['odo_qz'\]"),
        (lambda t: t.assign(stamp=[0.0, 1.0, 1.0, 2.0, 3.0]), "stamps not strictly increasing at keyframe 2"),
        (lambda t: t.assign(ref_x=[0.0, np.nan, 2.0, 3.0, 4.0]), "non-finite value in keyframe row 1"),
        (lambda t: t.assign(k=[0, 1, 3, 4, 5]), "column k must be"),
        (lambda t: t.assign(ref_qw=2.0), "ref quaternion of keyframe 0 is not unit length"),
        (lambda t: t.iloc[:0], "no keyframes"),
    ],
)
def test_malformed_keyframes_name_the_file(tmp_path, corrupt, message):
    path = tmp_path / "keyframes.parquet"
    corrupt(_table()).to_parquet(path)
    with pytest.raises(SequenceFormatError, match=message) as error:
        read_keyframes(path)
    assert str(path) in str(error.value) and "\n" not in str(error.value)


def test_unreadable_and_missing_files(tmp_path):
    (tmp_path / "keyframes.parquet").write_text("not parquet")
    with pytest.raises(SequenceFormatError, match="not a readable parquet file"):
        read_keyframes(tmp_path / "keyframes.parquet")
    with pytest.raises(SequenceFormatError, match="keyframe table not found"):
        read_keyframes(tmp_path / "missing.parquet")
    with pytest.raises(SequenceFormatError, match="no ranges.npy or points.npy"):
        open_scans(tmp_path)


def test_range_images_are_lossless_to_a_millimetre(tmp_path):
    rng = np.random.default_rng(1)
    elevation = np.deg2rad(np.linspace(-20, 20, 8))
    azimuth = np.linspace(-np.pi, np.pi, 16, endpoint=False)
    ranges = rng.uniform(0.5, 40.0, (3, 8, 16))
    ranges[0, 2, 3] = 0.0  # no return
    writer = RangeImageWriter(tmp_path, 3, elevation, azimuth)
    for k in range(3):
        writer.write(k, ranges[k])
    writer.close()
    scans = open_scans(tmp_path)
    assert len(scans) == 3
    np.testing.assert_allclose(scans.load_range_image(1), ranges[1], atol=5e-4 + 1e-6)
    points = scans.load(0)
    assert points.shape == (8 * 16 - 1, 3) and points.dtype == np.float32
    # The point of pixel (i, j) lies along the beam direction at the stored range.
    expected = ranges[2, 5, 7] * np.array(
        [np.cos(elevation[5]) * np.cos(azimuth[7]), np.cos(elevation[5]) * np.sin(azimuth[7]), np.sin(elevation[5])]
    )
    np.testing.assert_allclose(scans.load(2)[5 * 16 + 7], expected, atol=1e-3)
    with pytest.raises(IndexError):
        scans.load(3)


def test_points_of_a_range_image_are_the_beam_directions_times_the_ranges_bit_for_bit():
    # Reference: the (H, W, 3) unit directions indexed with the return mask, times the float32 ranges in float64.
    rng = np.random.default_rng(3)
    elevation, azimuth = np.deg2rad(np.linspace(-22.5, 22.5, 16)), np.linspace(-np.pi, np.pi, 90, endpoint=False)
    ranges = (rng.uniform(0.3, 50.0, (16, 90)) * (rng.random((16, 90)) > 0.3)).astype(np.float32)
    valid = ranges > 0
    reference = (beam_directions(elevation, azimuth)[valid] * ranges[valid][:, None]).astype(np.float32)
    points = points_from_range_image(ranges, elevation, azimuth)
    assert points.dtype == np.float32 and points.shape == (valid.sum(), 3)
    np.testing.assert_array_equal(points, reference)
    np.testing.assert_allclose(np.linalg.norm(points, axis=1), ranges[valid], rtol=1e-6)
    assert points_from_range_image(np.zeros((16, 90), np.float32), elevation, azimuth).shape == (0, 3)


def test_range_image_store_rejects_bad_shapes(tmp_path):
    np.save(tmp_path / "ranges.npy", np.zeros((2, 4, 8), np.uint16))
    np.savez(tmp_path / "beams.npz", elevation=np.zeros(5), azimuth=np.zeros(8))
    with pytest.raises(SequenceFormatError, match=r"beams.npz: elevation \(5,\)"):
        open_scans(tmp_path)
    np.save(tmp_path / "ranges.npy", np.zeros((2, 4, 8), np.float32))
    with pytest.raises(SequenceFormatError, match="ranges.npy: expected uint16"):
        open_scans(tmp_path)


def test_point_cloud_store(tmp_path):
    writer = PointCloudWriter(tmp_path)
    clouds = [np.random.default_rng(k).normal(size=(10 + k, 4)).astype(np.float32) for k in range(3)]
    for cloud in clouds:
        writer.append(cloud)
    writer.close()
    scans = open_scans(tmp_path)
    assert len(scans) == 3
    np.testing.assert_array_equal(scans.load(2), clouds[2][:, :3])
    np.save(tmp_path / "offsets.npy", np.array([0, 5, 40]))
    with pytest.raises(SequenceFormatError, match="offsets.npy: offsets must rise"):
        open_scans(tmp_path)


def test_scan_count_must_match_keyframes(tmp_path):
    write_keyframes(_table(5), tmp_path / "keyframes.parquet")
    writer = PointCloudWriter(tmp_path / "scans")
    for _ in range(4):
        writer.append(np.zeros((3, 3)))
    writer.close()
    with pytest.raises(SequenceFormatError, match="4 scans for 5 keyframes"):
        load_sequence(tmp_path)


def test_keyframe_selection_hand_case():
    # Straight line sampled every 0.2 m, then a turn on the spot in 7 degree steps.
    xy = np.column_stack([np.arange(0, 2.01, 0.2), np.zeros(11)])
    yaw = np.zeros(11)
    turn_xy = np.repeat(xy[-1:], 6, axis=0)
    turn_yaw = np.deg2rad(np.arange(7, 43, 7))
    positions = np.column_stack([np.vstack([xy, turn_xy]), np.zeros(17)])
    quaternions = yaw_to_quaternion(np.concatenate([yaw, turn_yaw]))
    keep = select_keyframes(positions, quaternions, 0.5, 20.0)
    # Translation: 0 -> 0.6 m (idx 3) -> 1.2 (idx 6) -> 1.8 (idx 9); idx 10 is only 0.2 m on.
    # Rotation: 21 deg (idx 13) and 42 deg (idx 16, 21 deg after idx 13).
    np.testing.assert_array_equal(keep, [0, 3, 6, 9, 13, 16])


class _ListReader(SequenceReader):
    def __init__(self, source, n):
        self.source = source
        self.n = n

    def poses(self):
        xy = np.column_stack([np.arange(self.n) * 0.3, np.zeros(self.n)])
        pose = _poses(xy, np.zeros(self.n))
        return np.arange(self.n), np.arange(self.n) * 0.1, pose, pose

    def frames(self, frame_ids):
        for i in frame_ids:
            yield Frame(int(i), i * 0.1, np.full((4, 3), float(i), np.float32), None, None)


def test_import_sequence_selects_on_odometry(tmp_path):
    count = import_sequence(_ListReader(tmp_path, 10), tmp_path / "seq", 0.5, 20.0)
    sequence = load_sequence(tmp_path / "seq")
    # 0.3 m per frame: keyframes every second frame (0.6 m).
    assert count == len(sequence) == 5
    np.testing.assert_array_equal(sequence.keyframes["frame_id"], [0, 2, 4, 6, 8])
    np.testing.assert_array_equal(sequence.scans.load(3)[:, 0], 6.0)


class _ShortReader(_ListReader):
    def frames(self, frame_ids):
        yield from list(super().frames(frame_ids))[:-1]


def test_import_sequence_refuses_missing_scans(tmp_path):
    with pytest.raises(SequenceFormatError, match="4 scans read for 5 selected keyframes"):
        import_sequence(_ShortReader(tmp_path, 10), tmp_path / "seq", 0.5, 20.0)
