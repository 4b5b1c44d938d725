"""ROS bag reader: PointCloud2 topics of ROS 1 and ROS 2 bags written with rosbags, TUM/KITTI reference files."""

import numpy as np
import pytest
import yaml
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

from qcsa.config import validate_config
from qcsa.io.errors import SequenceFormatError
from qcsa.io.registry import open_reader
from qcsa.io.rosbag import RosbagReader
from qcsa.io.sources import parse_source
from qcsa.io.trajectory import euler_pose_matrix, matrices_to_poses, poses_to_matrices, read_tum, write_tum
from tests.conftest import ROOT
from tests.test_io_kitti import template_config

TOPIC = "/os_cloud_node/points"
START_NS = 1_700_000_000_000_000_000
FLOAT32, FLOAT64, UINT16 = 7, 8, 4
#: Bag receive time = header stamp + this (ns).
LATENCY_NS = 20_000_000


def cloud_message(store, stamp_ns, points, float_code="f4", big_endian=False, fields="xyz"):
    """An organised 2-row PointCloud2 with padding and a ring field; NaN points mark no return."""
    types = store.types
    size = np.dtype(float_code).itemsize
    order = ">" if big_endian else "<"
    layout = np.dtype(
        {"names": ["x", "y", "z", "ring"], "formats": [order + float_code] * 3 + [order + "u2"],
         "offsets": [0, size, 2 * size, 4 * size], "itemsize": 4 * size + 8}
    )  # fmt: skip
    records = np.zeros(len(points), dtype=layout)
    for axis in "xyz":
        records[axis] = points[:, "xyz".index(axis)]
    records["ring"] = np.arange(len(points)) % 2
    code = FLOAT32 if float_code == "f4" else FLOAT64
    point_field = types["sensor_msgs/msg/PointField"]
    point_fields = [point_field(name=a, offset=i * size, datatype=code, count=1) for i, a in enumerate(fields)]
    point_fields.append(point_field(name="ring", offset=4 * size, datatype=UINT16, count=1))
    stamp = types["builtin_interfaces/msg/Time"](sec=int(stamp_ns // 10**9), nanosec=int(stamp_ns % 10**9))
    header_fields = {"stamp": stamp, "frame_id": "os_sensor"}
    if store is STORES["ros1"]:
        header_fields["seq"] = 0
    width = len(points) // 2
    return types["sensor_msgs/msg/PointCloud2"](
        header=types["std_msgs/msg/Header"](**header_fields), height=2, width=width, fields=point_fields,
        is_bigendian=big_endian, point_step=layout.itemsize, row_step=layout.itemsize * width,
        data=np.frombuffer(records.tobytes(), dtype=np.uint8), is_dense=False,
    )  # fmt: skip


STORES = {"ros1": get_typestore(Stores.ROS1_NOETIC), "ros2": get_typestore(Stores.ROS2_HUMBLE)}


def write_bag(path, version, messages, topic=TOPIC, msgtype="sensor_msgs/msg/PointCloud2"):
    """Write (receive ns, message) pairs on ``topic``; ``messages`` may be empty (a topic without messages)."""
    store = STORES[version]
    serialize = store.serialize_ros1 if version == "ros1" else store.serialize_cdr
    writer = Writer1(path) if version == "ros1" else Writer2(path, version=9)
    with writer:
        connection = writer.add_connection(topic, msgtype, typestore=store)
        for receive_ns, message in messages:
            writer.write(connection, int(receive_ns), serialize(message, msgtype))


def scene_scans(n, seed=0):
    rng = np.random.default_rng(seed)
    scans = []
    for i in range(n):
        points = rng.uniform(-20, 20, (2 * (30 + i), 3))
        points[rng.random(len(points)) < 0.1] = np.nan  # no returns of the organised cloud
        scans.append(points)
    return scans


def lidar_poses(n):
    return np.stack([euler_pose_matrix(0.5 * i, 0.1 * i, 0.0, 0.0, 0.0, 3.0 * i) for i in range(n)])


def header_stamps(n):
    return START_NS + 100_000_000 * np.arange(n) + 1234


def bag_path(tmp_path, version):
    return tmp_path / ("lib01.bag" if version == "ros1" else "lib01")


def write_sequence(tmp_path, version, n=8, **cloud):
    """A bag of ``n`` scans and the reference TUM file of their LiDAR poses at the header stamps."""
    scans = scene_scans(n)
    stamps = header_stamps(n)
    store = STORES[version]
    messages = [(s + LATENCY_NS, cloud_message(store, s, p, **cloud)) for s, p in zip(stamps, scans)]
    write_bag(bag_path(tmp_path, version), version, messages)
    write_tum(tmp_path / "reference.tum", stamps / 1e9, matrices_to_poses(lidar_poses(n)))
    return scans, stamps


def reader_for(
    tmp_path, version, stamp="header", reference="reference.tum", reference_format="tum", odometry="reference"
):
    odometry_trajectory = read_tum(tmp_path / "reference.tum") if odometry == "reference" else odometry
    bag = bag_path(tmp_path, version)
    return RosbagReader(bag, TOPIC, stamp, tmp_path / reference, reference_format, odometry_trajectory, 0.03, 0.0)


@pytest.mark.parametrize("version", ["ros1", "ros2"])
def test_points_and_poses_read_back(tmp_path, version):
    scans, stamps = write_sequence(tmp_path, version)
    reader = reader_for(tmp_path, version)
    frame_ids, read_stamps, ref, odo = reader.poses()
    np.testing.assert_array_equal(frame_ids, np.arange(8))
    np.testing.assert_allclose(read_stamps, stamps / 1e9, atol=1e-6)
    # float64 stamps near 1.7e9 s: 0.24 us
    np.testing.assert_allclose(poses_to_matrices(ref), lidar_poses(8), atol=1e-5)
    np.testing.assert_allclose(poses_to_matrices(odo), lidar_poses(8), atol=1e-5)
    frames = list(reader.frames(np.array([0, 3, 7])))
    for frame in frames:
        expected = scans[frame.frame_id][np.isfinite(scans[frame.frame_id]).all(axis=1)]
        np.testing.assert_allclose(frame.points, expected, atol=1e-5)


@pytest.mark.parametrize(("float_code", "big_endian"), [("f8", False), ("f4", True)])
def test_field_types_and_byte_order(tmp_path, float_code, big_endian):
    scans, _ = write_sequence(tmp_path, "ros2", n=3, float_code=float_code, big_endian=big_endian)
    points = list(reader_for(tmp_path, "ros2").scans(np.arange(3)))
    assert [len(p) for p in points] == [np.isfinite(s).all(axis=1).sum() for s in scans]
    np.testing.assert_allclose(points[2], scans[2][np.isfinite(scans[2]).all(axis=1)], atol=1e-5)


def test_bag_receive_times_as_stamps(tmp_path):
    write_sequence(tmp_path, "ros1")
    reader = reader_for(tmp_path, "ros1", stamp="bag")
    np.testing.assert_allclose(reader.scan_stamps(), (header_stamps(8) + LATENCY_NS) / 1e9, atol=1e-6)
    # 20 ms later than the reference stamps: the last scan is past the reference's time range.
    frame_ids = reader.poses()[0]
    np.testing.assert_array_equal(frame_ids, np.arange(7))
    assert reader.dropped == 1


def test_kitti_format_reference_has_one_pose_per_message(tmp_path):
    write_sequence(tmp_path, "ros2", n=4)
    np.savetxt(tmp_path / "reference.txt", lidar_poses(4)[:, :3].reshape(4, 12))
    reader = reader_for(tmp_path, "ros2", reference="reference.txt", reference_format="kitti")
    np.testing.assert_allclose(poses_to_matrices(reader.poses()[2]), lidar_poses(4), atol=1e-9)
    np.savetxt(tmp_path / "reference.txt", lidar_poses(3)[:, :3].reshape(3, 12))
    with pytest.raises(SequenceFormatError, match=r"reference\.txt: 3 poses for 4 scans"):
        reader_for(tmp_path, "ros2", reference="reference.txt", reference_format="kitti").poses()


@pytest.mark.parametrize("version", ["ros1", "ros2"])
def test_empty_and_missing_topics(tmp_path, version):
    write_bag(bag_path(tmp_path, version), version, [])
    write_tum(tmp_path / "reference.tum", np.array([0.0]), matrices_to_poses(lidar_poses(1)))
    message = rf"lib01(\.bag)?: topic '{TOPIC}' has no messages \(topics: \['{TOPIC}'\]\)"
    with pytest.raises(SequenceFormatError, match=message):
        reader_for(tmp_path, version).scan_stamps()
    other = RosbagReader(
        bag_path(tmp_path, version), "/velodyne_points", "header", tmp_path / "reference.tum", "tum", None, 0.03, 0.0
    )
    with pytest.raises(SequenceFormatError, match=r"topic '/velodyne_points' has no messages"):
        other.scan_stamps()


def test_non_monotonic_header_stamps(tmp_path):
    scans = scene_scans(4)
    stamps = header_stamps(4)[[0, 2, 1, 3]]
    store = STORES["ros1"]
    messages = [(START_NS + i, cloud_message(store, s, p)) for i, (s, p) in enumerate(zip(stamps, scans))]
    write_bag(tmp_path / "lib01.bag", "ros1", messages)
    write_tum(tmp_path / "reference.tum", header_stamps(4) / 1e9, matrices_to_poses(lidar_poses(4)))
    message = rf"lib01\.bag: timestamps not strictly increasing at message of {TOPIC} 2"
    with pytest.raises(SequenceFormatError, match=message):
        reader_for(tmp_path, "ros1").poses()


def test_wrong_type_missing_field_and_missing_bag(tmp_path):
    store = STORES["ros2"]
    text = store.types["std_msgs/msg/String"](data="not a cloud")
    write_bag(tmp_path / "lib01", "ros2", [(START_NS, text)], msgtype="std_msgs/msg/String")
    write_tum(tmp_path / "reference.tum", np.array([0.0]), matrices_to_poses(lidar_poses(1)))
    message = (
        r"lib01: topic '/os_cloud_node/points' carries \['std_msgs/msg/String'\], expected sensor_msgs/msg/PointCloud2"
    )
    with pytest.raises(SequenceFormatError, match=message):
        reader_for(tmp_path, "ros2").scan_stamps()

    flat = tmp_path / "flat"
    flat.mkdir()
    write_bag(flat / "lib01", "ros2", [(START_NS, cloud_message(store, START_NS, scene_scans(1)[0], fields="xy"))])
    message = r"lib01 \[/os_cloud_node/points message 0\]: PointCloud2 without field\(s\) \['z'\]"
    with pytest.raises(SequenceFormatError, match=message):
        flat_reader = RosbagReader(flat / "lib01", TOPIC, "header", tmp_path / "reference.tum", "tum", None, 0.03, 0.0)
        list(flat_reader.scans([0]))
    with pytest.raises(SequenceFormatError, match=r"lib05\.bag: bag not found"):
        RosbagReader(tmp_path / "lib05.bag", TOPIC, "header", tmp_path / "reference.tum", "tum", None, 0.03, 0.0)


def test_template_paths(tmp_path, default_config, monkeypatch):
    # The template names the released checkpoints of the learned descriptors relative to the working directory.
    monkeypatch.chdir(tmp_path)
    overlay = yaml.safe_load((ROOT / "config" / "snulib.yaml").read_text())
    for entry in overlay["descriptors"].values():
        (tmp_path / entry["params"]["weights"]).parent.mkdir(exist_ok=True)
        (tmp_path / entry["params"]["weights"]).touch()
    write_sequence(tmp_path, "ros1", n=3)
    (tmp_path / "lib01").mkdir()
    (tmp_path / "reference.tum").rename(tmp_path / "lib01" / "reference.tum")
    config = validate_config(template_config("snulib.yaml", default_config, tmp_path))
    source = parse_source(config.model_dump()["source"])
    reader = open_reader(source, "lib01", None)
    assert isinstance(reader, RosbagReader) and reader.topic == TOPIC
    assert reader.reference_file == tmp_path / "lib01" / "reference.tum"
    assert len(reader.reference()) == 3 and len(reader.scan_stamps()) == 3
