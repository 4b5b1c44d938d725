import numpy as np
import pytest

from qcsa.config import RouteSpec
from qcsa.poses import path_length, quaternion_to_yaw, wrap_angle
from qcsa.sim.route import block_loops, draw_route
from qcsa.sim.world import build_library_world
from tests.test_sim_world import tiny_simulation

SIM = tiny_simulation()
WORLD = build_library_world(SIM.world)


def _route(seed: int, length_m: float, **route):
    cfg = SIM.route.model_copy(update=route)
    return draw_route(WORLD.graph, RouteSpec(seed=seed, length_m=length_m), cfg, SIM.lidar.mount_height_m)


def _revisits(route, step: int = 25, radius: float = 0.5, min_gap_s: float = 30.0):
    """Per subsampled pose: has an earlier pose >= min_gap_s before within radius, same / opposite heading."""
    pose, stamp = route.poses[::step], route.stamps[::step]
    near = np.linalg.norm(pose[:, None, :2] - pose[None, :, :2], axis=-1) < radius
    near &= stamp[None, :] <= stamp[:, None] - min_gap_s
    turn = np.abs(wrap_angle(pose[:, None, 2] - pose[None, :, 2]))
    return (near & (turn < np.deg2rad(20))).any(axis=1), (near & (turn > np.deg2rad(160))).any(axis=1)


def test_route_has_the_requested_length_spacing_and_speed():
    route = _route(1, 50.0)
    s = path_length(route.poses[:, :2])
    assert abs(route.length_m - 50.0) < 0.5
    steps = np.diff(s)
    assert np.abs(steps - SIM.route.sample_spacing_m).max() < 0.2 * SIM.route.sample_spacing_m
    speed = steps / np.diff(route.stamps)
    low = SIM.route.speed_mps * (1 - SIM.route.speed_variation)
    high = SIM.route.speed_mps * (1 + SIM.route.speed_variation)
    assert speed.min() > 0.95 * low and speed.max() < 1.05 * high and speed.max() - speed.min() > 0.1
    # Yaw follows the direction of travel.
    heading = np.arctan2(np.diff(route.poses[:, 1]), np.diff(route.poses[:, 0]))
    assert np.abs(wrap_angle(heading - route.poses[1:, 2])).max() < np.deg2rad(5)
    sensor = route.sensor_poses()
    assert (sensor[:, 2] == SIM.lidar.mount_height_m).all()
    np.testing.assert_allclose(quaternion_to_yaw(sensor[:, 3:]), route.poses[:, 2], atol=1e-9)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_route_keeps_clear_of_every_box_and_stays_in_the_room(seed):
    route = _route(seed, 80.0)
    xy = route.poses[::5, :2]  # every 10 cm
    assert (xy > 0).all() and (xy < WORLD.extent[:2]).all()
    footprints, category = WORLD.footprints()
    footprints = footprints[category != "ceiling_fixture"]  # they hang above the sensor
    dx = np.maximum(0, np.maximum(footprints[None, :, 0] - xy[:, None, 0], xy[:, None, 0] - footprints[None, :, 2]))
    dy = np.maximum(0, np.maximum(footprints[None, :, 1] - xy[:, None, 1], xy[:, None, 1] - footprints[None, :, 3]))
    assert np.hypot(dx, dy).min() > 0.3
    wall = np.minimum(xy, WORLD.extent[:2] - xy).min()
    assert wall > 0.3


def test_homing_revisits_places_in_the_same_and_in_the_opposite_direction():
    same, opposite = _revisits(_route(1, 80.0, loop_preference=0.0))
    assert same.any() and opposite.any()
    both = [all(r.any() for r in _revisits(_route(seed, 80.0, loop_preference=0.0))) for seed in range(1, 11)]
    assert sum(both) >= 3


def test_homing_makes_revisits():
    wander = [np.mean(_revisits(_route(seed, 80.0, revisit_preference=0.0))[0]) for seed in range(1, 6)]
    homing = [np.mean(_revisits(_route(seed, 80.0, revisit_preference=1.0))[0]) for seed in range(1, 6)]
    assert np.mean(homing) > np.mean(wander)


def test_route_is_deterministic_per_seed():
    a, b, c = _route(4, 30.0), _route(4, 30.0), _route(5, 30.0)
    np.testing.assert_array_equal(a.poses, b.poses)
    np.testing.assert_array_equal(a.stamps, b.stamps)
    assert a.poses.shape != c.poses.shape or not np.array_equal(a.poses, c.poses)


def test_block_loops_are_closed_lane_rectangles_in_the_length_range():
    graph = WORLD.graph
    edges = {frozenset(map(int, e)) for e in graph.edges}
    low, high = 10.0, 40.0
    for node in (0, len(graph.nodes) // 2, len(graph.nodes) - 1):
        laps = block_loops(graph, node, [low, high])
        assert laps
        for lap in laps:
            path = [node, *lap]
            assert path[-1] == node and len(set(lap)) == len(lap)
            assert all(frozenset((a, b)) in edges for a, b in zip(path[:-1], path[1:]))
            xy = graph.nodes[path]
            length = np.linalg.norm(np.diff(xy, axis=0), axis=1).sum()
            assert low <= length <= high
            # A rectangle: every node on the boundary of the bounding box, its four corners among them.
            lo, hi = xy.min(axis=0), xy.max(axis=0)
            assert (np.isclose(xy, lo) | np.isclose(xy, hi)).any(axis=1).all()
            corners = {(x, y) for x in (lo[0], hi[0]) for y in (lo[1], hi[1])}
            assert corners <= {tuple(p) for p in xy} and tuple(graph.nodes[node]) in corners
        # Each lap is driven both ways round.
        assert {tuple(lap[:-1][::-1]) for lap in laps} == {tuple(lap[:-1]) for lap in laps}


def test_block_loops_outside_the_length_range_are_empty():
    assert block_loops(WORLD.graph, 0, [1000.0, 2000.0]) == []


def test_block_laps_make_same_direction_revisits():
    no_laps = [np.mean(_revisits(_route(seed, 80.0, loop_preference=0.0))[0]) for seed in range(1, 6)]
    laps = [np.mean(_revisits(_route(seed, 80.0, loop_preference=1.0, loop_laps=2))[0]) for seed in range(1, 6)]
    assert np.mean(laps) > np.mean(no_laps) + 0.2


def test_lap_length_range_must_be_ordered():
    with pytest.raises(ValueError, match="loop_length_m"):
        SIM.route.model_validate({**SIM.route.model_dump(), "loop_length_m": [60.0, 35.0]})


def test_heading_jitter_turns_the_sensor_but_not_the_path():
    plain = _route(4, 60.0)
    jittered = _route(4, 60.0, heading_jitter_sigma_deg=4.0, heading_jitter_correlation_m=2.0)
    np.testing.assert_array_equal(jittered.poses[:, :2], plain.poses[:, :2])
    np.testing.assert_array_equal(jittered.stamps, plain.stamps)
    jitter = np.rad2deg(wrap_angle(jittered.poses[:, 2] - plain.poses[:, 2]))
    np.testing.assert_allclose(jitter.std(), 4.0, rtol=1e-6)
    # Smooth along the path: over one sample (2 cm) the yaw changes by a small fraction of sigma.
    assert np.abs(np.diff(jitter)).max() < 0.1 * 4.0
