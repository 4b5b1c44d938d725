"""The standard sequence format, its readers and motion-based keyframe selection."""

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

__all__ = [
    "KEYFRAME_COLUMNS",
    "Frame",
    "PointCloudScans",
    "PointCloudWriter",
    "RangeImageScans",
    "RangeImageWriter",
    "ScanStore",
    "beam_directions",
    "Sequence",
    "SequenceFormatError",
    "SequenceReader",
    "import_sequence",
    "keyframe_table",
    "load_sequence",
    "open_scans",
    "planar_poses",
    "points_from_range_image",
    "read_keyframes",
    "select_keyframes",
    "write_keyframes",
]
