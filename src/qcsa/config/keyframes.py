"""``keyframes``: motion-based keyframe selection (:mod:`qcsa.io.keyframes`)."""

from __future__ import annotations

from qcsa.config.base import PositiveFloat, Section


class KeyframeConfig(Section):
    min_translation_m: PositiveFloat
    min_rotation_deg: PositiveFloat
