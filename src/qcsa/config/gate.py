"""``gate``: the shared G-ICP gate, its backend, acceptance thresholds and registration settings."""

from __future__ import annotations

from typing import Literal

from qcsa.config.base import PositiveFloat, PositiveInt, Probability, Section


class GateConfig(Section):
    backend: Literal["small_gicp", "open3d"]
    fitness_min: Probability
    rmse_max_m: PositiveFloat
    voxel_m: PositiveFloat
    max_correspondence_m: PositiveFloat
    max_iterations: PositiveInt
    # Folder of the gate job's registration cache (relative to results/<dataset>/ unless absolute); None = no cache.
    cache_dir: str | None = "gate_cache"
