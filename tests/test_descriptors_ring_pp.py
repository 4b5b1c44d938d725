import numpy as np
import pytest

from qcsa.descriptors.ring_pp import (
    RingPP,
    _eigen_ratio_2d,
    _symmetric_eigenvalues,
    nearest_neighbours,
    point_features,
)
from tests.descriptor_reference import reference_descriptors, reference_scan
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


def surface_points(seed: int, n: int = 400) -> np.ndarray:
    """(n, 3) points near a wavy surface in the normalised RING++ coordinates (no equidistant neighbours)."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-0.5, 0.5, (n, 2))
    return np.column_stack([xy, 0.3 + 0.1 * np.sin(6 * xy[:, 0]) * np.cos(4 * xy[:, 1]) + rng.normal(0, 0.01, n)])


def test_nearest_neighbours_equal_brute_force_nearest_first():
    points = surface_points(4)
    distance = np.linalg.norm(points[:, None] - points[None], axis=2)
    expected = np.argsort(distance, axis=1)[:, :30]
    np.testing.assert_array_equal(nearest_neighbours(points, 30), expected)


def test_point_features_equal_a_per_point_reference():
    # Brute-force neighbours, numpy's population covariance and LAPACK eigenvalues, point by point.
    points, k = surface_points(5, 300), 30
    distance = np.linalg.norm(points[:, None] - points[None], axis=2)
    expected = []
    for row in distance:
        hood = points[np.argsort(row)[:k]]
        covariance = np.cov(hood.T, bias=True)
        eigen = np.linalg.eigvalsh(covariance)[::-1].clip(min=0.0)
        share = eigen / eigen.sum()
        planar = np.linalg.eigvalsh(covariance[:2, :2])
        expected.append(
            [
                share[2],
                np.cbrt(eigen.prod()) / eigen.sum(),
                -(share * np.log(share)).sum(),
                planar[0] / planar[1],
                np.ptp(hood[:, 2]),
                hood[:, 2].var(),
            ]
        )
    np.testing.assert_allclose(point_features(points, k), expected, rtol=1e-9, atol=1e-15)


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


@pytest.mark.parametrize(
    ("key", "changes", "scans"),
    [
        ("ring_features", {}, ["real", 0, 1]),
        ("ring_occupancy", {"bev": "occupancy"}, ["real", 0, 1]),
        ("ring_no_voxel", {"voxel_m": 0.0}, [0, 1]),
    ],
)
def test_descriptors_equal_the_reference_implementation(key, changes, scans):
    # tests/data/descriptor_reference.npz: descriptors of the implementation before the vectorised
    # rewrite (LAPACK eigenvalues, dense BEV, full Radon operator) at 40 cells and 20 angles.
    ring = make(cells=40, angles=20, **changes)
    points = [reference_scan() if scan == "real" else ring_pillars(scan) for scan in scans]
    expected = reference_descriptors()[key]
    descriptors = np.stack([ring.compute(p) for p in points])
    np.testing.assert_allclose(descriptors, expected, rtol=1e-5, atol=1e-6 * np.abs(expected).max())


def test_closed_form_eigenvalues_match_lapack():
    rng = np.random.default_rng(3)
    factors = rng.normal(size=(500, 3, 3)) * rng.uniform(1e-4, 1.0, (500, 1, 3))
    matrices = factors @ factors.transpose(0, 2, 1)
    rotation = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    # Degenerate spectra: a plane (0 smallest), a line (two zeros), a sphere (all equal), zero.
    degenerate = [rotation @ np.diag(d) @ rotation.T for d in ([2.0, 1.0, 0.0], [3.0, 0.0, 0.0], [1.0, 1.0, 1.0])]
    matrices = np.concatenate([matrices, degenerate, np.zeros((1, 3, 3))])
    expected = np.linalg.eigvalsh(matrices)[:, ::-1]
    scale = np.abs(expected).max(axis=1, keepdims=True)
    assert np.all(np.abs(_symmetric_eigenvalues(matrices) - expected) <= 1e-7 * scale + 1e-300)


def test_eigen_ratio_2d_hand_cases():
    # diag(4, 1) -> 1/4; [[2, 1], [1, 2]] has eigenvalues 3 and 1 -> 1/3; a line -> 0; zero -> 0.
    xx, xy, yy = np.array([4.0, 2.0, 1.0, 0.0]), np.array([0.0, 1.0, 1.0, 0.0]), np.array([1.0, 2.0, 1.0, 0.0])
    np.testing.assert_allclose(_eigen_ratio_2d(xx, xy, yy), [0.25, 1 / 3, 0.0, 0.0], atol=1e-15)


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match="must be below max_height_m"):
        make(ground_m=3.0)
    with pytest.raises(ValueError, match="multiple of 2"):
        make(angles=121)
