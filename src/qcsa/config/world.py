"""``simulation.world``: the embedded library world of :mod:`qcsa.sim.world` (metres), what changes between
recording days and what moves."""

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


class PassChangesConfig(Section):
    """Books and objects that differ between sequences (drawn from the route seed; all 0 = a static world)."""

    p_run_removed: Probability
    p_run_moved: Probability
    run_move_m: NonNegativeFloat
    p_object_moved: Probability


class DynamicObjectsConfig(Section):
    """People and carts beside the drive lanes, redrawn every ``epoch_s`` of a sequence (0 people, 0 carts = none)."""

    n_people: NonNegativeInt
    person_length_m: PositiveRange
    person_width_m: PositiveRange
    person_height_m: PositiveRange
    n_carts: NonNegativeInt
    cart_length_m: PositiveRange
    cart_width_m: PositiveRange
    cart_height_m: PositiveRange
    lane_gap_m: PositiveRange
    epoch_s: PositiveFloat

    @model_validator(mode="after")
    def _ranges(self) -> "DynamicObjectsConfig":
        check_ordered_ranges(self, ("person_length_m", "person_width_m", "person_height_m", "cart_length_m",
                                    "cart_width_m", "cart_height_m", "lane_gap_m"))  # fmt: skip
        return self


class WorldConfig(Section):
    seed: int
    n_rows: Annotated[int, Field(ge=2)]
    bays_per_segment: Annotated[list[PositiveInt], Field(min_length=1)]
    bay_width_m: PositiveFloat
    aisle_width_m: PositiveFloat
    cross_corridor_m: PositiveFloat
    perimeter_m: PositiveFloat
    unit_height_m: PositiveFloat
    shelf_levels: PositiveInt
    shelf_depth_m: PositiveFloat
    back_panel_m: PositiveFloat
    member_thickness_m: PositiveFloat
    ceiling_m: PositiveFloat
    n_book_templates: PositiveInt
    book_width_m: PositiveRange
    book_height_fraction: Annotated[list[Probability], Field(min_length=2, max_length=2)]
    book_run_length: Annotated[list[PositiveInt], Field(min_length=2, max_length=2)]
    book_height_jitter: Probability
    book_depth_m: PositiveRange
    p_book_missing: Probability
    p_gap_run: Probability
    gap_run_m: PositiveRange
    book_setback_m: NonNegativeFloat
    p_unit_tall: Probability
    unit_height_jitter_m: NonNegativeFloat
    drive_clearance_m: PositiveFloat
    n_objects: NonNegativeInt
    object_footprint_m: PositiveRange
    object_height_m: PositiveRange
    n_landmarks: NonNegativeInt
    landmark_footprint_m: PositiveRange
    landmark_height_m: PositiveRange
    top_items_per_row: NonNegativeInt
    top_item_size_m: PositiveRange
    wall_features: NonNegativeInt
    wall_feature_length_m: PositiveRange
    wall_feature_depth_m: PositiveRange
    wall_feature_height_m: PositiveRange
    n_ceiling_fixtures: NonNegativeInt
    ceiling_fixture_length_m: PositiveRange
    ceiling_fixture_width_m: PositiveRange
    ceiling_fixture_drop_m: PositiveRange
    changes: PassChangesConfig
    dynamic: DynamicObjectsConfig

    @model_validator(mode="after")
    def _geometry(self) -> "WorldConfig":
        ranges = (
            "book_width_m", "book_height_fraction", "book_run_length", "book_depth_m", "gap_run_m",
            "object_footprint_m", "object_height_m", "landmark_footprint_m", "landmark_height_m", "top_item_size_m",
            "wall_feature_length_m", "wall_feature_depth_m", "wall_feature_height_m",
            "ceiling_fixture_length_m", "ceiling_fixture_width_m", "ceiling_fixture_drop_m",
        )
        check_ordered_ranges(self, ranges)
        if self.unit_height_jitter_m >= self.unit_height_m:
            raise ValueError("unit_height_jitter_m must be below unit_height_m")
        tallest = self.unit_height_m + self.unit_height_jitter_m + self.top_item_size_m[1]
        if tallest >= self.ceiling_m:
            raise ValueError("unit_height_m + unit_height_jitter_m + top item height must stay below ceiling_m")
        if tallest + self.ceiling_fixture_drop_m[1] > self.ceiling_m:
            raise ValueError(
                "ceiling_fixture_drop_m[1] must leave the tallest unit plus top item below the fixtures (ceiling_m)"
            )
        tallest_item = max(
            self.landmark_height_m[1], self.object_height_m[1], self.wall_feature_height_m[1],
            self.dynamic.person_height_m[1], self.dynamic.cart_height_m[1],
        )
        if tallest_item >= self.ceiling_m:
            raise ValueError("landmark, object, wall-feature, person and cart heights must stay below ceiling_m")
        if self.book_depth_m[0] + self.book_setback_m > self.shelf_depth_m:
            raise ValueError("book_depth_m[0] + book_setback_m must fit in shelf_depth_m")
        if self.book_width_m[1] > self.bay_width_m - self.member_thickness_m:
            raise ValueError("book_width_m[1] must fit in a bay (bay_width_m - member_thickness_m)")
        if (self.unit_height_m - self.unit_height_jitter_m) / self.shelf_levels <= 2 * self.member_thickness_m:
            raise ValueError("shelf levels too dense for the lowest unit height and member_thickness_m")
        return self
