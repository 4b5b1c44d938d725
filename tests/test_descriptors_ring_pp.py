import numpy as np
import pytest

from qcsa.descriptors.ring_pp import RingPP, point_features
from tests.synthetic_scans import default_params, pillars, rotated

DEFAULTS = default_params("ring_pp")


def ring_pillars(seed: int, n: int = 30) -> np.ndarray:
    return pillars(seed, n, points_per_pillar=100)


def make(**changes) -> RingPP:
    return RingPP(**{**DEFAULTS, **changes})


def test_single_cell_hand_case():
    # 4 x 4 cells of 2 m, projections at 0 and 90 degrees (the stored half of 4 angles).
    ring = make(bev="occupancy", cells=4, angles=4, range_m=4.0, height_offset_m=0.0, voxel_m=0.0)
    descriptor = ring.compute(np.array([[3.0, -1.0, 1.0], [3.5, -0.5, 1.2]]))  # both in cell (row 3, column 1)
    # The cell centre (x, y) = (1.5, -0.5) cells projects onto t = 1.5 (bin 3) at 0 deg and t = -0.5
    # (bin 1) at 90 deg: each projection is a unit impulse, |FFT| = 1 at every frequency; moments 1.5, -0.5.
    expected = np.array([[[1.0, 1.0, 1.0, 1.5], [1.0, 1.0, 1.0, -0.5]]], np.float32)
    np.testing.assert_allclose(descriptor, expected, atol=1e-6)


def test_point_features_of_a_flat_square_grid():
    grid = np.array([[x, y, 0.0] for x in (-1, 0, 1) for y in (-1, 0, 1)], dtype=float)
    features = point_features(grid, neighbours=9)  # every point sees the whole grid
    # Eigenvalues (2/3, 2/3, 0): curvature 0, omnivariance 0, entropy ln 2, 2-D ratio 1, flat heights.
    np.testing.assert_allclose(features, np.tile([0.0, 0.0, np.log(2.0), 1.0, 0.0, 0.0], (9, 1)), atol=1e-12)


@pytest.mark.parametrize("quarter_turns", [1, 2, 3])
def test_quarter_turns_score_zero_with_the_right_yaw(quarter_turns):
    # The BEV grid maps onto itself: the descriptor is exactly the turned one, the half-turn resolved.
    ring = make()
    points = ring_pillars(0)
    angle = quarter_turns * np.pi / 2
    distance, yaw = ring.distances(ring.compute(rotated(points, angle))[None], ring.compute(points)[None])
    assert distance[0, 0] < 1e-5
    assert np.cos(yaw[0, 0] - angle) == pytest.approx(1.0)


@pytest.mark.parametrize("k", [7, 71])
def test_rotated_scan_scores_near_zero_with_the_right_yaw(k):
    ring = make()
    points = ring_pillars(1)
    angle = k * 2 * np.pi / 120
    distance, yaw = ring.distances(ring.compute(rotated(points, angle))[None], ring.compute(points)[None])
    assert distance[0, 0] < 0.01  # the BEV cells do not turn with the scan, so only close to 0
    assert np.cos(yaw[0, 0] - angle) > np.cos(2 * np.pi / 120) - 1e-9  # within one angle step


@pytest.mark.parametrize("bev", ["features", "occupancy"])
def test_batched_distances_equal_the_pairwise_function(bev):
    ring = make(bev=bev)
    scans = [ring_pillars(seed) for seed in range(4)]
    scans += [rotated(ring_pillars(0), 2.2), ring_pillars(1) + [0.5, -0.3, 0.0]]
    descriptors = np.stack([ring.compute(p) for p in scans])
    distance, yaw = ring.distances(descriptors, descriptors[::-1])
    for i, j in np.random.default_rng(5).integers(0, len(scans), (20, 2)):
        expected, expected_yaw = ring.pair_distance(descriptors[i], descriptors[::-1][j])
        assert distance[i, j] == pytest.approx(expected, abs=1e-5)
        assert yaw[i, j] == pytest.approx(expected_yaw, abs=1e-9)


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match="must be below max_height_m"):
        make(ground_m=3.0)
    with pytest.raises(ValueError, match="multiple of 2"):
        make(angles=121)
