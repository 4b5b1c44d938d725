"""The standard sequence format, its readers (simulated and real data) and motion-based keyframe selection."""

from qcsa.io.keyframes import select_keyframes
from qcsa.io.scans import (
    PointCloudScans,
    PointCloudWriter,
    RangeImageScans,
    RangeImageWriter,
    ScanStore,
    beam_directions,
    open_scans,
    points_from_range_image,
)
from qcsa.io.sequence import (
    KEYFRAME_COLUMNS,
    Sequence,
    SequenceFormatError,
    keyframe_table,
    load_sequence,
    planar_poses,
    read_keyframes,
    write_keyframes,
)
from qcsa.io.reader import Frame, SequenceReader, import_sequence
from qcsa.io.trajectory import Trajectory, poses_at_scans, read_kitti_poses, read_trajectory, read_tum, write_tum
from qcsa.io.stream import StampedScanReader, kiss_icp_trajectory
from qcsa.io.kitti import KittiReader
from qcsa.io.mulran import MulranReader
from qcsa.io.helipr import HeliprReader
from qcsa.io.rosbag import RosbagReader

__all__ = [
    "Frame",
    "HeliprReader",
    "KEYFRAME_COLUMNS",
    "KittiReader",
    "MulranReader",
    "PointCloudScans",
    "PointCloudWriter",
    "RangeImageScans",
    "RangeImageWriter",
    "RosbagReader",
    "ScanStore",
    "Sequence",
    "SequenceFormatError",
    "SequenceReader",
    "StampedScanReader",
    "Trajectory",
    "beam_directions",
    "import_sequence",
    "keyframe_table",
    "kiss_icp_trajectory",
    "load_sequence",
    "open_scans",
    "planar_poses",
    "points_from_range_image",
    "poses_at_scans",
    "read_keyframes",
    "read_kitti_poses",
    "read_trajectory",
    "read_tum",
    "select_keyframes",
    "write_keyframes",
    "write_tum",
]
