"""``source``: where the evaluation sequences come from, the embedded library world or a real-data reader.

Each real-data kind names a reader in :mod:`qcsa.io.registry` and a config template
(:data:`qcsa.config.base.SOURCE_TEMPLATES`). ``transfer.source`` (:mod:`qcsa.config.transfer`) reuses these
sections without ``odometry``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

from pydantic import AfterValidator, Field, model_validator

from qcsa.config.base import NonNegativeFloat, PositiveFloat, Probability, Section


class SimulatedSourceConfig(Section):
    """The embedded library world of ``simulation:``."""

    kind: Literal["simulated"]


def _path_template(template: str) -> str:
    """A path with at most the placeholder ``{seq}`` (the sequence name)."""
    try:
        template.format(seq="seq")
    except (KeyError, IndexError, ValueError) as exc:
        raise ValueError(f"path template {template!r} may only contain the placeholder {{seq}} ({exc})") from None
    return template


PathTemplate = Annotated[str, AfterValidator(_path_template)]


class SourceKissIcpConfig(Section):
    voxel_size_m: PositiveFloat
    max_range_m: PositiveFloat
    min_range_m: NonNegativeFloat

    @model_validator(mode="after")
    def _ranges(self) -> "SourceKissIcpConfig":
        if self.min_range_m >= self.max_range_m:
            raise ValueError("min_range_m must be below max_range_m")
        return self


class SourceOdometryConfig(Section):
    """Odometry of real data: a pose file per sequence, or KISS-ICP on every scan of the stream."""

    kind: Literal["file", "kiss_icp"]
    file: PathTemplate
    format: Literal["tum", "kitti"]
    kiss_icp: SourceKissIcpConfig

    @model_validator(mode="after")
    def _file(self) -> "SourceOdometryConfig":
        if self.kind == "file" and not self.file:
            raise ValueError("odometry kind 'file' needs a file (path template with {seq})")
        return self


class PoseFileConfig(Section):
    file: Annotated[PathTemplate, Field(min_length=1)]
    format: Literal["tum", "kitti"]


def _existing_folder(root: str) -> str:
    """A dataset root that is an existing folder (a relative one is resolved against the working directory)."""
    if not Path(root).is_dir():
        raise ValueError(f"no such dataset folder (working directory {Path.cwd()})")
    return root


class RealSourceConfig(Section):
    """Fields every real-data source has; relative paths are resolved against ``root``, an existing folder."""

    root: Annotated[str, Field(min_length=1), AfterValidator(_existing_folder)]
    odometry: SourceOdometryConfig
    interpolation_tolerance_s: PositiveFloat
    scan_voxel_m: NonNegativeFloat
    # Share of a sequence's scans the import may skip (half-written scan files, scans in a gap of the reference or
    # odometry wider than the tolerance) before it stops with an error; 0 = none.
    max_skipped_fraction: Probability

    def path_templates(self) -> dict[str, str]:
        """Config key -> path template of every per-sequence file this source reads."""
        return {"odometry.file": self.odometry.file} if self.odometry.kind == "file" else {}


class KittiSourceConfig(RealSourceConfig):
    kind: Literal["kitti"]
    # Raise every point's elevation by KITTI's vertical-angle offset (0.205 deg), as KISS-ICP does (qcsa.io.kitti).
    vertical_angle_correction: bool


class MulranSourceConfig(RealSourceConfig):
    kind: Literal["mulran"]
    base_to_lidar: Annotated[list[float], Field(min_length=6, max_length=6)]


class HeliprSourceConfig(RealSourceConfig):
    kind: Literal["helipr"]
    sensor: Literal["Ouster", "Velodyne", "Avia", "Aeva"]


class RosbagSourceConfig(RealSourceConfig):
    kind: Literal["rosbag"]
    bag: Annotated[PathTemplate, Field(min_length=1)]
    topic: Annotated[str, Field(min_length=1)]
    stamp: Literal["header", "bag"]
    reference: PoseFileConfig

    def path_templates(self) -> dict[str, str]:
        return {"bag": self.bag, "reference.file": self.reference.file, **super().path_templates()}


SourceConfig = Annotated[
    SimulatedSourceConfig | KittiSourceConfig | MulranSourceConfig | HeliprSourceConfig | RosbagSourceConfig,
    Field(discriminator="kind"),
]
