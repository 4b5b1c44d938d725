"""``scores``: how score files are stored (:mod:`qcsa.scores`)."""

from __future__ import annotations

from typing import Literal

from qcsa.config.base import NonNegativeInt, PositiveInt, Section


class ScoresConfig(Section):
    """How score files are stored (``qcsa.scores``): the dense matrices, or only the pairs later stages read."""

    storage: Literal["dense", "paths", "auto"]  # auto: dense up to dense_max_keyframes keyframes, paths above
    dense_max_keyframes: PositiveInt
    null_pairs: PositiveInt  # valid pairs sampled for the generic null of a "paths" file
    seed: NonNegativeInt
