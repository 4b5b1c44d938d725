"""The interface every descriptor family implements."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np


class Descriptor(ABC):
    """Turns one scan into an array and scores queries against a database.

    Scores are "lower is better" (a family whose native output is a similarity
    converts it inside its own module). Families that estimate the relative yaw
    (column shift, phase) return it; others return NaN yaw.
    """

    @abstractmethod
    def compute(self, points: np.ndarray) -> np.ndarray:
        """Descriptor of one (n, 3) sensor-frame scan in metres."""

    @abstractmethod
    def distances(self, queries: np.ndarray, database: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(Q, D) scores and (Q, D) yaw estimates (radians) for stacked descriptors.

        The yaw is the rotation that takes a database scan's frame onto the
        query's: rotating the database scan by it about +z aligns it with the query.
        """
