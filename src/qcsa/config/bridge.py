"""``transfer.world``, ``transfer.drive``, ``transfer.routes``: the simulated bridge of :mod:`qcsa.sim.bridge`
(metres), how its routes are driven, and each route; also the outdoor worlds and drives of ``weights_training``.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field, model_validator

from qcsa.config.base import (
    NonNegativeFloat,
    NonNegativeInt,
    PositiveFloat,
    PositiveInt,
    PositiveRange,
    Probability,
    Section,
    check_ordered_ranges,
)


class BridgeWorldConfig(Section):
    """The bridge world of :mod:`qcsa.sim.bridge` (metres)."""

    seed: int
    length_m: PositiveFloat
    span_length_m: PositiveFloat
    expansion_gap_m: PositiveFloat
    deck_thickness_m: PositiveFloat
    clearance_m: PositiveFloat
    lanes_per_direction: PositiveInt
    lane_width_m: PositiveFloat
    median_width_m: PositiveFloat
    median_height_m: PositiveFloat
    shoulder_width_m: PositiveFloat
    sidewalk_width_m: PositiveFloat
    curb_height_m: PositiveFloat
    guard_rail_height_m: PositiveFloat
    guard_post_spacing_m: PositiveFloat
    railing_height_m: PositiveFloat
    railing_post_spacing_m: PositiveFloat
    pillar_size_m: PositiveRange
    pillar_height_m: PositiveFloat
    pier_column_m: PositiveFloat
    lamps_per_span: NonNegativeInt
    lamp_height_m: PositiveFloat
    lamp_arm_m: PositiveFloat
    p_lamp_missing: Probability
    n_signs: NonNegativeInt
    sign_height_m: PositiveRange
    sign_width_m: PositiveRange
    n_gantries: NonNegativeInt
    gantry_height_m: PositiveFloat
    n_landmarks: NonNegativeInt
    landmark_length_m: PositiveRange
    landmark_height_m: PositiveRange
    # The deck is continuous over this many spans: expansion joints only at every joint_every_spans-th pier.
    joint_every_spans: PositiveInt
    # The bridge's surroundings (qcsa.sim.bridge_surroundings): approach embankments, banks, bank piers and
    # screens, buildings and street trees. 0 switches an element off.
    approach_m: PositiveFloat
    bank_length_m: NonNegativeFloat
    bank_pier_wall_m: NonNegativeFloat
    screen_height_m: NonNegativeFloat
    n_buildings: NonNegativeInt
    building_height_m: PositiveRange
    building_length_m: PositiveRange
    building_depth_m: PositiveRange
    building_setback_m: NonNegativeFloat
    building_zone_m: PositiveFloat
    tree_spacing_m: NonNegativeFloat
    tree_height_m: PositiveRange
    tree_crown_m: PositiveRange

    @model_validator(mode="after")
    def _geometry(self) -> "BridgeWorldConfig":
        check_ordered_ranges(self, ("sign_height_m", "sign_width_m", "landmark_length_m", "landmark_height_m",
                                    "building_height_m", "building_length_m", "building_depth_m", "tree_height_m",
                                    "tree_crown_m"))  # fmt: skip
        if self.length_m < 2 * self.span_length_m - 1e-6:
            raise ValueError("length_m must be at least 2 x span_length_m (a remainder makes two shorter end spans)")
        if max(self.expansion_gap_m, self.pillar_size_m[0], self.railing_post_spacing_m, self.guard_post_spacing_m) \
                >= self.span_length_m:
            raise ValueError("expansion_gap_m, pillar_size_m[0] and the post spacings must be below span_length_m")
        if self.pillar_size_m[1] >= self.sidewalk_width_m:
            raise ValueError("pillar_size_m[1] must be below sidewalk_width_m (pillars stand at the railing)")
        return self

    @property
    def carriageway_m(self) -> tuple[float, float]:
        """|y| range of the lanes of one direction: from the median edge to the shoulder, metres."""
        inner = self.median_width_m / 2
        return inner, inner + self.lanes_per_direction * self.lane_width_m


class BridgeDriveConfig(Section):
    """How the transfer routes are driven and what traffic they meet (shared by every route)."""

    sample_spacing_m: PositiveFloat
    lateral_wander_sigma_m: NonNegativeFloat
    lateral_wander_correlation_m: PositiveFloat
    speed_correlation_m: PositiveFloat
    car_size_m: Annotated[list[PositiveFloat], Field(min_length=3, max_length=3)]
    truck_size_m: Annotated[list[PositiveFloat], Field(min_length=3, max_length=3)]
    truck_fraction: Probability
    vehicle_size_jitter: Annotated[float, Field(ge=0, lt=1)]
    vehicle_gap_m: PositiveFloat


class TransferRouteSpec(Section):
    """One transfer sequence: its seed (route, traffic, odometry, scans), lane, start, length and speed."""

    seed: int
    lane_offset_m: float
    start_m: NonNegativeFloat
    length_m: PositiveFloat
    speed_mps: PositiveFloat
    speed_variation: Annotated[float, Field(ge=0, lt=1)]
    vehicles: NonNegativeInt
    parked_vehicles: NonNegativeInt


def check_route_on_bridge(world: BridgeWorldConfig, spec: TransferRouteSpec, where: str) -> None:
    """ValueError (naming ``where``) unless the route stays on the bridge and on the +x carriageway."""
    inner, outer = world.carriageway_m
    if spec.start_m + spec.length_m > world.length_m:
        raise ValueError(f"{where}: start_m + length_m must stay on the bridge (world.length_m)")
    if not inner < -spec.lane_offset_m < outer:
        raise ValueError(f"{where}: lane_offset_m must lie on the +x carriageway, between {-outer} and {-inner}")
