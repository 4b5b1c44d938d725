"""``robust_backends``: the robust-back-end study beside Table I (:mod:`qcsa.pgo.robust_backends`)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, field_validator

from qcsa.config.base import Name, PositiveFloat, PositiveInt, Section

#: Back ends of the robust-back-end study (qcsa.robust_backends), selectable by name.
RobustBackendName = Literal["gaussian", "huber", "cauchy", "dcs", "gnc_tls", "gnc_gm", "pcm"]


class RobustBackendsConfig(Section):
    """The robust-back-end study: policies, back ends and their parameters (see qcsa.robust_backends)."""

    policies: Annotated[list[Name], Field(min_length=1)]
    backends: Annotated[list[RobustBackendName], Field(min_length=1)]
    huber_k: PositiveFloat
    cauchy_k: PositiveFloat
    dcs_phi: PositiveFloat
    inlier_probability: Annotated[float, Field(gt=0, lt=1)]
    gnc_max_iterations: PositiveInt

    @field_validator("policies", "backends")
    @classmethod
    def _unique(cls, names: list[str]) -> list[str]:
        if len(set(names)) != len(names):
            raise ValueError("names must be unique")
        return names
