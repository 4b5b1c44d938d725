import numpy as np
import pytest

from qcsa.descriptors.lidar_iris import LidarIris
from tests.synthetic_scans import default_params, pillars, rotated

DEFAULTS = default_params("lidar_iris")


def make(**changes) -> LidarIris:
    return LidarIris(**{**DEFAULTS, **changes})


def test_image_hand_case():
    iris = make(rows=4, columns=36, max_radius_m=4.0, height_offset_m=0.0, band_bottom_m=0.0, band_height_m=1.0)
    points = np.array(
        [
            [1.5, 0.0, 0.5],  # row 1; column floor(180 / 10 + 0.5) = 18; bit ceil(0.5) = 1 -> 2
            [1.6, 0.01, 2.5],  # same pixel, bit 3 -> 2 | 8 = 10
            [0.0, -2.2, -0.5],  # row 2; -90 deg -> column 9; bit 0 -> 1
            [-10.0, 0.001, 20.0],  # beyond 4 m: last row; ~180 deg -> column 36 = 0; bit clamped to 7 -> 128
        ]
    )
    expected = np.zeros((4, 36), np.uint8)
    expected[1, 18], expected[2, 9], expected[3, 0] = 10, 1, 128
    np.testing.assert_array_equal(iris.image(points), expected)


def test_template_of_a_single_pixel_is_the_filter_impulse_response():
    iris = make(rows=3, columns=360)
    image = np.zeros((3, 360), np.uint8)
    image[1, 40] = 200
    template, mask = iris.template(image)
    assert template.shape == mask.shape == (2 * 4 * 3, 360)
    rho = np.arange(181) / 360
    for s in range(4):
        f0 = 1 / (18.0 * 1.6**s)
        gain = np.zeros(360)
        gain[1:181] = np.exp(-np.log(rho[1:] / f0) ** 2 / (2 * np.log(0.75) ** 2))
        response = 200 * np.roll(np.fft.ifft(gain) * 360, 40)  # unscaled inverse DFT of the filter, at column 40
        decided = np.abs(response.imag) > 1e-9 * np.abs(response).max()  # Im is 0 at the pixel itself
        np.testing.assert_array_equal(template[s * 3 + 1], response.real > 0)  # Re part of scale s, image row 1
        np.testing.assert_array_equal(template[12 + s * 3 + 1][decided], response.imag[decided] > 0)  # Im part
        np.testing.assert_array_equal(mask[s * 3 + 1], np.abs(response) < 1e-4)
        assert mask[s * 3 : s * 3 + 3 : 2].all()  # empty rows 0 and 2 are masked entirely
    np.testing.assert_array_equal(mask[:12], mask[12:])


def packed(iris: LidarIris, image, template, mask) -> np.ndarray:
    return np.concatenate([image, np.packbits(template, axis=0), np.packbits(mask, axis=0)])


def test_masked_hamming_hand_case():
    iris = make(rows=1, columns=8, scales=1, shift_window=0)  # 2 template bits per column
    empty = np.zeros((1, 8), np.uint8)  # no image content: the shift estimate is 0
    q_template = np.zeros((2, 8), bool)
    q_template[0] = True
    c_template = q_template.copy()
    c_template[0, [1, 5]] = False
    c_template[1, 3] = True
    c_mask = np.zeros((2, 8), bool)
    c_mask[:, 7] = True
    query = packed(iris, empty, q_template, np.zeros((2, 8), bool))
    candidate = packed(iris, empty, c_template, c_mask)
    distance, yaw = iris.distances(query[None], candidate[None])
    assert distance[0, 0] == pytest.approx(3 / 14)  # 3 differing bits among 16 - 2 masked
    assert yaw[0, 0] == 0.0
    assert iris.pair_distance(query, candidate) == (pytest.approx(3 / 14), 0.0)


def test_phase_correlation_finds_the_column_shift():
    iris = make(rows=2, columns=16, scales=1, shift_window=0)
    q_image, c_image = np.zeros((2, 16), np.uint8), np.zeros((2, 16), np.uint8)
    q_image[0, 5], c_image[0, 8] = 9, 9  # database column j + 3 matches query column j
    q_image[1, 2], c_image[1, 5] = 3, 3
    blank = np.zeros((4, 16), bool)
    distance, yaw = iris.distances(packed(iris, q_image, blank, blank)[None], packed(iris, c_image, blank, blank)[None])
    assert yaw[0, 0] == pytest.approx(-3 * 2 * np.pi / 16)
    assert distance[0, 0] == 0.0


@pytest.mark.parametrize("k", [1, 45, 180, 300])
def test_rotated_scan_scores_zero_with_the_right_yaw(k):
    iris = make()
    points = pillars(0)
    distance, yaw = iris.distances(iris.compute(rotated(points, np.radians(k)))[None], iris.compute(points)[None])
    assert distance[0, 0] < 0.01
    assert np.cos(yaw[0, 0] - np.radians(k)) == pytest.approx(1.0)


@pytest.mark.parametrize("window", [2, 180])
def test_batched_distances_equal_the_pairwise_function(window):
    iris = make(shift_window=window)
    scans = [pillars(seed) for seed in range(5)] + [rotated(pillars(0), 0.9), pillars(1) + [0.5, -0.3, 0.0]]
    descriptors = np.stack([iris.compute(p) for p in scans])
    distance, yaw = iris.distances(descriptors, descriptors[::-1])
    for i, j in np.random.default_rng(3).integers(0, len(scans), (20 if window == 2 else 6, 2)):
        expected, expected_yaw = iris.pair_distance(descriptors[i], descriptors[::-1][j])
        assert distance[i, j] == pytest.approx(expected, abs=1e-6)
        assert yaw[i, j] == pytest.approx(expected_yaw, abs=1e-9)


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match="multiple of 2"):
        make(columns=359)
    with pytest.raises(ValueError, match="less than 1"):
        make(sigma_on_f=1.5)
