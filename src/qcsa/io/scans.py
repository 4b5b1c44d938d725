"""Per-keyframe scans of the standard sequence format.

Two layouts share one interface (:class:`ScanStore`); both are memory-mapped,
so loading one scan reads only that scan from disk.

* Organised scans (spinning LiDAR range images)::

      scans/ranges.npy   uint16 (N, H, W) range in millimetres, 0 = no return
      scans/beams.npz    elevation (H,) and azimuth (W,) of each beam/column, radians

  The point of pixel (i, j) with range r is
  ``r * (cos e_i cos a_j, cos e_i sin a_j, sin e_i)`` in the sensor frame.
  Millimetre quantisation keeps every range to within 0.5 mm.

* Unorganised point clouds (real-data readers)::

      scans/points.npy   float32 (total, 3) or (total, 4): x, y, z[, intensity], metres
      scans/offsets.npy  int64 (N + 1,): scan k is points[offsets[k]:offsets[k + 1]]
"""

from __future__ import annotations

import errno
import os
from abc import ABC, abstractmethod
from pathlib import Path

import numpy as np

from qcsa.io.atomic import atomic_write
from qcsa.io.errors import SequenceFormatError
from qcsa.io.files import REBUILD_HINT

MILLIMETRE = 1e-3


def _load(path: Path, mmap_mode: str | None = None):
    """``np.load`` of a scan store file (no pickles); SequenceFormatError naming it when it cannot be read (a
    truncated copy: numpy and zipfile name no file)."""
    try:
        return np.load(path, mmap_mode=mmap_mode, allow_pickle=False)
    except FileNotFoundError:
        raise SequenceFormatError(f"{path}: scan store file not found") from None
    except Exception as exc:  # numpy and zipfile raise several types for unreadable files
        raise SequenceFormatError(f"{path}: not a readable scan store file ({exc}); {REBUILD_HINT}") from None


def beam_directions(elevation: np.ndarray, azimuth: np.ndarray) -> np.ndarray:
    """(H, W, 3) unit ray directions in the sensor frame for beam elevations (H,) and column azimuths (W,), radians."""
    elevation = np.asarray(elevation, dtype=np.float64)
    azimuth = np.asarray(azimuth, dtype=np.float64)
    cos_e = np.cos(elevation)[:, None]
    return np.stack(
        [
            cos_e * np.cos(azimuth)[None, :],
            cos_e * np.sin(azimuth)[None, :],
            np.broadcast_to(np.sin(elevation)[:, None], (len(elevation), len(azimuth))),
        ],
        axis=-1,
    )


def points_from_range_image(ranges: np.ndarray, elevation: np.ndarray, azimuth: np.ndarray) -> np.ndarray:
    """float32 (n, 3) sensor-frame points of the pixels with a return (range > 0), row-major, metres.

    Each coordinate is the float64 product of the pixel's :func:`beam_directions` component and its range,
    rounded to float32; the components are gathered per pixel from the (H,) and (W,) angle terms, ten times
    faster than indexing the (H, W, 3) direction array with the mask.
    """
    rows, cols = np.nonzero(ranges > 0)
    distance = np.asarray(ranges[rows, cols], dtype=np.float64)
    elevation = np.asarray(elevation, dtype=np.float64)
    azimuth = np.asarray(azimuth, dtype=np.float64)
    cos_e = np.cos(elevation)[rows]
    points = np.empty((len(rows), 3), dtype=np.float32)
    points[:, 0] = cos_e * np.cos(azimuth)[cols] * distance
    points[:, 1] = cos_e * np.sin(azimuth)[cols] * distance
    points[:, 2] = np.sin(elevation)[rows] * distance
    return points


class ScanStore(ABC):
    """Random access to the keyframe scans of one sequence."""

    def __init__(self, folder: Path):
        self.folder = folder

    @abstractmethod
    def __len__(self) -> int: ...

    @abstractmethod
    def load(self, k: int) -> np.ndarray:
        """Scan k as float32 (n, 3) points in the sensor frame, metres."""

    def _check_index(self, k: int) -> None:
        if not 0 <= k < len(self):
            raise IndexError(f"{self.folder}: scan {k} out of range 0..{len(self) - 1}")


class RangeImageScans(ScanStore):
    """Organised scans stored as uint16 millimetre range images."""

    def __init__(self, folder: Path):
        super().__init__(folder)
        ranges_path, beams_path = folder / "ranges.npy", folder / "beams.npz"
        self.ranges = _load(ranges_path, mmap_mode="r")
        if self.ranges.ndim != 3 or self.ranges.dtype != np.uint16:
            raise SequenceFormatError(
                f"{ranges_path}: expected uint16 (N, H, W), got {self.ranges.dtype} {self.ranges.shape}"
            )
        with _load(beams_path) as beams:
            try:
                self.elevation = np.asarray(beams["elevation"], dtype=np.float64)
                self.azimuth = np.asarray(beams["azimuth"], dtype=np.float64)
            except Exception as exc:  # a missing key, or a member cut short
                message = f"{beams_path}: not a readable scan store file ({exc}); {REBUILD_HINT}"
                raise SequenceFormatError(message) from None
        _, height, width = self.ranges.shape
        if self.elevation.shape != (height,) or self.azimuth.shape != (width,):
            raise SequenceFormatError(
                f"{beams_path}: elevation {self.elevation.shape} / azimuth {self.azimuth.shape} "
                f"do not match range images of {height}x{width}"
            )
        if not (np.isfinite(self.elevation).all() and np.isfinite(self.azimuth).all()):
            raise SequenceFormatError(f"{beams_path}: non-finite beam angles")

    def __len__(self) -> int:
        return self.ranges.shape[0]

    def load_range_image(self, k: int) -> np.ndarray:
        """Range image k as float32 (H, W) metres, 0 where there is no return."""
        self._check_index(k)
        return np.asarray(self.ranges[k], dtype=np.float32) * np.float32(MILLIMETRE)

    def load(self, k: int) -> np.ndarray:
        return points_from_range_image(self.load_range_image(k), self.elevation, self.azimuth)


class PointCloudScans(ScanStore):
    """Unorganised scans concatenated in one float32 array with offsets."""

    def __init__(self, folder: Path):
        super().__init__(folder)
        points_path, offsets_path = folder / "points.npy", folder / "offsets.npy"
        self.points = _load(points_path, mmap_mode="r")
        self.offsets = _load(offsets_path)
        if self.points.ndim != 2 or self.points.shape[1] not in (3, 4) or self.points.dtype != np.float32:
            raise SequenceFormatError(
                f"{points_path}: expected float32 (total, 3|4), got {self.points.dtype} {self.points.shape}"
            )
        if (
            self.offsets.ndim != 1
            or len(self.offsets) < 2
            or self.offsets[0] != 0
            or self.offsets[-1] != len(self.points)
            or (np.diff(self.offsets) < 0).any()
        ):
            raise SequenceFormatError(
                f"{offsets_path}: offsets must rise from 0 to the number of points ({len(self.points)})"
            )

    def __len__(self) -> int:
        return len(self.offsets) - 1

    def load(self, k: int) -> np.ndarray:
        self._check_index(k)
        points = np.asarray(self.points[self.offsets[k] : self.offsets[k + 1], :3], dtype=np.float32)
        if not np.isfinite(points).all():
            raise SequenceFormatError(f"{self.folder / 'points.npy'}: non-finite point in scan {k}")
        return points


def open_scans(folder: str | Path) -> ScanStore:
    """Open a scan folder in whichever of the two layouts it holds."""
    folder = Path(folder)
    if (folder / "ranges.npy").is_file():
        return RangeImageScans(folder)
    if (folder / "points.npy").is_file():
        return PointCloudScans(folder)
    raise SequenceFormatError(f"{folder}: no ranges.npy or points.npy scan store")


def reserve_disk_space(path: Path) -> None:
    """Allocate the disk blocks of the whole (sparse) file ``path`` now; OSError naming it and the size when the
    disk cannot hold it. Writes into a memory map of a sparse file on a full disk end the process with SIGBUS."""
    size = path.stat().st_size
    try:
        with open(path, "r+b") as handle:
            os.posix_fallocate(handle.fileno(), 0, size)
    except OSError as error:
        if error.errno in (errno.EOPNOTSUPP, errno.EINVAL):  # a filesystem without allocation: nothing to reserve
            return
        message = f"{path}: cannot reserve {size / 1e6:.1f} MB for the scans ({error.strerror})"
        raise OSError(error.errno, message) from None


class RangeImageWriter:
    """Fill a range-image scan store one keyframe at a time."""

    def __init__(self, folder: str | Path, count: int, elevation: np.ndarray, azimuth: np.ndarray):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        with atomic_write(self.folder / "beams.npz") as handle:  # a full disk names the file
            np.savez(handle, elevation=np.asarray(elevation), azimuth=np.asarray(azimuth))
        path = self.folder / "ranges.npy"
        self._ranges = np.lib.format.open_memmap(
            path, mode="w+", dtype=np.uint16, shape=(count, len(elevation), len(azimuth))
        )
        reserve_disk_space(path)  # a full disk fails here, not as SIGBUS at a later write into the map

    def write(self, k: int, ranges_m: np.ndarray) -> None:
        """Store range image k given in metres (0 or NaN = no return)."""
        millimetres = np.nan_to_num(np.asarray(ranges_m, dtype=np.float64), nan=0.0) / MILLIMETRE
        if (millimetres > np.iinfo(np.uint16).max).any():
            raise ValueError("ranges beyond 65.535 m do not fit the uint16 millimetre format")
        self._ranges[k] = np.rint(millimetres).astype(np.uint16)

    def close(self) -> None:
        self._ranges.flush()
        del self._ranges


class PointCloudWriter:
    """Collect unorganised scans and write the concatenated store at the end."""

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        self._scans: list[np.ndarray] = []

    def append(self, points: np.ndarray) -> None:
        points = np.asarray(points, dtype=np.float32)
        if points.ndim != 2 or points.shape[1] not in (3, 4):
            raise ValueError(f"scan must be (n, 3) or (n, 4), got {points.shape}")
        if self._scans and points.shape[1] != self._scans[0].shape[1]:
            raise ValueError("all scans of a sequence must have the same number of columns")
        self._scans.append(points)

    def close(self) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        offsets = np.concatenate([[0], np.cumsum([len(s) for s in self._scans])]).astype(np.int64)
        width = self._scans[0].shape[1] if self._scans else 3
        points = np.concatenate(self._scans) if self._scans else np.zeros((0, width), np.float32)
        for name, array in (("points.npy", points), ("offsets.npy", offsets)):
            with atomic_write(self.folder / name) as handle:  # a full disk names the file, leaves no partial one
                np.save(handle, array)
