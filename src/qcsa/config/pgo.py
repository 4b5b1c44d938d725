"""``pgo``: the SE(2) pose graph, its odometry and loop sigmas and the optimiser budget."""

from __future__ import annotations

from qcsa.config.base import PositiveInt, PositiveRange, Section


class PgoConfig(Section):
    odometry_sigma: PositiveRange
    loop_sigma: PositiveRange
    max_evaluations: PositiveInt
