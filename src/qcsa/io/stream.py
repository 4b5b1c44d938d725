"""Real-data readers: a stream of stamped scans with a reference trajectory, joined with odometry.

Every real-data source (KITTI, MulRan, HeLiPR, ROS bags) is a :class:`StampedScanReader`:
it lists the stamps of every scan of its stream (frame ids are positions in that stream),
yields scans, and gives its reference trajectory. Joined with an odometry trajectory (a pose
file or KISS-ICP's output, see :func:`kiss_icp_trajectory`) it implements
:class:`~qcsa.io.reader.SequenceReader`.

Both trajectories are taken at the scan stamps (:func:`~qcsa.io.trajectory.poses_at_scans`);
scans outside the time range of either are dropped and counted in :attr:`dropped`. The
odometry is re-anchored on the reference's first kept pose (``T_ref0 T_odo0^-1 T_odo``):
the odometry-only baseline and the pose graphs start where the reference starts, as for
simulated data.

Real recordings are not perfect, so two kinds of scan are skipped rather than stopping the
sequence, each listed in :attr:`skipped` with the reason naming its file: a scan file that is
missing or half-written (its size not a multiple of the point record; MulRan has such broken
clouds, and a recording's last scan is often cut short), and a scan inside the trajectories'
time range whose nearest reference or odometry pose is farther than the interpolation
tolerance (a gap in the ground truth). The import decides how many skipped scans it accepts
(``source.max_skipped_fraction``, :func:`qcsa.io.sources.import_real_sequence`).
"""

from __future__ import annotations

import logging
from abc import abstractmethod
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from qcsa.io.errors import SequenceFormatError
from qcsa.io.reader import Frame, SequenceReader
from qcsa.io.trajectory import Trajectory, gap_message, matrices_to_poses, poses_at_scans, poses_to_matrices
from qcsa.progress import progress_bar

logger = logging.getLogger(__name__)

#: What each kind of skipped scan is, as the import log names it.
SKIP_KINDS = {
    "file": "unreadable scan files (missing, or a size that is not a multiple of the point record)",
    "gap": "no reference or odometry pose within the interpolation tolerance (a gap in the trajectory)",
}


@dataclass(frozen=True)
class SkippedScan:
    """A scan of the stream left out of the sequence: its stream position, kind (a key of :data:`SKIP_KINDS`) and
    why (a message starting with the file at fault)."""

    frame: int
    kind: str
    reason: str


def record_file_error(path: Path, dtype: np.dtype) -> str | None:
    """Why ``path`` is not a file of packed ``dtype`` records (missing, or a size that is not a multiple of the
    record size), or None when it is one."""
    if not path.is_file():
        return f"{path}: scan file not found"
    size = path.stat().st_size
    if size % dtype.itemsize:
        return f"{path}: {size} bytes is not a multiple of the {dtype.itemsize}-byte point record"
    return None


def read_records(path: Path, dtype: np.dtype) -> np.ndarray:
    """A binary scan file as an array of packed ``dtype`` records; its size must be a multiple of the record size."""
    error = record_file_error(path, dtype)
    if error:
        raise SequenceFormatError(error)
    return np.fromfile(path, dtype=dtype)


def clean_points(points: np.ndarray, voxel_m: float) -> np.ndarray:
    """float32 (n, 3) returns of an (m, >=3) scan: no-return points (non-finite or at the origin) dropped,
    then one centroid per ``voxel_m`` cube (metres; 0 keeps every point)."""
    xyz = np.asarray(points[:, :3], dtype=np.float64)
    xyz = xyz[np.isfinite(xyz).all(axis=1) & (xyz != 0).any(axis=1)]
    if voxel_m > 0 and len(xyz):
        voxels = np.floor(xyz / voxel_m).astype(np.int64)
        _, cell, counts = np.unique(voxels, axis=0, return_inverse=True, return_counts=True)
        cell = cell.ravel()
        xyz = np.stack([np.bincount(cell, weights=xyz[:, i]) for i in range(3)], axis=1) / counts[:, None]
    return xyz.astype(np.float32)


class StampedScanReader(SequenceReader):
    """A stream of stamped scans with a reference trajectory, joined with an odometry trajectory.

    ``odometry`` may be None to read only scans and stamps (as KISS-ICP does);
    ``tolerance_s`` bounds the distance in time from a scan to its nearest trajectory
    pose; ``voxel_m`` downsamples the keyframe scans (0 = every point).
    """

    def __init__(self, source: Path, odometry: Trajectory | None, tolerance_s: float, voxel_m: float):
        self.source = Path(source)
        self.odometry = odometry
        self.tolerance_s = tolerance_s
        self.voxel_m = voxel_m
        self.dropped = 0
        self.skipped: list[SkippedScan] = []

    @abstractmethod
    def scan_stamps(self) -> np.ndarray:
        """(N,) stamps of every scan of the stream, seconds, strictly increasing."""

    @abstractmethod
    def reference(self) -> Trajectory:
        """The reference trajectory (of the sensor, or of the body carrying it: see :meth:`sensor_in_body`)."""

    @abstractmethod
    def raw_scans(self, indices: np.ndarray) -> Iterator[np.ndarray]:
        """The scans at the given increasing stream positions, as (n, >=3) arrays in the sensor frame."""

    @abstractmethod
    def source_files(self) -> list[Path]:
        """Every raw file the reader reads (stamps, calibration, reference poses, scans, bags)."""

    def sensor_in_body(self) -> np.ndarray:
        """4x4 pose of the sensor in the frame the reference trajectory tracks (identity: the sensor itself)."""
        return np.eye(4)

    def scan_file_layouts(self) -> list[tuple[Path, np.dtype]]:
        """(file, point record) of every scan file of the stream; empty for sources without one file per scan."""
        return []

    def layout_notes(self) -> list[str]:
        """What the reader found where a dataset has more than one layout or file name (for the import log)."""
        return []

    def unreadable_scans(self) -> dict[int, str]:
        """Stream position -> why, for every scan file of the stream (keyframe or not) that cannot be read.

        Only sizes are checked (one ``stat`` per file), so an import that reads the keyframe scans
        alone still finds a truncated scan anywhere in the stream.
        """
        return {
            frame: error
            for frame, (path, dtype) in enumerate(self.scan_file_layouts())
            if (error := record_file_error(path, dtype))
        }

    def scans(self, indices: np.ndarray) -> Iterator[np.ndarray]:
        """float32 (n, 3) scans at the given stream positions with no-return points dropped (not downsampled)."""
        for points in self.raw_scans(np.asarray(indices)):
            yield clean_points(points, 0.0)

    @cached_property
    def _joined(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(kept stream positions, stamps, reference and anchored odometry poses); sets :attr:`dropped` and
        :attr:`skipped`."""
        if self.odometry is None:
            raise ValueError(f"{self.source}: a reader without odometry has no poses")
        stamps = self.scan_stamps()
        reference = self.reference()
        ref, in_ref, gap_ref, near_ref = poses_at_scans(reference, stamps, self.tolerance_s)
        odo, in_odo, gap_odo, near_odo = poses_at_scans(self.odometry, stamps, self.tolerance_s)
        inside = in_ref & in_odo
        if not inside.any():
            raise SequenceFormatError(
                f"{self.source}: no scan lies within the time range of both the reference "
                f"({reference.source}) and the odometry ({self.odometry.source})"
            )
        skipped = {frame: SkippedScan(frame, "file", why) for frame, why in self.unreadable_scans().items()}
        for trajectory, gap, nearest in ((reference, gap_ref, near_ref), (self.odometry, gap_odo, near_odo)):
            for frame in np.flatnonzero(gap & inside):
                why = gap_message(trajectory, self.tolerance_s, stamps[frame], int(frame), nearest[frame])
                skipped.setdefault(int(frame), SkippedScan(int(frame), "gap", why))
        self.skipped = [skipped[frame] for frame in sorted(skipped)]
        is_skipped = np.zeros(len(stamps), dtype=bool)
        is_skipped[list(skipped)] = True
        self.dropped = int(np.sum(~inside & ~is_skipped))  # a skipped scan counts as skipped wherever it lies
        keep = np.flatnonzero(inside & ~is_skipped)
        if len(keep) == 0:
            raise SequenceFormatError(
                f"{self.source}: every scan within the time range of the reference and the odometry was skipped "
                f"({len(self.skipped)} skipped; first: {self.skipped[0].reason})"
            )
        ref_world = poses_to_matrices(ref[keep]) @ self.sensor_in_body()
        odo_world = poses_to_matrices(odo[keep])
        anchored = ref_world[0] @ np.linalg.inv(odo_world[0]) @ odo_world
        return keep, stamps[keep], matrices_to_poses(ref_world), matrices_to_poses(anchored)

    def poses(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        keep, stamps, ref, odo = self._joined
        return keep.copy(), stamps.copy(), ref.copy(), odo.copy()

    def frames(self, frame_ids: np.ndarray) -> Iterator[Frame]:
        keep, stamps, ref, odo = self._joined
        frame_ids = np.asarray(frame_ids, dtype=np.int64)
        rows = np.searchsorted(keep, frame_ids)
        if (rows >= len(keep)).any() or (keep[np.minimum(rows, len(keep) - 1)] != frame_ids).any():
            raise ValueError(f"{self.source}: frames requested that have no reference or odometry pose")
        if (np.diff(frame_ids) <= 0).any():
            raise ValueError(f"{self.source}: frame ids must be increasing")
        scans = progress_bar(self.raw_scans(frame_ids), total=len(frame_ids), desc="scans", unit="scan")
        for row, frame_id, points in zip(rows, frame_ids, scans):
            yield Frame(int(frame_id), float(stamps[row]), clean_points(points, self.voxel_m), ref[row], odo[row])


def kiss_icp_trajectory(
    reader: StampedScanReader, voxel_size_m: float, max_range_m: float, min_range_m: float, threads: int
) -> Trajectory:
    """KISS-ICP odometry of every scan of the reader's stream, relative to its first scan (no deskewing).

    ``voxel_size_m`` is KISS-ICP's map voxel, ``max_range_m``/``min_range_m`` its range
    filter, metres; registration uses ``threads`` threads. Returns the sensor poses at the
    stamps of the readable scans (unreadable scan files are skipped with a warning in the log,
    as the import skips them). The reference is read first: the import after it needs one, and a missing or
    malformed reference file must stop the run before the odometry of every scan, not after it.
    """
    reader.reference()
    from kiss_icp.config import load_config  # imported here: only this rule needs KISS-ICP
    from kiss_icp.kiss_icp import KissICP

    config = load_config(None)
    config.data.max_range = max_range_m
    config.data.min_range = min_range_m
    config.data.deskew = False
    config.mapping.voxel_size = voxel_size_m  # load_config derived it from the default range
    config.registration.max_num_threads = threads
    odometry = KissICP(config)
    stamps = reader.scan_stamps()
    unreadable = reader.unreadable_scans()
    if unreadable:
        first = unreadable[min(unreadable)]
        logger.warning("%s: %d unreadable scan files skipped (first: %s)", reader.source, len(unreadable), first)
    frames = np.setdiff1d(np.arange(len(stamps)), np.fromiter(unreadable, dtype=np.int64))
    if len(frames) == 0:
        raise SequenceFormatError(f"{reader.source}: no readable scan file (first: {unreadable[min(unreadable)]})")
    matrices = np.empty((len(frames), 4, 4))
    scans = reader.scans(frames)
    for i, points in enumerate(progress_bar(scans, total=len(frames), desc="kiss-icp", unit="scan")):
        odometry.register_frame(points.astype(np.float64), np.array([]))
        matrices[i] = odometry.last_pose
    return Trajectory(reader.source, stamps[frames], matrices_to_poses(matrices))
