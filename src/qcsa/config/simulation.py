"""``simulation``: the embedded dataset, its library world (:mod:`qcsa.config.world`), the simulated LiDAR,
the route generator and routes, and the simulated odometry."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from qcsa.config.base import (
    Name,
    NonNegativeFloat,
    PositiveFloat,
    PositiveInt,
    PositiveRange,
    Probability,
    Section,
    check_ordered_ranges,
)
from qcsa.config.world import WorldConfig


class LidarConfig(Section):
    beams: PositiveInt
    columns: PositiveInt
    vertical_fov_deg: Annotated[list[float], Field(min_length=2, max_length=2)]
    min_range_m: PositiveFloat
    max_range_m: PositiveFloat
    range_noise_m: NonNegativeFloat
    dropout_rate: Probability
    mount_height_m: PositiveFloat

    @model_validator(mode="after")
    def _ranges(self) -> "LidarConfig":
        low, high = self.vertical_fov_deg
        if not -90.0 <= low < high <= 90.0:
            raise ValueError("vertical_fov_deg must be [low, high] with -90 <= low < high <= 90")
        if self.min_range_m >= self.max_range_m:
            raise ValueError("min_range_m must be below max_range_m")
        return self


class RouteSpec(Section):
    seed: int
    length_m: PositiveFloat


class RouteConfig(Section):
    speed_mps: PositiveFloat
    speed_variation: Annotated[float, Field(ge=0, lt=1)]
    speed_correlation_m: PositiveFloat
    sample_spacing_m: PositiveFloat
    corner_smoothing_m: PositiveFloat
    lateral_offset_sigma_m: NonNegativeFloat
    lateral_offset_correlation_m: PositiveFloat
    heading_jitter_sigma_deg: NonNegativeFloat
    heading_jitter_correlation_m: PositiveFloat
    aisle_preference: Probability
    revisit_preference: Probability
    loop_preference: Probability
    loop_laps: PositiveInt
    loop_length_m: PositiveRange

    @model_validator(mode="after")
    def _loop_length(self) -> "RouteConfig":
        check_ordered_ranges(self, ("loop_length_m",))
        return self


class DriftOdometryConfig(Section):
    translation_noise_per_m: NonNegativeFloat
    yaw_noise_deg: NonNegativeFloat
    yaw_bias_deg_per_m: NonNegativeFloat


class KissIcpOdometryConfig(Section):
    frame_spacing_m: PositiveFloat
    max_yaw_step_deg: PositiveFloat
    voxel_size_m: PositiveFloat
    max_range_m: PositiveFloat
    min_range_m: PositiveFloat


class OdometryConfig(Section):
    kind: Literal["drift", "kiss_icp"]
    drift: DriftOdometryConfig
    kiss_icp: KissIcpOdometryConfig


class SimulationConfig(Section):
    world: WorldConfig
    training_world_seed: int
    lidar: LidarConfig
    route: RouteConfig
    routes: dict[Name, RouteSpec]
    odometry: OdometryConfig
