import numpy as np

from qcsa.poses import (
    planar_pairs_within,
    quaternion_to_matrix,
    quaternion_to_yaw,
    reference_relative_poses,
    relative_pose_error,
    rotation_angle_between,
    se2_compose,
    se2_integrate,
    se2_relative,
    transform_to_se2,
    yaw_to_quaternion,
)


def test_yaw_round_trip_and_matrix():
    yaw = np.array([-3.0, -1.0, 0.0, 0.5, 3.0])
    q = yaw_to_quaternion(yaw)
    np.testing.assert_allclose(quaternion_to_yaw(q), yaw, atol=1e-12)
    rot = quaternion_to_matrix(q[3:4])[0]
    np.testing.assert_allclose(rot[:2, :2], [[np.cos(0.5), -np.sin(0.5)], [np.sin(0.5), np.cos(0.5)]])


def test_rotation_angle_is_geodesic():
    a = yaw_to_quaternion(np.array([0.1]))
    b = yaw_to_quaternion(np.array([0.1 + np.deg2rad(13.0)]))
    np.testing.assert_allclose(rotation_angle_between(a, b), rotation_angle_between(b, a))
    np.testing.assert_allclose(np.rad2deg(rotation_angle_between(a, b)), 13.0)
    # q and -q are the same rotation.
    np.testing.assert_allclose(rotation_angle_between(a, -a), 0.0, atol=1e-6)


def test_se2_relative_compose_integrate_agree():
    rng = np.random.default_rng(0)
    poses = np.column_stack([rng.normal(size=(20, 2)) * 5, rng.uniform(-np.pi, np.pi, 20)])
    deltas = se2_relative(poses[:-1], poses[1:])
    np.testing.assert_allclose(se2_compose(poses[:-1], deltas), poses[1:], atol=1e-9)
    np.testing.assert_allclose(se2_integrate(poses[0], deltas), poses, atol=1e-9)
    # Hand case: one metre forward after facing +y lands at (0, 1).
    forward = se2_compose(np.array([0, 0, np.pi / 2]), np.array([1, 0, 0]))
    np.testing.assert_allclose(forward, [0, 1, np.pi / 2], atol=1e-12)


def test_relative_pose_error_and_se2_projection():
    reference = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, np.pi - 0.01]])
    measured = np.array([[1.3, 0.4, np.deg2rad(10.0)], [0.0, 0.0, -np.pi + 0.01]])
    translation_m, rotation_deg = relative_pose_error(measured, reference)
    np.testing.assert_allclose(translation_m, [0.5, 0.0], atol=1e-12)
    np.testing.assert_allclose(rotation_deg, [10.0, np.rad2deg(0.02)], atol=1e-9)
    transform = np.eye(4)
    transform[:3, :3] = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    transform[:3, 3] = [2.0, -1.0, 0.3]
    np.testing.assert_allclose(transform_to_se2(transform), [2.0, -1.0, np.pi / 2])
    poses = np.array([[0.0, 0.0, np.pi / 2], [0.0, 1.0, np.pi / 2], [1.0, 0.0, 0.0]])
    np.testing.assert_allclose(
        reference_relative_poses(poses, [[0, 1], [2, 0]]), [[1, 0, 0], [-1, 0, np.pi / 2]], atol=1e-12
    )


def test_planar_pairs_within_holds_every_pair_of_the_all_pairs_search():
    # A 0.5 m lattice with jitter of a few nanometres: pairs at exactly the radius and a hair beyond it.
    rng = np.random.default_rng(3)
    xy = rng.integers(0, 30, size=(500, 2)) * 0.5 + rng.normal(0, 1e-9, size=(500, 2))
    pairs = planar_pairs_within(xy, 1.0)
    assert (pairs[:, 0] < pairs[:, 1]).all() and len(np.unique(pairs, axis=0)) == len(pairs)
    distance = np.linalg.norm(xy[:, None] - xy[None, :], axis=-1)
    i, j = np.nonzero(np.triu(distance <= 1.0, k=1))
    found = set(map(tuple, pairs))
    assert {(a, b) for a, b in zip(i, j)} <= found
    assert max(distance[a, b] for a, b in found) <= 1.0 + 1e-8  # only hairs beyond the radius are extra
    assert len(planar_pairs_within(xy[:1], 1.0)) == 0


def test_rigid_inverses_invert_stacks_in_the_arithmetic_of_transform_points():
    from qcsa.linalg import rigid_inverses, stacked_matmul
    from qcsa.poses import transform_points

    rng = np.random.default_rng(3)
    angles = rng.uniform(-np.pi, np.pi, (2, 5))
    transforms = np.tile(np.eye(4), (2, 5, 1, 1))
    transforms[..., 0, 0] = transforms[..., 1, 1] = np.cos(angles)
    transforms[..., 0, 1], transforms[..., 1, 0] = -np.sin(angles), np.sin(angles)
    transforms[..., :3, 3] = rng.normal(0.0, 30.0, (2, 5, 3))
    inverses = rigid_inverses(transforms)
    assert inverses.shape == (2, 5, 4, 4)
    np.testing.assert_allclose(stacked_matmul(inverses, transforms), np.broadcast_to(np.eye(4), (2, 5, 4, 4)),
                               atol=1e-12)  # fmt: skip
    for transform, inverse in zip(transforms.reshape(-1, 4, 4), inverses.reshape(-1, 4, 4)):
        rotation_only = np.eye(4)
        rotation_only[:3, :3] = transform[:3, :3].T
        # the same bits as R^T moving the point t (fixed summation order, no BLAS)
        np.testing.assert_array_equal(inverse[:3, 3], -transform_points(transform[None, :3, 3], rotation_only)[0])
