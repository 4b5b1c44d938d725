"""MulRan sequences (Ouster OS1-64 scans).

Layout of one sequence folder (``<root>/<seq>``, e.g. ``KAIST01``)::

    Ouster/<t_ns>.bin     float32 records (x, y, z, intensity), LiDAR frame, metres; named by stamp, ns
    global_pose.csv       rows "t_ns, r11, r12, r13, tx, r21, ..., tz": 3x4 row-major pose of the vehicle
                          base in the global frame, sampled independently of the scans

The base poses are interpolated at the scan stamps and carried to the LiDAR with the
base -> LiDAR extrinsic (the LiDAR's pose in the base frame, ``calib_base2ouster.txt``).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from qcsa.config import MulranSourceConfig
from qcsa.io.errors import SequenceFormatError
from qcsa.io.stream import StampedScanReader, read_records
from qcsa.io.trajectory import (
    Trajectory,
    check_increasing,
    check_rotations,
    euler_pose_matrix,
    matrices_to_poses,
    ns_to_seconds,
    parse_floats,
    parse_ns,
    read_table,
)

MULRAN_POINT = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("intensity", "<f4")])


def stamped_scan_files(folder: Path) -> tuple[list[Path], np.ndarray]:
    """The ``<t_ns>.bin`` scans of a folder sorted by stamp, and their stamps in seconds."""
    if not folder.is_dir():
        raise SequenceFormatError(f"{folder}: scan folder not found")
    files = list(folder.glob("*.bin"))
    if not files:
        raise SequenceFormatError(f"{folder}: no .bin scans")
    bad = [f.name for f in files if not f.stem.isdigit()]
    if bad:
        raise SequenceFormatError(f"{folder}: scan file {bad[0]} is not named by its nanosecond stamp")
    nanoseconds = np.asarray([int(f.stem) for f in files], dtype=np.int64)
    order = np.argsort(nanoseconds, kind="stable")
    stamps = ns_to_seconds(nanoseconds[order])
    if (np.diff(nanoseconds[order]) == 0).any():
        twice = int(nanoseconds[order][np.argmax(np.diff(nanoseconds[order]) == 0)])
        raise SequenceFormatError(f"{folder}: two scans share the stamp {twice} ns")
    return [files[i] for i in order], stamps


def read_global_pose_csv(path: str | Path) -> Trajectory:
    """MulRan's ``global_pose.csv``: stamped 3x4 base poses (stamps in ns -> seconds)."""
    path = Path(path)
    numbers, rows = read_table(path, 13, delimiter=",")
    stamps = ns_to_seconds(parse_ns(path, numbers, [row[0] for row in rows]))
    check_increasing(stamps, path, "row", numbers)
    matrices = np.tile(np.eye(4), (len(rows), 1, 1))
    matrices[:, :3, :] = parse_floats(path, numbers, [row[1:] for row in rows]).reshape(-1, 3, 4)
    return Trajectory(path, stamps, matrices_to_poses(check_rotations(path, numbers, matrices)))


class MulranReader(StampedScanReader):
    """One MulRan sequence folder; ``base_to_lidar`` is the 4x4 pose of the LiDAR in the base frame."""

    def __init__(
        self,
        folder: str | Path,
        base_to_lidar: np.ndarray,
        odometry: Trajectory | None,
        tolerance_s: float,
        voxel_m: float,
    ):
        super().__init__(Path(folder), odometry, tolerance_s, voxel_m)
        self.base_to_lidar = np.asarray(base_to_lidar, dtype=np.float64)
        self.scan_files, self._stamps = stamped_scan_files(self.source / "Ouster")

    @classmethod
    def from_config(cls, source: MulranSourceConfig, seq: str, odometry: Trajectory | None) -> MulranReader:
        """The reader of sequence ``seq`` (a folder under ``root``) of a ``kind: mulran`` source section."""
        return cls(
            Path(source.root) / seq,
            euler_pose_matrix(*source.base_to_lidar),
            odometry,
            source.interpolation_tolerance_s,
            source.scan_voxel_m,
        )

    def scan_stamps(self) -> np.ndarray:
        return self._stamps.copy()

    def reference(self) -> Trajectory:
        return read_global_pose_csv(self.source / "global_pose.csv")

    def sensor_in_body(self) -> np.ndarray:
        return self.base_to_lidar

    def source_files(self) -> list[Path]:
        return [self.source / "global_pose.csv", *self.scan_files]

    def scan_file_layouts(self) -> list[tuple[Path, np.dtype]]:
        return [(path, MULRAN_POINT) for path in self.scan_files]

    def raw_scans(self, indices: np.ndarray) -> Iterator[np.ndarray]:
        for i in indices:
            records = read_records(self.scan_files[i], MULRAN_POINT)
            yield np.column_stack([records["x"], records["y"], records["z"]])
