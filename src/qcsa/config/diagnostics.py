"""``diagnostics``: thresholds of the diagnostics beside the paper's metrics."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from qcsa.config.base import PositiveFloat, PositiveInt, Section


class DiagnosticsConfig(Section):
    """Thresholds of the diagnostics beside the paper's metrics (harmful factors, funnel, ATE attribution)."""

    harmful_error_m: PositiveFloat
    harmful_error_deg: PositiveFloat
    near_miss_m: PositiveFloat
    removal_counts: Annotated[list[PositiveInt], Field(min_length=1)]
    converged_max_evaluations: PositiveInt
