"""``qcsa``: QCSA's operating point (delta, horizon, directions, LLR clipping, representatives, suppression, KDE)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, field_validator

from qcsa.config.base import Horizon, NonNegativeInt, Section


class QcsaConfig(Section):
    delta: Annotated[float, Field(gt=0, lt=1)]
    horizon: Horizon
    directions: Annotated[list[Literal[1, -1]], Field(min_length=1)]
    llr_clip: Annotated[list[float], Field(min_length=2, max_length=2)]
    representatives: Annotated[list[Literal["first", "middle", "last"]], Field(min_length=1)]
    suppression_frames: NonNegativeInt
    kde_grid_points: Annotated[int, Field(ge=16)]
    kde_min_samples: Annotated[int, Field(ge=2)]
    kde_min_bandwidth_fraction: Annotated[float, Field(gt=0, lt=1)]

    @field_validator("llr_clip")
    @classmethod
    def _clip(cls, llr_clip: list[float]) -> list[float]:
        if llr_clip[0] >= llr_clip[1]:
            raise ValueError("llr_clip must be [low, high] with low < high")
        return llr_clip
