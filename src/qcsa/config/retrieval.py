"""``retrieval``: the shared front-end, top-M candidates per query and the recent-frame exclusion."""

from __future__ import annotations

from qcsa.config.base import NonNegativeInt, PositiveInt, Section


class RetrievalConfig(Section):
    top_m: PositiveInt
    exclusion_frames: NonNegativeInt
