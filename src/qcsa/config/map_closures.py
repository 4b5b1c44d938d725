"""``map_closures``: MapClosures as a loop-closure engine (issue 34, :mod:`qcsa.admission.map_closures`)."""

from __future__ import annotations

from qcsa.config.base import NonNegativeInt, PositiveFloat, Section


class MapClosuresConfig(Section):
    """MapClosures (PRBonn map-closures 2.2.0) as a loop-closure engine: local maps along the odometry, its
    density-map closures, the inlier threshold of a closure (qcsa.admission.map_closures)."""

    local_map_length_m: PositiveFloat
    density_map_resolution_m: PositiveFloat
    # A closure counts when it has more RANSAC inliers than this (strictly, as the package's pipeline).
    inlier_threshold: NonNegativeInt
