"""The default bridge world of Table VI seen with its surroundings, its routes' query groups, and the deck-only
study overlay (config/world_bridge_deck_only.yaml) that restores the bridge before issue 33."""

import hashlib

import numpy as np
import pytest
import yaml

from qcsa.config import BridgeWorldConfig, LidarConfig, TransferConfig
from qcsa.pipeline.worlds import world_run_config
from qcsa.sim.bridge import (
    CATEGORIES,
    CrossSection,
    bank_piers,
    bridge_route,
    build_bridge_world,
    joint_positions,
    lane_centres,
    pier_positions,
    sequence_world,
)
from qcsa.sim.bridge_surroundings import ground_level
from qcsa.sim.lidar import RaycastLidar
from qcsa.transfer.anchors import arc_length_samples, transfer_anchors
from tests.conftest import ROOT

# SHA-256 of the float64 boxes of the deck-only bridge and of its four sequence worlds (static bridge plus
# traffic), recorded from the default world before issue 33 (commit d4badc1).
DECK_ONLY_SHA256 = {
    "world": "03b399ae58bfa1dd05959c1dbc62360a6dfd9d8313818e4c0149a7bd9ffc25e3",
    "bridge01": "f05935aa9d90c5426e2153b077f2e4cd22f5425e45804323f186d47259f0c31c",
    "bridge02": "10338c35d490588720482647c5ce211d61cab3ce10e5296f20be6132c1b353ac",
    "bridge03": "b55ba06b4543e5e7872a0a21c88480f257bdd5c8a4389dd630733da1f031e51f",
    "bridge04": "d8bbde48db1a5eeff8a535e68aeac2c7140e2dd46519f5b6784b66ba73952481",
}
# The paper's Table VI, Top1 row: 1,701 query groups over 7 families x 4 evaluations.
PAPER_QUERY_GROUPS = 1701


def _default() -> dict:
    return yaml.safe_load((ROOT / "config" / "config.yaml").read_text())


def _deck_only() -> dict:
    overlay = yaml.safe_load((ROOT / "config" / "world_bridge_deck_only.yaml").read_text())
    return world_run_config(_default(), overlay, "bridge_deck_only")


def _transfer(raw: dict) -> TransferConfig:
    return TransferConfig.model_validate(raw["transfer"])


def _sha(boxes: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(boxes, dtype=np.float64).tobytes()).hexdigest()


def _centre(boxes: np.ndarray, axis: int) -> np.ndarray:
    return (boxes[:, axis] + boxes[:, axis + 3]) / 2


def query_groups(raw: dict) -> list[int]:
    """Query groups of one family per evaluation, from the anchors alone: every query anchor has a retrieved
    database anchor (qcsa.transfer.evaluation.policy_outcome counts retrieved[:, 0])."""
    transfer = _transfer(raw)
    mount = raw["simulation"]["lidar"]["mount_height_m"]
    keyframes = {}
    for name, spec in transfer.routes.items():
        route = bridge_route(transfer.drive, spec, mount)
        keyframes[name] = route.poses[arc_length_samples(route.poses[:, :2], transfer.anchors.trajectory_spacing_m), :2]
    counts = []
    for query, database in transfer.pairs:
        anchors = transfer_anchors(keyframes[query], keyframes[database], transfer.anchors)
        assert len(anchors.database_anchors) > 0
        counts.append(len(anchors.query_anchors))
    return counts


# --------------------------------------------------------------------------- query groups


def test_default_routes_give_the_papers_query_group_count_and_the_deck_only_routes_the_old_one():
    raw = _default()
    families = len(raw["descriptors"])
    assert families == 7
    assert query_groups(raw) == [61, 61, 61, 60]
    assert families * sum(query_groups(raw)) == PAPER_QUERY_GROUPS
    # The deck-only study keeps the old routes: 1,022 query groups had the 7 families over them.
    assert 7 * sum(query_groups(_deck_only())) == 1022


# --------------------------------------------------------------------------- the deck-only overlay


def test_deck_only_overlay_restores_the_old_bridge_box_for_box():
    transfer = _transfer(_deck_only())
    assert _sha(build_bridge_world(transfer.world).boxes) == DECK_ONLY_SHA256["world"]
    for name, spec in transfer.routes.items():
        assert _sha(sequence_world(transfer.world, transfer.drive, spec).boxes) == DECK_ONLY_SHA256[name], name
    # The default is another world.
    assert _sha(build_bridge_world(_transfer(_default()).world).boxes) != DECK_ONLY_SHA256["world"]


# --------------------------------------------------------------------------- the default world


def test_surroundings_stand_beyond_both_deck_ends_and_the_river_has_no_ground():
    cfg = _transfer(_default()).world
    world = build_bridge_world(cfg)
    length, width = world.extent
    for name in ("building", "tree"):
        boxes = world.of(name)
        x = _centre(boxes, 0)
        assert (x < cfg.bank_length_m).sum() == (x > length - cfg.bank_length_m).sum() > 0, name
        # Nothing of the surroundings over the river or on the deck's road.
        assert not ((x > cfg.bank_length_m) & (x < length - cfg.bank_length_m)).any(), name
    buildings = world.of("building")
    assert len(buildings) == 2 * cfg.n_buildings
    assert (np.minimum(np.abs(buildings[:, 1]), np.abs(buildings[:, 4])) >= width + cfg.building_setback_m - 1e-9).all()
    np.testing.assert_allclose(buildings[:, 2], ground_level(cfg))
    # Ground on the two banks only: none under the middle of the river.
    ground = world.of("ground")
    assert len(ground) == 2
    middle = length / 2
    assert not ((ground[:, 0] < middle) & (ground[:, 3] > middle)).any()
    assert (ground[:, 3] >= cfg.bank_length_m).any() and (ground[:, 0] <= length - cfg.bank_length_m).any()


def _points(lidar: RaycastLidar, pose: np.ndarray, seed: int) -> np.ndarray:
    """(n, 3) world points of one scan from planar pose (x, y, yaw)."""
    ranges = lidar.scan(pose, np.random.default_rng(seed))
    elevation, azimuth = np.meshgrid(lidar.elevation, lidar.azimuth, indexing="ij")
    direction = np.stack([np.cos(elevation) * np.cos(azimuth + pose[2]), np.cos(elevation) * np.sin(azimuth + pose[2]),
                          np.sin(elevation)], axis=-1)
    points = ranges[..., None] * direction + [pose[0], pose[1], lidar.cfg.mount_height_m]
    return points[ranges > 0]


def _hits(points: np.ndarray, boxes: np.ndarray, margin: float = 0.1) -> int:
    """Points within ``margin`` of one of the boxes."""
    inside = np.zeros(len(points), dtype=bool)
    for box in boxes:
        inside |= ((points >= box[:3] - margin) & (points <= box[3:] + margin)).all(axis=1)
    return int(inside.sum())


def test_rays_from_the_deck_hit_the_surroundings_at_both_ends():
    raw = _default()
    transfer = _transfer(raw)
    lidar_cfg = LidarConfig.model_validate(raw["simulation"]["lidar"])
    for name, spec in transfer.routes.items():
        world = sequence_world(transfer.world, transfer.drive, spec)
        lidar = RaycastLidar(*world.mesh(), lidar_cfg)
        route = bridge_route(transfer.drive, spec, lidar_cfg.mount_height_m)
        ends = [_points(lidar, route.poses[i], seed) for seed, i in enumerate((0, -1))]
        # The first and the last keyframe see the bank's screens and the street trees beyond the deck end, and
        # the buildings beyond one of the two ends.
        for points in ends:
            assert _hits(points, world.of("screen")) > 1000, name
            assert _hits(points, world.of("tree")) > 100, name
        assert max(_hits(points, world.of("building")) for points in ends) > 10, name
        # Mid-river the bridge is all there is: no tree, building or screen within range.
        middle = route.poses[len(route.poses) // 2]
        surroundings = np.vstack([world.of(kind) for kind in ("tree", "building", "screen")])
        assert _hits(_points(lidar, middle, 3), surroundings) == 0, name


def test_bank_piers_and_spans_differ_from_the_river_ones():
    cfg = _transfer(_default()).world
    world = build_bridge_world(cfg)
    piers = pier_positions(cfg)
    bank = bank_piers(cfg)
    assert bank.tolist() == [x <= cfg.bank_length_m or x >= cfg.length_m - cfg.bank_length_m for x in piers]
    assert bank.sum() == 4 and (~bank).sum() == len(piers) - 4
    # A bank pier is one wall of bank_pier_wall_m, a river pier two columns and a cap beam of pier_column_m.
    walls = world.of("bank_pier")
    np.testing.assert_allclose(np.sort(_centre(walls, 0)), piers[bank])
    np.testing.assert_allclose(walls[:, 3] - walls[:, 0], cfg.bank_pier_wall_m)
    river = world.of("pier")
    assert len(river) == 3 * (~bank).sum()
    np.testing.assert_allclose(np.unique(np.round(_centre(river, 0), 6)), piers[~bank])
    np.testing.assert_allclose(river[:, 3] - river[:, 0], cfg.pier_column_m)
    # Screens stand over the bank spans only, on both sides.
    screens = world.of("screen")
    x = _centre(screens, 0)
    assert len(screens) == 8 and ((x < cfg.bank_length_m) | (x > cfg.length_m - cfg.bank_length_m)).all()
    assert (screens[:, 5] - screens[:, 2] == pytest.approx(cfg.screen_height_m))


def test_expansion_joints_only_every_few_spans_so_spans_are_not_all_alike():
    cfg = _transfer(_default()).world
    world = build_bridge_world(cfg)
    n_spans = round(cfg.length_m / cfg.span_length_m)
    joints = joint_positions(cfg)
    np.testing.assert_allclose(joints, pier_positions(cfg)[cfg.joint_every_spans - 1 :: cfg.joint_every_spans])
    # One deck slab per continuous unit, the expansion gap between units only.
    deck = world.of("deck")[np.argsort(world.of("deck")[:, 0])]
    assert len(deck) == len(joints) + 1 < n_spans
    np.testing.assert_allclose(deck[:-1, 3] + cfg.expansion_gap_m / 2, joints)
    np.testing.assert_allclose(deck[1:, 0] - deck[:-1, 3], cfg.expansion_gap_m)
    # Pillars still stand at every pier, and the median breaks only at the joints.
    assert len(world.of("pillar")) == 2 * (n_spans - 1) and len(world.of("median")) == len(joints) + 1
    # What stands above the road differs from span to span: the regular structure alone (joints, posts, rails,
    # pillars, screens) repeats less often than on the deck-only bridge, and with the lamps, signs, gantries and
    # landmarks four spans in five are unlike any other.
    old = _transfer(_deck_only()).world
    regular = {name: len(set(_span_prints(c, REGULAR))) / round(c.length_m / c.span_length_m) for name, c in
               (("default", cfg), ("deck_only", old))}
    assert regular["default"] > 1.3 * regular["deck_only"]
    assert len(set(_span_prints(cfg, REGULAR + ("lamp", "sign", "gantry", "landmark")))) >= 0.8 * n_spans


REGULAR = ("median", "curb", "guard_rail", "guard_post", "railing_post", "rail", "pillar", "screen")


def _span_prints(cfg: BridgeWorldConfig, categories: tuple[str, ...]) -> list[tuple]:
    """Per span, the boxes of ``categories`` above the road whose centre lies in the span, x relative to it."""
    world = build_bridge_world(cfg)
    ends = np.concatenate([[0.0], pier_positions(cfg), [cfg.length_m]])
    wanted = np.isin(world.category, [CATEGORIES.index(name) for name in categories]) & (world.boxes[:, 5] > 0)
    x = _centre(world.boxes, 0)
    prints = []
    for a, b in zip(ends[:-1], ends[1:]):
        chosen = wanted & (x >= a) & (x < b)
        relative = world.boxes[chosen] - [a, 0, 0, a, 0, 0]
        prints.append(tuple(sorted(zip(world.category[chosen].tolist(), *np.round(relative, 3).T.tolist()))))
    return prints


def test_the_far_carriageway_has_traffic_in_every_default_sequence():
    transfer = _transfer(_default())
    section = CrossSection.from_config(transfer.world)
    for name, spec in transfer.routes.items():
        vehicles = sequence_world(transfer.world, transfer.drive, spec).of("vehicle")
        y = _centre(vehicles, 1)
        far = (y > section.median) & (y < section.carriageway)
        assert far.sum() >= spec.vehicles / 3, name  # two of the three lanes other than the ego lane
        far_lanes = lane_centres(transfer.world)[transfer.world.lanes_per_direction :]
        np.testing.assert_allclose(np.unique(np.round(y[far], 9)), far_lanes, atol=1e-9)  # both far lanes used
        assert len(vehicles) == spec.vehicles + spec.parked_vehicles


def test_surroundings_switch_off_and_ranges_are_checked():
    raw = _default()["transfer"]["world"]
    off = BridgeWorldConfig.model_validate(raw | {"n_buildings": 0, "tree_spacing_m": 0.0, "screen_height_m": 0.0,
                                                  "bank_pier_wall_m": 0.0, "bank_length_m": 400.0})
    world = build_bridge_world(off)
    for name in ("building", "tree", "screen", "bank_pier"):
        assert len(world.of(name)) == 0, name
    assert len(world.of("ground")) == 1  # land everywhere
    for key in ("building_height_m", "building_length_m", "building_depth_m", "tree_height_m", "tree_crown_m"):
        with pytest.raises(ValueError, match=key):
            BridgeWorldConfig.model_validate(raw | {key: [5.0, 4.0]})
