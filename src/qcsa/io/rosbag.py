"""ROS bags (ROS 1 ``.bag`` files and ROS 2 bag folders, read with ``rosbags``).

A sequence is one ``sensor_msgs/PointCloud2`` topic of a bag (fields ``x``, ``y``, ``z`` of any
numeric type; other fields are ignored) and a reference trajectory from a pose file (TUM,
interpolated at the scan stamps, or KITTI, one pose per message of the topic). Scan stamps
are the messages' ``header.stamp`` or the bag's receive times. This is the assumed shape of
the SNU Library Dataset until it is published.
"""

from __future__ import annotations

from collections.abc import Iterator
from functools import cached_property
from pathlib import Path

import numpy as np

from qcsa.config import RosbagSourceConfig
from qcsa.io.errors import SequenceFormatError
from qcsa.io.sources import source_path
from qcsa.io.stream import StampedScanReader
from qcsa.io.trajectory import Trajectory, check_increasing, ns_to_seconds, read_trajectory

POINTCLOUD2 = "sensor_msgs/msg/PointCloud2"
#: sensor_msgs/PointField datatype codes -> NumPy type codes.
POINT_FIELD_TYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}


def pointcloud2_xyz(message, source: str) -> np.ndarray:
    """(n, 3) float x, y, z of a deserialised PointCloud2 message (NaN where the cloud has no return)."""
    fields = {field.name: field for field in message.fields}
    missing = [axis for axis in "xyz" if axis not in fields]
    if missing:
        raise SequenceFormatError(f"{source}: PointCloud2 without field(s) {missing} (has {sorted(fields)})")
    unknown = [axis for axis in "xyz" if fields[axis].datatype not in POINT_FIELD_TYPES]
    if unknown:
        raise SequenceFormatError(f"{source}: field {unknown[0]} has unknown datatype {fields[unknown[0]].datatype}")
    order = ">" if message.is_bigendian else "<"
    record = np.dtype(
        {
            "names": list("xyz"),
            "formats": [order + POINT_FIELD_TYPES[fields[axis].datatype] for axis in "xyz"],
            "offsets": [fields[axis].offset for axis in "xyz"],
            "itemsize": message.point_step,
        }
    )
    data = np.asarray(message.data, dtype=np.uint8)
    if len(data) != message.height * message.row_step or message.row_step < message.width * message.point_step:
        raise SequenceFormatError(
            f"{source}: PointCloud2 data of {len(data)} bytes does not match height {message.height}, "
            f"width {message.width}, point_step {message.point_step}, row_step {message.row_step}"
        )
    rows = data.reshape(message.height, message.row_step)[:, : message.width * message.point_step]
    points = np.ascontiguousarray(rows).reshape(-1).view(record)
    return np.column_stack([points["x"], points["y"], points["z"]]).astype(np.float64)


class RosbagReader(StampedScanReader):
    """The PointCloud2 ``topic`` of a bag with a reference pose file.

    ``stamp`` is "header" (``header.stamp``) or "bag" (receive time).
    """

    def __init__(
        self,
        bag: str | Path,
        topic: str,
        stamp: str,
        reference_file: str | Path,
        reference_format: str,
        odometry: Trajectory | None,
        tolerance_s: float,
        voxel_m: float,
    ):
        if stamp not in ("header", "bag"):
            raise ValueError(f"stamp must be 'header' or 'bag', got {stamp!r}")
        super().__init__(Path(bag), odometry, tolerance_s, voxel_m)
        self.topic = topic
        self.stamp = stamp
        self.reference_file = Path(reference_file)
        self.reference_format = reference_format
        if not self.source.exists():
            raise SequenceFormatError(f"{self.source}: bag not found")

    @classmethod
    def from_config(cls, source: RosbagSourceConfig, seq: str, odometry: Trajectory | None) -> RosbagReader:
        """The reader of sequence ``seq`` of a ``kind: rosbag`` source section (bag and pose file per sequence)."""
        return cls(
            source_path(source, source.bag, seq),
            source.topic,
            source.stamp,
            source_path(source, source.reference.file, seq),
            source.reference.format,
            odometry,
            source.interpolation_tolerance_s,
            source.scan_voxel_m,
        )

    def _messages(self, deserialize: bool = True) -> Iterator[tuple[int, object]]:
        """(receive time ns, deserialised message or None) of every message on the topic, in bag order."""
        from rosbags.highlevel import AnyReader, AnyReaderError  # imported here: only bag sources need it
        from rosbags.typesys import Stores, get_typestore

        # Bags without embedded message definitions are read with the latest ROS 2 types
        # (sensor_msgs/PointCloud2 is the same in every distribution).
        try:
            with AnyReader([self.source], default_typestore=get_typestore(Stores.LATEST)) as reader:
                connections = [c for c in reader.connections if c.topic == self.topic]
                count = sum(c.msgcount for c in connections)
                if count == 0:
                    topics = sorted({c.topic for c in reader.connections})
                    raise SequenceFormatError(f"{self.source}: topic {self.topic!r} has no messages (topics: {topics})")
                types = {c.msgtype for c in connections}
                if types != {POINTCLOUD2}:
                    raise SequenceFormatError(
                        f"{self.source}: topic {self.topic!r} carries {sorted(types)}, expected {POINTCLOUD2}"
                    )
                for connection, receive_ns, raw in reader.messages(connections=connections):
                    yield receive_ns, reader.deserialize(raw, connection.msgtype) if deserialize else None
        except AnyReaderError as exc:
            raise SequenceFormatError(f"{self.source}: unreadable bag ({exc})") from None

    @cached_property
    def _stamps(self) -> np.ndarray:
        nanoseconds = []
        for receive_ns, message in self._messages(deserialize=self.stamp == "header"):
            if self.stamp == "bag":
                nanoseconds.append(receive_ns)
            else:
                nanoseconds.append(message.header.stamp.sec * 10**9 + message.header.stamp.nanosec)
        stamps = ns_to_seconds(np.asarray(nanoseconds, dtype=np.int64))
        check_increasing(stamps, self.source, f"message of {self.topic}")
        return stamps

    def scan_stamps(self) -> np.ndarray:
        return self._stamps.copy()

    def source_files(self) -> list[Path]:
        """The bag (a ROS 1 file, or every file of a ROS 2 bag folder) and the reference pose file."""
        bag = sorted(p for p in self.source.rglob("*") if p.is_file()) if self.source.is_dir() else [self.source]
        return [*bag, self.reference_file]

    def reference(self) -> Trajectory:
        return read_trajectory(self.reference_file, self.reference_format)

    def raw_scans(self, indices: np.ndarray) -> Iterator[np.ndarray]:
        indices = np.asarray(indices, dtype=np.int64)
        if len(indices) == 0:
            return
        wanted = iter(indices)
        target = next(wanted)
        for position, (_, message) in enumerate(self._messages()):
            if position != target:
                continue
            yield pointcloud2_xyz(message, f"{self.source} [{self.topic} message {position}]")
            target = next(wanted, None)
            if target is None:
                return
