import numpy as np
import pytest

from qcsa.descriptors.scan_context_pp import ScanContextPP
from tests.synthetic_scans import default_params, pillars, rotated

DEFAULTS = default_params("scan_context_pp")


def make(**changes) -> ScanContextPP:
    return ScanContextPP(**{**DEFAULTS, **changes})


def test_polar_context_hand_case():
    sc = make(rings=4, sectors=8, max_radius_m=8.0, height_offset_m=1.0, augment=3, shift_m=1.0)
    points = np.array(
        [
            [1.0, 0.5, 0.2],  # r 1.12 -> ring 0; 26.6 deg -> sector 0; height 1.2
            [1.2, 0.4, 0.5],  # same bin, higher: 1.5 wins
            [-0.5, 3.0, 0.0],  # r 3.04 -> ring 1; 99.5 deg -> sector 2; height 1.0
            [-3.0, -2.5, -1.5],  # r 3.91 -> ring 1; 219.8 deg -> sector 4; height -0.5 (kept, as in C++)
            [9.0, 0.0, 1.0],  # beyond the radius: dropped
        ]
    )
    context = sc.compute(points)
    expected = np.zeros((4, 8), np.float32)
    expected[0, 0], expected[1, 2], expected[1, 4] = 1.5, 1.0, -0.5
    assert context.shape == (3, 4, 8)
    np.testing.assert_allclose(context[0], expected, atol=1e-6)
    # Variant 1 is the scan described from the root (0, -1 m): the points seen from there.
    single = make(rings=4, sectors=8, max_radius_m=8.0, height_offset_m=1.0, augment=1)
    np.testing.assert_allclose(context[1], single.compute(points + [0.0, 1.0, 0.0])[0], atol=1e-6)


def test_cartesian_context_hand_case():
    sc = make(
        context="cartesian",
        cart_rows=4,
        cart_cols=4,
        cart_x_max_m=4.0,
        cart_y_max_m=4.0,
        height_offset_m=1.0,
        augment=2,
    )
    context = sc.compute(np.array([[3.0, -1.0, 0.5], [-5.0, 0.0, 0.0]]))  # 2 m cells; the second point is outside
    expected = np.zeros((2, 4, 4), np.float32)
    expected[0, 3, 1] = 1.5  # x 3 -> row 3, y -1 -> column 1
    expected[1, 0, 2] = 1.5  # the scan rotated by 180 degrees: (-3, 1)
    np.testing.assert_allclose(context, expected)


def test_distance_hand_case():
    # Columns of two 2-ring, 4-sector contexts (written column by column).
    query = np.array([[1, 0], [1, 1], [0, 0], [0, 2]], np.float32).T[None, None]
    candidate = np.array([[1, 0], [0, 1], [3, 1], [0, 0]], np.float32).T[None, None]
    exhaustive = make(rings=2, sectors=4, search_ratio=1.0)
    distance, yaw = exhaustive.distances(query, candidate)
    # Best shift 2: cos(q0, c2) = 3 / sqrt(10), cos(q3, c1) = 1; the other columns are empty in one context.
    assert distance[0, 0] == pytest.approx(1 - (3 / np.sqrt(10) + 1) / 2, abs=1e-6)
    assert yaw[0, 0] == pytest.approx(-np.pi)
    # Window 0: only the sector-key alignment (column means [.5, 1, 0, 1] vs [.5, .5, 2, 0] -> shift 1).
    aligned = make(rings=2, sectors=4, search_ratio=0.1)
    distance, yaw = aligned.distances(query, candidate)
    # Shift 1: cos(q0, c1) = 0, cos(q1, c2) = 4 / sqrt(20), cos(q3, c0) = 0.
    assert distance[0, 0] == pytest.approx(1 - (4 / np.sqrt(20)) / 3, abs=1e-6)
    assert yaw[0, 0] == pytest.approx(-np.pi / 2)


@pytest.mark.parametrize("k", [1, 7, 30, 59])
def test_rotated_scan_scores_zero_with_the_right_yaw(k):
    sc = make()
    points = pillars(0)
    distance, yaw = sc.distances(sc.compute(rotated(points, k * 2 * np.pi / 60))[None], sc.compute(points)[None])
    assert distance[0, 0] < 1e-5
    assert np.cos(yaw[0, 0] - k * 2 * np.pi / 60) == pytest.approx(1.0)


def test_archive_augmentation_matches_a_moved_sensor():
    points = pillars(1)
    moved = points + [0.0, 2.0, 0.0]  # the same place seen from 2 m to the right (-y) of the database sensor
    plain, augmented = make(search_ratio=1.0), make(search_ratio=1.0, augment=3)
    assert plain.distances(plain.compute(moved)[None], plain.compute(points)[None])[0][0, 0] > 0.05
    assert augmented.distances(augmented.compute(moved)[None], augmented.compute(points)[None])[0][0, 0] < 1e-5


@pytest.mark.parametrize(
    "changes", [{}, {"search_ratio": 1.0, "augment": 3}, {"context": "cartesian", "augment": 2, "search_ratio": 0.3}]
)
def test_batched_distances_equal_the_pairwise_function(changes):
    sc = make(**changes)
    scans = [pillars(seed) for seed in range(5)] + [rotated(pillars(0), 0.9), pillars(1) + [0.5, -0.3, 0.0]]
    descriptors = np.stack([sc.compute(p) for p in scans])
    distance, yaw = sc.distances(descriptors, descriptors[::-1])
    rng = np.random.default_rng(2)
    for i, j in rng.integers(0, len(scans), (20, 2)):
        expected, expected_yaw = sc.pair_distance(descriptors[i], descriptors[::-1][j])
        assert distance[i, j] == pytest.approx(expected, abs=1e-5)
        assert yaw[i, j] == pytest.approx(expected_yaw, abs=1e-9)


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="augment must be at most 7"):
        make(augment=8)
    with pytest.raises(ValueError, match="greater than 0"):
        make(rings=0)
    sc = make()
    with pytest.raises(ValueError, match=r"\(n, 3\) or \(n, 4\)"):
        sc.compute(np.zeros((10, 2)))
    with pytest.raises(ValueError, match=r"expected stacked descriptors of shape \(N, 1, 20, 60\)"):
        sc.distances(np.zeros((2, 20, 60)), np.zeros((2, 1, 20, 60)))
