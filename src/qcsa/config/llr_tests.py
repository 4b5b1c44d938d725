"""``llr_tests``: the LLR ablation stages of Table V (Wald boundaries, pair quantile, generic-null sample)."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field, model_validator

from qcsa.config.base import NonNegativeInt, PositiveInt, Section


class LlrTestConfig(Section):
    accept_llr: float
    reject_llr: float
    pair_quantile_gamma: Annotated[float, Field(gt=0, lt=1)]
    generic_null_max_samples: PositiveInt
    seed: NonNegativeInt

    @model_validator(mode="after")
    def _boundaries(self) -> "LlrTestConfig":
        if not self.reject_llr < 0 < self.accept_llr:
            raise ValueError("llr_tests needs reject_llr < 0 < accept_llr")
        return self
