"""``aliasing``: the retrieval-quality measures of the dataset and retrieval tables."""

from __future__ import annotations

from qcsa.config.base import Name, PositiveFloat, Section


class AliasingConfig(Section):
    descriptor: Name
    revisit_radius_m: PositiveFloat
    wrong_far_m: PositiveFloat
