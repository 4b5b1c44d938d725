"""``sweeps``: the one-at-a-time sensitivity sweeps of Table III (values of ``qcsa.delta`` and ``qcsa.horizon``)."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from qcsa.config.base import Horizon, Section


class SweepsConfig(Section):
    delta: list[Annotated[float, Field(gt=0, lt=1)]]
    horizon: list[Horizon]
