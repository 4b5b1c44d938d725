"""``seqslam``: the SeqSLAM baseline of Table IV (:mod:`qcsa.admission.seqslam`)."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field, model_validator

from qcsa.config.base import NonNegativeInt, PositiveFloat, Section


class SeqSlamConfig(Section):
    sequence_length: Annotated[int, Field(ge=2)]
    contrast_window: Annotated[int, Field(ge=2)]
    v_min: PositiveFloat
    v_max: PositiveFloat
    uniqueness_window: NonNegativeInt

    @model_validator(mode="after")
    def _velocities(self) -> "SeqSlamConfig":
        if self.v_min > self.v_max:
            raise ValueError("v_min must be at most v_max")
        return self
