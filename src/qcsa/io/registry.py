"""Which reader reads which real-data source: ``source.kind`` -> reader class.

Adding a dataset is a reader module (a :class:`~qcsa.io.stream.StampedScanReader`
with a ``from_config`` classmethod), one line in :data:`READERS` and its source
section in ``qcsa.config`` (plus a config template in ``config/``).
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Protocol

from qcsa.config import RealSourceConfig
from qcsa.io.helipr import HeliprReader
from qcsa.io.kitti import KittiReader
from qcsa.io.mulran import MulranReader
from qcsa.io.rosbag import RosbagReader
from qcsa.io.sources import source_path
from qcsa.io.stream import StampedScanReader
from qcsa.io.trajectory import Trajectory


class ConfiguredReader(Protocol):
    """A reader class that builds itself from its source section."""

    @classmethod
    def from_config(cls, source: RealSourceConfig, seq: str, odometry: Trajectory | None) -> StampedScanReader:
        """The reader of sequence ``seq`` of ``source``, joined with ``odometry`` (None: scans and stamps only)."""
        ...


READERS: dict[str, type[ConfiguredReader]] = {
    "kitti": KittiReader,
    "mulran": MulranReader,
    "helipr": HeliprReader,
    "rosbag": RosbagReader,
}


def register_reader(kind: str, reader: type[ConfiguredReader]) -> None:
    """Make :func:`open_reader` build sources of ``kind`` with ``reader`` (replacing the reader registered for it)."""
    READERS[kind] = reader


def open_reader(source: RealSourceConfig, seq: str, odometry: Trajectory | None) -> StampedScanReader:
    """The reader of sequence ``seq`` of a configured real-data source, joined with ``odometry`` (or None)."""
    kind = getattr(source, "kind", None)
    if kind not in READERS:
        raise TypeError(f"no reader registered for source kind {kind!r} (registered: {sorted(READERS)})")
    return READERS[kind].from_config(source, seq, odometry)


def source_manifest(source: RealSourceConfig, seq: str) -> str:
    """Short SHA-256 over the path, size and modification time of every raw file of sequence ``seq``.

    The files are the reader's (:meth:`~qcsa.io.stream.StampedScanReader.source_files`) and the
    configured pose files; a missing one enters as missing. A param of the jobs that read the
    source, so replacing or editing any raw file reruns them.
    """
    files = [*open_reader(source, seq, None).source_files()]
    files += [source_path(source, template, seq) for template in source.path_templates().values()]
    digest = hashlib.sha256()
    for path in dict.fromkeys(Path(p) for p in files):
        stat = path.stat() if path.is_file() else None
        digest.update(f"{path}|{stat.st_size}|{stat.st_mtime_ns}\n".encode() if stat else f"{path}|missing\n".encode())
    return digest.hexdigest()[:16]
