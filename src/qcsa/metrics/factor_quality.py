"""Per-factor quality from a factor table's reference columns (see :mod:`qcsa.admission.factors`).

The paper labels a factor by its motion-cluster pair only. What a factor does to the graph depends on its
measurement, so each factor is also judged by ``error_m`` / ``error_deg`` (the G-ICP measurement against the
reference relative pose) and by where its two keyframes really are (``ref_x``, ``ref_y``, ``ref_yaw``: the
reference pose of t in the frame of q, metres and radians):

* a measurement is *correct* when it lies within the tolerance that defines a reference loop: translation
  error below ``loop_max_distance_m`` and rotation error at most ``loop_max_rotation_deg`` (the same rule as
  the W.meas. column of Table I);
* a factor is *harmful* when its measurement is off by at least ``harmful_error_m`` or at least
  ``harmful_error_deg`` (config ``diagnostics``): the error a graph cannot absorb as noise;
* a false factor (reference-negative cluster pair) falls in one of three kinds, tested in this order:
  ``reverse_revisit`` (correct measurement, keyframes closer than the loop distance but headings more than
  the loop rotation apart: a revisit driven the other way, false only by the rotation rule), ``near_miss``
  (correct measurement, keyframes within ``near_miss_m``), ``wrong`` (any other: a wrong place or a wrong
  measurement). The heading difference is the planar reference yaw; for ground robots it equals the SO(3)
  angle the labels use up to roll and pitch.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

FALSE_FACTOR_KINDS = ("reverse_revisit", "near_miss", "wrong")


def correct_measurement(factors: pd.DataFrame, max_error_m: float, max_error_deg: float) -> np.ndarray:
    """(F,) bool: measurement error below ``max_error_m`` (m) and at most ``max_error_deg`` (deg)."""
    return ((factors["error_m"] < max_error_m) & (factors["error_deg"] <= max_error_deg)).to_numpy(dtype=bool)


def harmful(factors: pd.DataFrame, harmful_error_m: float, harmful_error_deg: float) -> np.ndarray:
    """(F,) bool: measurement error at least ``harmful_error_m`` (m) or at least ``harmful_error_deg`` (deg)."""
    return ((factors["error_m"] >= harmful_error_m) | (factors["error_deg"] >= harmful_error_deg)).to_numpy(
        dtype=bool
    )


def false_factor_kinds(
    factors: pd.DataFrame, *, loop_max_distance_m: float, loop_max_rotation_deg: float, near_miss_m: float
) -> np.ndarray:
    """(F,) object array: a kind of FALSE_FACTOR_KINDS for each reference-negative factor, "" for true ones."""
    correct = correct_measurement(factors, loop_max_distance_m, loop_max_rotation_deg)
    distance = np.hypot(factors["ref_x"].to_numpy(dtype=np.float64), factors["ref_y"].to_numpy(dtype=np.float64))
    yaw = np.angle(np.exp(1j * factors["ref_yaw"].to_numpy(dtype=np.float64)))
    heading_apart = np.degrees(np.abs(yaw)) > loop_max_rotation_deg
    kinds = np.full(len(factors), "wrong", dtype=object)
    kinds[correct & (distance < near_miss_m)] = "near_miss"
    kinds[correct & (distance < loop_max_distance_m) & heading_apart] = "reverse_revisit"
    kinds[factors["reference_positive"].to_numpy(dtype=bool)] = ""
    return kinds
