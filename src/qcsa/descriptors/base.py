"""The interface every descriptor family implements, and input checks shared by the families."""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from collections.abc import Iterable

import numpy as np


class Descriptor(ABC):
    """Turns one scan into an array and scores queries against a database.

    Scores are "lower is better" (a family whose native output is a similarity
    converts it inside its own module). Families that estimate the relative yaw
    (column shift, phase) return it; others return NaN yaw.
    """

    #: The family's name in the tables (None: tables print its config name).
    label: str | None = None

    @abstractmethod
    def compute(self, points: np.ndarray) -> np.ndarray:
        """Descriptor of one (n, 3) sensor-frame scan in metres."""

    @abstractmethod
    def distances(self, queries: np.ndarray, database: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(Q, D) scores and (Q, D) yaw estimates (radians) for stacked descriptors.

        The yaw is the rotation that takes a database scan's frame onto the
        query's: rotating the database scan by it about +z aligns it with the query.
        """

    def compute_all(self, scans: Iterable[np.ndarray]) -> tuple[np.ndarray, float]:
        """Stacked descriptors of the scans (in order) and the seconds spent in :meth:`compute`.

        ``scans`` may load lazily; loading time is not counted. Every scan must
        give a descriptor of the same shape and dtype.
        """
        results, seconds = [], 0.0
        for k, points in enumerate(scans):
            start = time.perf_counter()
            result = np.asarray(self.compute(points))
            seconds += time.perf_counter() - start
            if results and (result.shape != results[0].shape or result.dtype != results[0].dtype):
                raise ValueError(
                    f"{type(self).__name__}: descriptor of scan {k} is {result.dtype} {result.shape}, "
                    f"scan 0 gave {results[0].dtype} {results[0].shape}"
                )
            results.append(result)
        if not results:
            raise ValueError(f"{type(self).__name__}: no scans to describe")
        return np.stack(results), seconds


def require_finite(descriptors: np.ndarray, family: str, sequence: str) -> np.ndarray:
    """``descriptors`` (N, ...) stacked per scan, unchanged; ValueError naming the first scan with NaN or inf.

    A non-finite descriptor would poison every score it enters, so extraction
    stops at it instead of storing it and letting ``distances()`` fail later.
    """
    descriptors = np.asarray(descriptors)
    if descriptors.dtype.kind in "fc":
        bad = ~np.isfinite(descriptors.reshape(len(descriptors), -1)).all(axis=1)
        if bad.any():
            scans = np.flatnonzero(bad)
            raise ValueError(
                f"descriptor {family!r}, sequence {sequence!r}: compute() returned NaN or infinite values for "
                f"{len(scans)} of {len(descriptors)} scans, first at scan index {scans[0]}"
            )
    return descriptors


def as_points(points: np.ndarray) -> np.ndarray:
    """A scan as float64 (n, 3) x, y, z in metres (a 4th intensity column is dropped).

    Raises ValueError for any other shape or for non-finite coordinates.
    """
    points = np.asarray(points)
    if points.ndim != 2 or points.shape[1] not in (3, 4):
        raise ValueError(f"a scan must be an (n, 3) or (n, 4) array of points, got shape {points.shape}")
    xyz = points[:, :3].astype(np.float64)
    if not np.isfinite(xyz).all():
        raise ValueError("a scan must not contain NaN or infinite coordinates")
    return xyz


def check_stack(descriptors: np.ndarray, item_shape: tuple[int, ...], owner: str) -> np.ndarray:
    """``descriptors`` as an array of shape (N, *item_shape); ValueError naming ``owner`` otherwise."""
    descriptors = np.asarray(descriptors)
    if descriptors.ndim != len(item_shape) + 1 or descriptors.shape[1:] != tuple(item_shape):
        expected = ", ".join(str(n) for n in ("N", *item_shape))
        raise ValueError(f"{owner}: expected stacked descriptors of shape ({expected}), got {descriptors.shape}")
    return descriptors
