"""``labels``: the reference labels of Sec. IV-B (:mod:`qcsa.labels`)."""

from __future__ import annotations

from qcsa.config.base import NonNegativeFloat, NonNegativeInt, PositiveFloat, PositiveInt, Section


class LabelsConfig(Section):
    loop_max_distance_m: PositiveFloat
    loop_max_rotation_deg: PositiveFloat
    loop_min_time_gap_s: NonNegativeFloat
    loop_min_path_gap_m: NonNegativeFloat
    cluster_size_m: PositiveFloat
    overlap_min_pairs: PositiveInt
    overlap_max_gap: NonNegativeInt
    hard_negative_min_cluster_gap: NonNegativeInt
