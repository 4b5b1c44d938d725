"""Factor quality on hand-made factor rows: each row is built to fall in one class."""

import numpy as np
import pandas as pd

from qcsa.metrics.factor_quality import correct_measurement, false_factor_kinds, harmful


def _rows(rows):
    columns = ["ref_x", "ref_y", "ref_yaw", "error_m", "error_deg", "reference_positive"]
    return pd.DataFrame(rows, columns=columns)


FACTORS = _rows(
    [
        (0.1, 0.0, 0.0, 0.05, 1.0, True),  # a true factor, well measured
        (0.2, 0.1, np.pi, 0.10, 2.0, False),  # same place, driven the other way, correctly registered
        (1.5, 0.0, 0.1, 0.20, 1.0, False),  # 1.5 m along the aisle, correctly registered
        (2.02, 0.0, 0.0, 2.02, 0.5, False),  # one aisle pitch off, registered as if the same place
        (0.3, 0.0, 0.0, 0.60, 3.0, False),  # same place but the measurement is off by 0.6 m
        (0.1, 0.0, 0.0, 0.05, 10.0, True),  # true, rotation off by exactly the harmful threshold
    ]
)


def test_correct_measurement_uses_the_loop_tolerance_bounds():
    assert correct_measurement(FACTORS, 0.5, 12.0).tolist() == [True, True, True, False, False, True]
    # the rotation bound is inclusive, the translation bound exclusive (as the reference-loop rule)
    edge = _rows([(0, 0, 0, 0.5, 1.0, True), (0, 0, 0, 0.1, 12.0, True)])
    assert correct_measurement(edge, 0.5, 12.0).tolist() == [False, True]


def test_harmful_is_at_least_either_threshold():
    assert harmful(FACTORS, 1.0, 10.0).tolist() == [False, False, False, True, False, True]


def test_false_factor_kinds():
    kinds = false_factor_kinds(FACTORS, loop_max_distance_m=0.5, loop_max_rotation_deg=12.0, near_miss_m=2.0)
    assert kinds.tolist() == ["", "reverse_revisit", "near_miss", "wrong", "wrong", ""]


def test_heading_is_wrapped_before_the_rotation_rule():
    # yaw 2*pi - 0.01 is 0.01 rad from the same heading: a near miss at 0.3 m, not a reverse revisit
    rows = _rows([(0.3, 0.0, 2 * np.pi - 0.01, 0.1, 1.0, False)])
    kinds = false_factor_kinds(rows, loop_max_distance_m=0.5, loop_max_rotation_deg=12.0, near_miss_m=2.0)
    assert kinds.tolist() == ["near_miss"]
