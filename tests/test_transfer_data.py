"""The fixed-transfer data: the bridge world, its sequences and the anchors of each evaluation."""

import math

import numpy as np
import pytest
import yaml

from qcsa.config import (
    AnchorConfig,
    BridgeDriveConfig,
    BridgeWorldConfig,
    LidarConfig,
    OdometryConfig,
    TransferConfig,
    TransferRouteSpec,
)
from qcsa.io.sequence import load_sequence, planar_poses
from qcsa.sim.bridge import (
    bridge_route,
    build_bridge_world,
    lane_centres,
    pier_positions,
    sequence_world,
    simulate_transfer_sequence,
)
from qcsa.transfer.anchors import AnchorsFormatError, TransferAnchors, arc_length_samples, transfer_anchors
from tests.conftest import ROOT

ANCHORS = AnchorConfig(
    trajectory_spacing_m=1.0, query_spacing_m=10.0, database_spacing_m=5.0, positive_max_m=7.5,
    hard_negative_min_m=20.0,
)


def _defaults() -> dict:
    return yaml.safe_load((ROOT / "config" / "config.yaml").read_text())


def _tiny() -> tuple[BridgeWorldConfig, BridgeDriveConfig, LidarConfig, OdometryConfig]:
    """A 60 m bridge of three spans and a 16 x 180 LiDAR."""
    raw = _defaults()
    world = BridgeWorldConfig.model_validate(
        raw["transfer"]["world"] | {"length_m": 60.0, "span_length_m": 20.0, "n_signs": 2, "n_gantries": 1}
    )
    lidar = LidarConfig.model_validate(raw["simulation"]["lidar"] | {"beams": 16, "columns": 180})
    return (
        world,
        BridgeDriveConfig.model_validate(raw["transfer"]["drive"]),
        lidar,
        OdometryConfig.model_validate(raw["simulation"]["odometry"]),
    )


def _route(seed: int, lane_offset_m: float, start_m: float = 5.0, length_m: float = 40.0) -> TransferRouteSpec:
    return TransferRouteSpec(
        seed=seed, lane_offset_m=lane_offset_m, start_m=start_m, length_m=length_m, speed_mps=10.0,
        speed_variation=0.2, vehicles=3, parked_vehicles=1,
    )


# --------------------------------------------------------------------------- anchors


def _wiggly_path() -> np.ndarray:
    """An L-shaped path with irregular keyframe steps of 0.6-1.4 m: 40 m along x, then 30 m along y."""
    steps = np.random.default_rng(3).uniform(0.6, 1.4, size=200)
    s = np.concatenate([[0.0], np.cumsum(steps)])
    s = s[s <= 70.0]
    return np.column_stack([np.minimum(s, 40.0), np.maximum(s - 40.0, 0.0)])


def test_anchors_are_the_first_keyframes_past_each_spacing_multiple():
    path = _wiggly_path()
    length = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
    for spacing in (5.0, 10.0):
        anchors = arc_length_samples(path, spacing)
        expected = [int(np.argmax(length >= j * spacing - 1e-9)) for j in range(int(length[-1] // spacing) + 1)]
        assert anchors.tolist() == expected
        assert anchors[0] == 0
        gaps = np.diff(length[anchors])
        assert (gaps > spacing - 1.4).all() and (gaps < spacing + 1.4).all()


def assert_labels_match_a_brute_force_count(anchors, query_xy, database_xy):
    """Every anchor pair's distance and labels (positive < 7.5 m, hard negative > 20 m) against a double loop;
    both labels occur."""
    for i, q in enumerate(anchors.query_anchors):
        for j, d in enumerate(anchors.database_anchors):
            distance = math.dist(query_xy[q], database_xy[d])
            assert anchors.distance_m[i, j] == pytest.approx(distance)
            assert anchors.positive[i, j] == (distance < 7.5)
            assert anchors.hard_negative[i, j] == (distance > 20.0)
    assert anchors.positive.any() and anchors.hard_negative.any()


def test_anchor_pair_labels_match_a_brute_force_count():
    query_xy = _wiggly_path()
    database_xy = query_xy[::-1] + [3.0, -2.0]  # the other way round, shifted
    anchors = transfer_anchors(query_xy, database_xy, ANCHORS)
    assert anchors.distance_m.shape == (len(anchors.query_anchors), len(anchors.database_anchors))
    assert_labels_match_a_brute_force_count(anchors, query_xy, database_xy)
    assert not (anchors.positive & anchors.hard_negative).any()


def test_anchors_of_two_parallel_lanes_by_hand(tmp_path):
    # Query along y = 0, database along y = 3, both keyframes every metre from x = 0 to 30.
    x = np.arange(31.0)
    anchors = transfer_anchors(np.column_stack([x, 0 * x]), np.column_stack([x, 0 * x + 3.0]), ANCHORS)
    assert anchors.query_anchors.tolist() == [0, 10, 20, 30]
    assert anchors.database_anchors.tolist() == [0, 5, 10, 15, 20, 25, 30]
    # Query anchor at x = 10: database anchors at x = 5, 10, 15 lie within 7.5 m (sqrt(25 + 9) = 5.83).
    assert np.flatnonzero(anchors.positive[1]).tolist() == [1, 2, 3]
    # Farther than 20 m from x = 10 only x = 30 (20.2 m).
    assert np.flatnonzero(anchors.hard_negative[1]).tolist() == [6]
    anchors.save(tmp_path / "a.npz")
    loaded = TransferAnchors.load(tmp_path / "a.npz")
    for key in ("query_anchors", "database_anchors", "distance_m", "positive", "hard_negative"):
        np.testing.assert_array_equal(getattr(loaded, key), getattr(anchors, key))
    np.savez(tmp_path / "bad.npz", **{k: getattr(anchors, k) for k in ("query_anchors", "database_anchors",
                                                                         "distance_m", "hard_negative")},
             positive=anchors.positive[:, :2])
    with pytest.raises(AnchorsFormatError, match="bad.npz: key 'positive'"):
        TransferAnchors.load(tmp_path / "bad.npz")


# --------------------------------------------------------------------------- the bridge world


def test_default_bridge_repeats_pillars_every_span_and_is_not_periodic():
    cfg = BridgeWorldConfig.model_validate(_defaults()["transfer"]["world"])
    world = build_bridge_world(cfg)
    n_spans = round(cfg.length_m / cfg.span_length_m)
    pillars = world.of("pillar")
    centres = np.unique(np.round((pillars[:, 0] + pillars[:, 3]) / 2, 6))
    assert len(pillars) == 2 * (n_spans - 1)  # one on each side of every interior joint
    np.testing.assert_allclose(centres, pier_positions(cfg))
    np.testing.assert_allclose(np.diff(centres), cfg.span_length_m)
    assert (pillars[:, 5] == cfg.pillar_height_m).all()
    # One deck slab per continuous unit of joint_every_spans spans, separated by the expansion gap.
    deck = world.of("deck")[np.argsort(world.of("deck")[:, 0])]
    assert len(deck) == -(-n_spans // cfg.joint_every_spans)
    np.testing.assert_allclose(deck[1:, 0] - deck[:-1, 3], cfg.expansion_gap_m)
    # Railing posts every railing_post_spacing_m except next to the pillars.
    posts = world.of("railing_post")
    x = np.unique(np.round((posts[:, 0] + posts[:, 3]) / 2, 6))
    assert set(np.round(np.diff(x) / cfg.railing_post_spacing_m).astype(int)) == {1, 2}
    # Lamps: one pole, arm and two heads per span and present lamp; some are missing.
    lamps = world.of("lamp")
    poles = lamps[lamps[:, 5] - lamps[:, 2] > 1.0]
    assert 0 < len(poles) < n_spans * cfg.lamps_per_span and len(lamps) == 4 * len(poles)
    assert len(world.of("gantry")) == 5 * cfg.n_gantries and len(world.of("landmark")) == cfg.n_landmarks
    # The same seed gives the same world; the structure drawn from the seed changes with it.
    np.testing.assert_array_equal(build_bridge_world(cfg).boxes, world.boxes)
    other = build_bridge_world(cfg.model_copy(update={"seed": cfg.seed + 1}))
    np.testing.assert_array_equal(other.of("pillar"), pillars)
    assert not np.array_equal(other.of("landmark"), world.of("landmark"))


def test_traffic_differs_between_sequences_and_keeps_off_the_ego_lane():
    world_cfg, drive, _, _ = _tiny()
    static = build_bridge_world(world_cfg)
    lanes = lane_centres(world_cfg)
    first, second = (sequence_world(world_cfg, drive, _route(seed, lanes[0])) for seed in (1, 2))
    for world in (first, second):
        np.testing.assert_array_equal(world.boxes[: len(static.boxes)], static.boxes)
        vehicles = world.of("vehicle")
        assert len(vehicles) == 4
        centre_y = (vehicles[:, 1] + vehicles[:, 4]) / 2
        assert (np.abs(centre_y - lanes[0]) > world_cfg.lane_width_m / 2).all()
    assert not np.array_equal(first.of("vehicle"), second.of("vehicle"))


# --------------------------------------------------------------------------- sequences


def test_two_sequences_over_the_route_stay_within_their_lane_offset(tmp_path):
    world_cfg, drive, lidar, odometry = _tiny()
    offsets = {"a": -2.15, "b": -5.65}
    tables = {}
    for name, offset in offsets.items():
        simulate_transfer_sequence(
            world_cfg, drive, _route(len(tables) + 7, offset), 1.0, lidar, odometry, tmp_path / name, progress=False
        )
        tables[name] = planar_poses(load_sequence(tmp_path / name).keyframes, "ref")
    a, b = tables["a"], tables["b"]
    gap = np.linalg.norm(a[:, None, :2] - b[None, :, :2], axis=-1).min(axis=1)
    wander = 4 * drive.lateral_wander_sigma_m
    lateral = abs(offsets["a"] - offsets["b"])
    assert (gap < lateral + wander + 0.5).all() and (gap > lateral - wander).all()
    for poses in (a, b):
        assert (np.abs(poses[:, 2]) < 0.1).all()  # both drive +x
        np.testing.assert_allclose(np.hypot(*np.diff(poses[:, :2], axis=0).T), 1.0, atol=0.05)


def test_generated_sequence_round_trips_through_the_sequence_reader(tmp_path):
    world_cfg, drive, lidar, odometry = _tiny()
    spec = _route(5, -2.6, start_m=10.0, length_m=30.0)
    summary = simulate_transfer_sequence(world_cfg, drive, spec, 1.0, lidar, odometry, tmp_path, progress=False)
    sequence = load_sequence(tmp_path)
    table = sequence.keyframes
    route = bridge_route(drive, spec, lidar.mount_height_m)
    assert len(sequence) == summary["keyframes"] == 31  # one keyframe per metre, both ends included
    np.testing.assert_allclose(planar_poses(table, "ref"), route.poses[table["frame_id"]], atol=1e-9)
    np.testing.assert_allclose(table["stamp"], route.stamps[table["frame_id"]])
    assert table["ref_x"].iloc[0] == pytest.approx(spec.start_m)
    np.testing.assert_allclose(planar_poses(table, "odo")[0], planar_poses(table, "ref")[0], atol=1e-9)
    ranges = sequence.scans.load_range_image(4)
    assert ranges.shape == (lidar.beams, lidar.columns) and (ranges > 0).mean() > 0.3
    # Query anchors of the keyframes every 1.0 m are every tenth keyframe.
    anchors = arc_length_samples(planar_poses(table, "ref")[:, :2], ANCHORS.query_spacing_m)
    assert anchors.tolist() == [0, 10, 20, 30]


def test_transfer_config_rejects_unknown_pairs_and_routes_off_the_bridge():
    raw = _defaults()["transfer"]
    TransferConfig.model_validate(raw)
    with pytest.raises(ValueError, match="pairs: \\['nope'\\]"):
        TransferConfig.model_validate(raw | {"pairs": [["bridge01", "nope"]]})
    routes = raw["routes"] | {"bridge01": raw["routes"]["bridge01"] | {"start_m": 390.0}}
    with pytest.raises(ValueError, match="routes.bridge01: start_m \\+ length_m"):
        TransferConfig.model_validate(raw | {"routes": routes})
    routes = raw["routes"] | {"bridge01": raw["routes"]["bridge01"] | {"lane_offset_m": 2.15}}
    with pytest.raises(ValueError, match="routes.bridge01: lane_offset_m"):
        TransferConfig.model_validate(raw | {"routes": routes})
    # Without a transfer.source the sequences are the simulated routes: no sequences list, and the world is needed.
    assert TransferConfig.model_validate(raw).sequence_names == ["bridge01", "bridge02", "bridge03", "bridge04"]
    with pytest.raises(ValueError, match="sequences: only with a source"):
        TransferConfig.model_validate(raw | {"sequences": ["bridge01", "bridge02"]})
    with pytest.raises(ValueError, match="world, routes: missing"):
        TransferConfig.model_validate({key: value for key, value in raw.items() if key not in ("world", "routes")})
