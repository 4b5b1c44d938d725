"""Real-data sources from the configuration: the typed section, its files, and the checked import.

The reader of a ``source.kind`` is found in ``qcsa.io.registry``.
"""

from __future__ import annotations

from pathlib import Path

from pydantic import TypeAdapter

from qcsa.config import KeyframeConfig, RealSourceConfig, SourceConfig, TransferSourceConfig
from qcsa.io.keyframes import require_keyframes, select_keyframes
from qcsa.io.reader import import_sequence
from qcsa.io.stream import StampedScanReader
from qcsa.io.trajectory import Trajectory, matrices_to_poses, poses_to_matrices


def parse_source(raw: dict) -> SourceConfig:
    """The typed source section from its plain form (as rules pass it to scripts)."""
    return TypeAdapter(SourceConfig).validate_python(raw)


def parse_transfer_source(raw: dict) -> TransferSourceConfig:
    """The typed ``transfer.source`` section from its plain form (the transfer sequences of Table VI)."""
    return TypeAdapter(TransferSourceConfig).validate_python(raw)


def reference_odometry(reader: StampedScanReader) -> Trajectory:
    """The reader's reference trajectory as poses of the sensor, for use as the odometry of an import that needs
    none (the transfer sequences: keyframes by distance travelled, no pose graph); the imported odo_* poses then
    equal the ref_* poses."""
    reference = reader.reference()
    sensor = poses_to_matrices(reference.poses) @ reader.sensor_in_body()
    return Trajectory(reference.source, reference.stamps, matrices_to_poses(sensor))


def source_path(source: RealSourceConfig, template: str, seq: str) -> Path:
    """A per-sequence path of the source: ``template`` with ``{seq}`` filled in, relative to ``source.root``."""
    return Path(source.root) / template.format(seq=seq)


def stream_settings(raw: dict) -> dict:
    """The keys of a plain real-data source section that determine its scan stream and KISS-ICP's result on it.

    The interpolation tolerance, the keyframe voxel size and the pose files do not, so
    the KISS-ICP rule carries only these and a change to the others does not rerun it.
    """
    ignored = {"interpolation_tolerance_s", "scan_voxel_m", "reference", "odometry"}
    return {**{key: value for key, value in raw.items() if key not in ignored}, "kiss_icp": raw["odometry"]["kiss_icp"]}


def import_real_sequence(
    reader: StampedScanReader, out_dir: str | Path, keyframes: KeyframeConfig, min_keyframes: int
) -> dict[str, int]:
    """Select keyframes, check the sequence is long enough and write the standard format.

    Returns the counts of stream scans, scans dropped outside the trajectories and keyframes.
    """
    reader.check_scan_files()
    frame_ids, _, _, odo = reader.poses()
    selected = select_keyframes(odo[:, :3], odo[:, 3:], keyframes.min_translation_m, keyframes.min_rotation_deg)
    require_keyframes(reader.source, len(selected), min_keyframes)
    written = import_sequence(reader, out_dir, keyframes.min_translation_m, keyframes.min_rotation_deg)
    return {"scans": len(frame_ids) + reader.dropped, "dropped": reader.dropped, "keyframes": written}
