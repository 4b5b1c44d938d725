"""Motion-based keyframe selection, and the number of keyframes an evaluation sequence needs."""

from __future__ import annotations

import numpy as np

from qcsa.io.errors import SequenceFormatError
from qcsa.poses import rotation_angle_between


def select_keyframes(
    positions: np.ndarray,
    quaternions: np.ndarray,
    min_translation_m: float,
    min_rotation_deg: float,
) -> np.ndarray:
    """Indices of the frames kept as keyframes.

    The first frame is a keyframe; a later frame becomes one as soon as its
    translation from the last keyframe reaches ``min_translation_m`` (metres,
    3-D) or its SO(3) rotation from it reaches ``min_rotation_deg``.
    ``positions`` is (N, 3), ``quaternions`` (N, 4) in (w, x, y, z) order.
    """
    positions = np.asarray(positions, dtype=np.float64)
    quaternions = np.asarray(quaternions, dtype=np.float64)
    if len(positions) != len(quaternions):
        raise ValueError("positions and quaternions must have the same length")
    if len(positions) == 0:
        return np.zeros(0, dtype=np.int64)
    min_rotation = np.deg2rad(min_rotation_deg)
    keep = [0]
    last = 0
    # Sequential by nature (each decision depends on the previous keyframe), O(N).
    for i in range(1, len(positions)):
        moved = np.linalg.norm(positions[i] - positions[last]) >= min_translation_m
        turned = rotation_angle_between(quaternions[i], quaternions[last]) >= min_rotation
        if moved or turned:
            keep.append(i)
            last = i
    return np.asarray(keep, dtype=np.int64)


def minimum_keyframes(exclusion_frames: int, horizon_max: int) -> int:
    """Keyframes a sequence needs for one query with a retrievable database keyframe and a full segment.

    A query q has database keyframes t <= q - ``exclusion_frames`` and its segment spans
    q .. q + ``horizon_max`` - 1, so N >= exclusion_frames + horizon_max. ``horizon_max`` is the
    largest ``horizon[1]`` of ``qcsa.horizon`` and ``sweeps.horizon``.
    """
    return exclusion_frames + horizon_max


def require_keyframes(source: str, selected: int, min_keyframes: int) -> None:
    """SequenceFormatError naming ``source`` if its ``selected`` keyframes are fewer than ``min_keyframes``."""
    if selected < min_keyframes:
        raise SequenceFormatError(
            f"{source}: {selected} keyframes, too short for the segment horizon (at least {min_keyframes} = "
            "retrieval.exclusion_frames + the largest horizon[1] of qcsa.horizon and sweeps.horizon needed)"
        )
