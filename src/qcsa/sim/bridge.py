"""The bridge world family of the fixed-transfer validation (paper Sec. V-E, Table VI) and its sequences.

A long straight river bridge, the embedded analog of HeLiPR *Bridge*: repetitive at
the scale of its spans (``span_length_m``, 25 m by default, over a 650 m deck)
instead of the library's 1 m bays, and seen with its surroundings at and beyond
both ends (:mod:`qcsa.sim.bridge_surroundings`). Frame: x runs along the bridge
from 0 to ``length_m``, y across it (centreline y = 0), z up with the road
surface at z = 0; all lengths in metres. Everything is axis-aligned boxes meshed
with :func:`qcsa.sim.world.box_mesh`, so :class:`qcsa.sim.lidar.RaycastLidar`
ray-casts it unchanged (the sensor sits ``mount_height_m`` above the road).

Cross-section, from the centreline outwards on each side (mirrored)::

    median barrier | lanes (lanes_per_direction x lane_width_m) | shoulder | guard rail | sidewalk | railing
    y = 0                                                                                      deck edge W

Repeated structure (world seed ``world.seed``):

* piers every ``span_length_m`` (a remainder of ``length_m`` makes two shorter
  end spans, :func:`pier_positions`); the deck is continuous over
  ``joint_every_spans`` spans: one slab per continuous unit, separated by an
  expansion gap at every ``joint_every_spans``-th pier, where the median
  barrier, curbs and guard-rail beams break too (:func:`joint_positions`);
* at every pier, above the deck, one parapet pillar on each side standing in
  the railing line (the visible repeated pillars; the railing rails break at
  each); under the deck a river pier (two columns down to the ground and a cap
  beam) or, within ``bank_length_m`` of a deck end and with ``bank_pier_wall_m``
  > 0, a bank pier (one wall across the deck, :func:`bank_piers`);
* railing posts every ``railing_post_spacing_m`` and guard-rail posts every
  ``guard_post_spacing_m`` from x = 0 (a spacing that does not divide the span
  makes the guard posts repeat with a longer period than the pillars);
* ``lamps_per_span`` lamp posts in the median at evenly spaced points of every
  span, with arms over both carriageways; each is missing with ``p_lamp_missing``;
* over the bank spans a protective screen ``screen_height_m`` high on the railing.

Irregular structure (world seed): ``n_signs`` signs on poles on the sidewalks,
``n_gantries`` overhead sign gantries and ``n_landmarks`` unique boxes against
the railing (emergency phones, huts, billboards), at uniform random x. The road
continues on embankments of ``approach_m`` beyond both ends, without railings,
lined by street trees; buildings stand beyond both ends and on the banks; there
is ground only on the banks (the river returns nothing).

Per sequence (sequence seed ``routes.<name>.seed``): the traffic met on the
drive, ``vehicles`` cars and trucks in every lane but the ego lane (both
carriageways) and ``parked_vehicles`` on the shoulders, a static snapshot for the
whole sequence (the ray-cast scene is static). A sequence drives the +x
carriageway from x = ``start_m`` for ``length_m`` metres of path at lane offset
y = ``lane_offset_m`` plus a smooth lateral wander; its keyframes are the dense
trajectory sampled every ``anchors.trajectory_spacing_m`` of reference path
(1.0 m, the HeLiPR protocol).

The world seed spawns one stream each for the lamps, signs, gantries, landmarks,
buildings and trees (``SeedSequence(world.seed).spawn(6)``, in this order).
Random streams of a sequence with seed s:

* route:    ``SeedSequence(s, spawn_key=(ROUTE_STREAM,))`` (lateral wander, speed);
* traffic:  ``SeedSequence(s, spawn_key=(TRAFFIC_STREAM,))``;
* odometry: ``SeedSequence(s, spawn_key=(ODOMETRY_STREAM,))``, as :mod:`qcsa.sim.generate`;
* scan k:   ``default_rng([s, k])``; KISS-ICP stream frame f: ``default_rng([s, f, KISS_STREAM])``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from qcsa.config import BridgeDriveConfig, BridgeWorldConfig, LidarConfig, OdometryConfig, TransferRouteSpec
from qcsa.io.scans import RangeImageWriter
from qcsa.io.sequence import keyframe_table, write_keyframes
from qcsa.poses import path_length
from qcsa.progress import progress_bar
from qcsa.sim.bridge_surroundings import buildings, ground_boxes, on_bank, street_trees
from qcsa.sim.generate import KISS_STREAM, ODOMETRY_STREAM
from qcsa.sim.lidar import RaycastLidar
from qcsa.sim.odometry import drift_odometry, kiss_icp_odometry
from qcsa.sim.route import ROUTE_STREAM, Route, polyline_heading, resample_polyline, sensor_poses, smooth_noise
from qcsa.sim.world import box_mesh
from qcsa.transfer.anchors import arc_length_samples

#: Names of the box categories; ``BridgeWorld.category`` indexes this tuple.
CATEGORIES = (
    "deck", "approach", "ground", "pier", "pillar", "median", "curb", "guard_rail", "guard_post",
    "railing_post", "rail", "lamp", "sign", "gantry", "landmark", "vehicle", "bank_pier", "screen", "building",
    "tree",
)
_CATEGORY = {name: i for i, name in enumerate(CATEGORIES)}
#: Spawn key of the traffic stream under the sequence seed.
TRAFFIC_STREAM = 2
# Member sizes, metres: posts and poles (square section), rails, the guard-rail beam (thickness, height).
_POST_M = 0.1
_RAIL_M = 0.08
_GUARD_BEAM_M = (0.1, 0.3)
_POLE_M = 0.25
# Pier cap beam height, metres.
_PIER_CAP_M = 1.5
# Gantry legs and beam (section), and its sign boards: from this fraction of gantry_height_m up to the beam.
_GANTRY_MEMBER_M = 0.5
_GANTRY_BOARD_FROM = 0.7
# Depth of a landmark from the railing into the sidewalk, as a fraction of sidewalk_width_m.
_LANDMARK_DEPTH = 0.7
# Draws per vehicle before placement gives up.
_PLACEMENT_ATTEMPTS = 200


@dataclass(frozen=True)
class CrossSection:
    """|y| positions of the cross-section elements (metres from the centreline), one side."""

    median: float  # half width of the median barrier
    lanes: np.ndarray  # (lanes_per_direction,) lane centres, innermost first
    carriageway: float  # outer edge of the outer lane
    road_edge: float  # outer edge of the shoulder = inner face of the guard-rail beam
    walk: tuple[float, float]  # sidewalk
    deck_edge: float  # outer face of the railing

    @classmethod
    def from_config(cls, cfg: BridgeWorldConfig) -> "CrossSection":
        inner, outer = cfg.carriageway_m
        road_edge = outer + cfg.shoulder_width_m
        walk0 = road_edge + _GUARD_BEAM_M[0] + _POST_M
        walk1 = walk0 + cfg.sidewalk_width_m
        lanes = inner + (np.arange(cfg.lanes_per_direction) + 0.5) * cfg.lane_width_m
        return cls(inner, lanes, outer, road_edge, (walk0, walk1), walk1 + _POST_M)

    @property
    def shoulder(self) -> float:
        """Shoulder centre."""
        return (self.carriageway + self.road_edge) / 2


@dataclass(frozen=True)
class BridgeWorld:
    """Boxes (K, 6) xmin, ymin, zmin, xmax, ymax, zmax in metres with a category index each, and the deck size.

    ``extent`` is (length_m, deck half width): the deck spans [0, length] x [-W, W].
    """

    boxes: np.ndarray
    category: np.ndarray
    extent: np.ndarray

    def of(self, name: str) -> np.ndarray:
        """(n, 6) boxes of one category."""
        return self.boxes[self.category == _CATEGORY[name]]

    def with_boxes(self, boxes: np.ndarray, name: str) -> "BridgeWorld":
        """This world plus ``boxes`` (n, 6) of category ``name``."""
        category = np.full(len(boxes), _CATEGORY[name], dtype=np.uint8)
        return BridgeWorld(np.vstack([self.boxes, boxes]), np.concatenate([self.category, category]), self.extent)

    def mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """float32 (8K, 3) vertices and uint32 (12K, 3) triangles of every box."""
        return box_mesh(self.boxes)


def _mirrored(y0: float, y1: float) -> list[tuple[float, float]]:
    """The y ranges [y0, y1] and [-y1, -y0]: an element on both sides of the centreline."""
    return [(y0, y1), (-y1, -y0)]


def _along(x: np.ndarray, half: float, ys: list[tuple[float, float]], z0: float, z1: float) -> np.ndarray:
    """(len(x) * len(ys), 6) boxes of half length ``half`` along x centred at ``x``, one per y range."""
    return np.array([[xc - half, ya, z0, xc + half, yb, z1] for xc in x for ya, yb in ys]).reshape(-1, 6)


def _spans(ends: np.ndarray, trim: float, ys: list[tuple[float, float]], z0: float, z1: float) -> np.ndarray:
    """One box per span [ends[k] + trim, ends[k+1] - trim] and y range (trimmed only at interior joints)."""
    start = ends[:-1] + np.where(np.arange(len(ends) - 1) > 0, trim, 0.0)
    stop = ends[1:] - np.where(np.arange(1, len(ends)) < len(ends) - 1, trim, 0.0)
    return np.array([[a, ya, z0, b, yb, z1] for a, b in zip(start, stop) for ya, yb in ys]).reshape(-1, 6)


def _posts(cfg: BridgeWorldConfig, spacing: float, keep_off: float, away_from: np.ndarray) -> np.ndarray:
    """x of the posts every ``spacing`` from 0 to the deck end, without those within ``keep_off`` of one of
    ``away_from`` (the pillars, or the expansion joints)."""
    x = np.arange(int(np.floor(cfg.length_m / spacing + 1e-9)) + 1) * spacing
    if len(away_from) == 0:
        return x
    return x[np.abs(x[:, None] - np.asarray(away_from)[None, :]).min(axis=1) > keep_off]


def pier_positions(cfg: BridgeWorldConfig) -> np.ndarray:
    """(n_spans - 1,) x of the interior span joints, where the piers and pillars stand, metres.

    Spans of ``span_length_m``; when ``length_m`` is not a whole number of them, the remainder r makes the two
    end spans (span_length_m + r) / 2 long (shorter end spans, as continuous girder bridges have)."""
    full = int(np.floor(cfg.length_m / cfg.span_length_m + 1e-6))
    remainder = cfg.length_m - full * cfg.span_length_m
    if remainder < 1e-6:
        return np.arange(1, full) * cfg.span_length_m
    return (cfg.span_length_m + remainder) / 2 + np.arange(full) * cfg.span_length_m


def joint_positions(cfg: BridgeWorldConfig) -> np.ndarray:
    """x of the interior expansion joints: every ``joint_every_spans``-th pier (the deck is continuous over
    the piers between), metres."""
    piers = pier_positions(cfg)
    return piers[(np.arange(1, len(piers) + 1) % cfg.joint_every_spans) == 0]


def bank_piers(cfg: BridgeWorldConfig) -> np.ndarray:
    """bool per pier (:func:`pier_positions`): a wall pier on a bank, not a twin-column river pier (none when
    ``bank_pier_wall_m`` is 0)."""
    piers = pier_positions(cfg)
    return on_bank(cfg, piers) & (cfg.bank_pier_wall_m > 0)


def lane_centres(cfg: BridgeWorldConfig) -> np.ndarray:
    """(2 lanes_per_direction,) y of every lane centre: the +x carriageway (y < 0) first, innermost first."""
    lanes = CrossSection.from_config(cfg).lanes
    return np.concatenate([-lanes, lanes])


def build_bridge_world(cfg: BridgeWorldConfig) -> BridgeWorld:
    """The static bridge of ``cfg`` (see the module docstring); the same config gives the same boxes."""
    seeds = np.random.SeedSequence(cfg.seed).spawn(6)
    lamp_seed, sign_seed, gantry_seed, landmark_seed, building_seed, tree_seed = seeds
    section = CrossSection.from_config(cfg)
    length, width = cfg.length_m, section.deck_edge
    ends = np.concatenate([[0.0], pier_positions(cfg), [length]])
    unit_ends = np.concatenate([[0.0], joint_positions(cfg), [length]])
    bank = bank_piers(cfg)
    river_piers, land_piers = ends[1:-1][~bank], ends[1:-1][bank]
    gap = cfg.expansion_gap_m / 2
    pillar_half = cfg.pillar_size_m[0] / 2
    bottom = -(cfg.deck_thickness_m + cfg.clearance_m)
    walk0, walk1 = section.walk
    beam_y = _mirrored(section.road_edge, section.road_edge + _GUARD_BEAM_M[0])
    railing_y = _mirrored(walk1, section.deck_edge)
    rail_top = cfg.curb_height_m + cfg.railing_height_m
    parts = {
        "deck": _spans(unit_ends, gap, [(-width, width)], -cfg.deck_thickness_m, 0.0),
        "approach": np.array([[-cfg.approach_m, -width, bottom, 0.0, width, 0.0],
                              [length, -width, bottom, length + cfg.approach_m, width, 0.0]]),
        "ground": ground_boxes(cfg, width),
        "pier": np.vstack([
            _along(river_piers, cfg.pier_column_m / 2, _mirrored(width / 2 - cfg.pier_column_m / 2,
                                                                   width / 2 + cfg.pier_column_m / 2),
                   bottom, -cfg.deck_thickness_m - _PIER_CAP_M),
            _along(river_piers, cfg.pier_column_m / 2, [(-0.8 * width, 0.8 * width)],
                   -cfg.deck_thickness_m - _PIER_CAP_M, -cfg.deck_thickness_m),
        ]),
        "pillar": _along(ends[1:-1], pillar_half, _mirrored(section.deck_edge - cfg.pillar_size_m[1],
                                                            section.deck_edge), 0.0, cfg.pillar_height_m),
        "median": _spans(unit_ends, gap, [(-section.median, section.median)], 0.0, cfg.median_height_m),
        "curb": _spans(unit_ends, gap, _mirrored(walk0, walk1), 0.0, cfg.curb_height_m),
        "guard_rail": _spans(unit_ends, gap, beam_y, cfg.guard_rail_height_m - _GUARD_BEAM_M[1],
                             cfg.guard_rail_height_m),
        "guard_post": _along(_posts(cfg, cfg.guard_post_spacing_m, gap + _POST_M, unit_ends[1:-1]), _POST_M / 2,
                             _mirrored(section.road_edge + _GUARD_BEAM_M[0], walk0), 0.0, cfg.guard_rail_height_m),
        "railing_post": _along(_posts(cfg, cfg.railing_post_spacing_m, pillar_half + _POST_M, ends[1:-1]),
                               _POST_M / 2, railing_y, cfg.curb_height_m, rail_top),
        "rail": np.vstack([
            _spans(ends, pillar_half, railing_y, rail_top - _RAIL_M, rail_top),
            _spans(ends, pillar_half, railing_y, cfg.curb_height_m + cfg.railing_height_m / 2 - _RAIL_M / 2,
                   cfg.curb_height_m + cfg.railing_height_m / 2 + _RAIL_M / 2),
        ]),
        "lamp": _lamps(cfg, ends, section, np.random.default_rng(lamp_seed)),
        "sign": _signs(cfg, section, np.random.default_rng(sign_seed)),
        "gantry": _gantries(cfg, section, np.random.default_rng(gantry_seed)),
        "landmark": _landmarks(cfg, section, np.random.default_rng(landmark_seed)),
        # A bank pier is one wall across the deck from the ground to the deck underside (no cap beam).
        "bank_pier": _along(land_piers, cfg.bank_pier_wall_m / 2, [(-0.8 * width, 0.8 * width)], bottom,
                            -cfg.deck_thickness_m),
        "screen": _screens(cfg, ends, pillar_half, railing_y, rail_top),
        "building": buildings(cfg, width, np.random.default_rng(building_seed)),
        "tree": street_trees(cfg, section.walk, np.random.default_rng(tree_seed)),
    }
    boxes = np.vstack(list(parts.values()))
    category = np.concatenate([np.full(len(b), _CATEGORY[name], dtype=np.uint8) for name, b in parts.items()])
    return BridgeWorld(boxes=boxes, category=category, extent=np.array([length, width]))


def _screens(
    cfg: BridgeWorldConfig, ends: np.ndarray, pillar_half: float, railing_y: list[tuple[float, float]], top: float
) -> np.ndarray:
    """Protective screens over the bank spans: a panel screen_height_m high on top of the railing, between the
    pillars, over every railing section whose middle lies within bank_length_m of a deck end."""
    if cfg.screen_height_m <= 0:
        return np.zeros((0, 6))
    panels = _spans(ends, pillar_half, railing_y, top, top + cfg.screen_height_m)
    return panels[on_bank(cfg, (panels[:, 0] + panels[:, 3]) / 2)]


def _lamps(cfg: BridgeWorldConfig, ends: np.ndarray, section: CrossSection, rng: np.random.Generator) -> np.ndarray:
    """Median lamp posts at (j + 1/2) / lamps_per_span of every span, each missing with p_lamp_missing: a pole,
    an arm of lamp_arm_m over each carriageway and a lamp head at each arm's end."""
    fraction = (np.arange(cfg.lamps_per_span) + 0.5) / max(cfg.lamps_per_span, 1)
    x = (ends[:-1, None] + fraction[None, :] * cfg.span_length_m).ravel()
    x = x[rng.random(len(x)) >= cfg.p_lamp_missing]
    top, half, reach = cfg.lamp_height_m, _POLE_M / 2, section.median + cfg.lamp_arm_m
    return np.vstack([
        _along(x, half, [(-half, half)], cfg.median_height_m, top),
        _along(x, half / 2, [(-reach, reach)], top - 0.15, top),
        _along(x, 0.3, _mirrored(reach - 0.6, reach), top - 0.35, top - 0.15),
    ])


def _signs(cfg: BridgeWorldConfig, section: CrossSection, rng: np.random.Generator) -> np.ndarray:
    """Signs on the sidewalks: a pole and a plate facing the traffic (thin along x), width and bottom height
    drawn from sign_width_m and sign_height_m, plate height 0.6 x width."""
    count = cfg.n_signs
    x = rng.uniform(0.0, cfg.length_m, count)
    side = rng.choice([-1.0, 1.0], count)
    width = rng.uniform(*cfg.sign_width_m, count)
    low = rng.uniform(*cfg.sign_height_m, count)
    pole_y = section.walk[0] + 0.3
    boxes = []
    for xc, s, w, z in zip(x, side, width, low):
        yc = s * pole_y
        boxes.append([xc - _POST_M / 2, yc - _POST_M / 2, cfg.curb_height_m, xc + _POST_M / 2, yc + _POST_M / 2, z])
        boxes.append([xc - _POST_M / 2, yc - w / 2, z, xc + _POST_M / 2, yc + w / 2, z + 0.6 * w])
    return np.array(boxes).reshape(-1, 6)


def _gantries(cfg: BridgeWorldConfig, section: CrossSection, rng: np.random.Generator) -> np.ndarray:
    """Overhead sign gantries: legs on both sidewalks, a beam across the road at gantry_height_m and, over
    each carriageway, a sign board covering a random part of its lanes."""
    inner, outer = cfg.carriageway_m
    half, top = _GANTRY_MEMBER_M / 2, cfg.gantry_height_m
    boxes = []
    for xc in rng.uniform(0.0, cfg.length_m, cfg.n_gantries):
        leg = section.walk[0] + 0.4
        boxes += [[xc - half, s * leg - half, cfg.curb_height_m, xc + half, s * leg + half, top] for s in (-1, 1)]
        boxes.append([xc - half, -leg - half, top - _GANTRY_MEMBER_M, xc + half, leg + half, top])
        for s in (-1.0, 1.0):
            width = rng.uniform(0.5, 1.0) * (outer - inner)
            y0 = inner + rng.uniform(0.0, outer - inner - width)
            ya, yb = sorted((s * y0, s * (y0 + width)))
            boxes.append([xc + half, ya, _GANTRY_BOARD_FROM * top, xc + half + _POST_M, yb, top - _GANTRY_MEMBER_M])
    return np.array(boxes).reshape(-1, 6)


def _landmarks(cfg: BridgeWorldConfig, section: CrossSection, rng: np.random.Generator) -> np.ndarray:
    """Unique boxes against the railing on the sidewalks (emergency phones, huts, billboards)."""
    count = cfg.n_landmarks
    length = rng.uniform(*cfg.landmark_length_m, count)
    x0 = rng.uniform(0.0, cfg.length_m - length.max(initial=0.0), count)
    side = rng.choice([-1.0, 1.0], count)
    height = rng.uniform(*cfg.landmark_height_m, count)
    walk1 = section.walk[1]
    depth = _LANDMARK_DEPTH * cfg.sidewalk_width_m
    ya = np.where(side > 0, walk1 - depth, -walk1)
    yb = np.where(side > 0, walk1, -walk1 + depth)
    return np.column_stack([x0, ya, np.full(count, cfg.curb_height_m), x0 + length, yb, cfg.curb_height_m + height])


# --------------------------------------------------------------------------- one sequence


def traffic(
    world_cfg: BridgeWorldConfig, drive: BridgeDriveConfig, spec: TransferRouteSpec, rng: np.random.Generator
) -> np.ndarray:
    """(vehicles + parked_vehicles, 6) vehicle boxes of one sequence: moving traffic in every lane except the
    ego lane (the lane centre nearest ``lane_offset_m``), parked vehicles on both shoulders.

    Each vehicle is a truck with chance ``truck_fraction``, else a car, its (length, width, height) the
    nominal size times 1 + U(-jitter, jitter) per side, at a uniform x on the bridge, keeping
    ``vehicle_gap_m`` from the vehicles before it in its lane (rejection sampling).
    """
    section = CrossSection.from_config(world_cfg)
    lanes = lane_centres(world_cfg)
    ego = int(np.argmin(np.abs(lanes - spec.lane_offset_m)))
    moving = np.delete(lanes, ego)
    shoulders = np.array([-section.shoulder, section.shoulder])
    slots = [(moving, spec.vehicles), (shoulders, spec.parked_vehicles)]
    boxes: list[list[float]] = []
    placed: dict[float, list[tuple[float, float]]] = {}
    for centres, count in slots:
        for _ in range(count):
            for _attempt in range(_PLACEMENT_ATTEMPTS):
                nominal = drive.truck_size_m if rng.random() < drive.truck_fraction else drive.car_size_m
                size = np.asarray(nominal) * (1.0 + drive.vehicle_size_jitter * rng.uniform(-1.0, 1.0, 3))
                y = float(centres[rng.integers(len(centres))])
                x0 = rng.uniform(0.0, world_cfg.length_m - size[0])
                taken = placed.setdefault(y, [])
                if all(x0 > b + drive.vehicle_gap_m or x0 + size[0] < a - drive.vehicle_gap_m for a, b in taken):
                    taken.append((x0, x0 + size[0]))
                    boxes.append([x0, y - size[1] / 2, 0.0, x0 + size[0], y + size[1] / 2, size[2]])
                    break
            else:
                raise ValueError(
                    f"could not place {count} vehicles on the bridge with vehicle_gap_m {drive.vehicle_gap_m}; "
                    "lower routes.<seq>.vehicles / parked_vehicles or lengthen the bridge"
                )
    return np.array(boxes).reshape(-1, 6)


def sequence_world(
    world_cfg: BridgeWorldConfig, drive: BridgeDriveConfig, spec: TransferRouteSpec
) -> BridgeWorld:
    """The static bridge with the traffic of the sequence of ``spec``."""
    rng = np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=(TRAFFIC_STREAM,)))
    return build_bridge_world(world_cfg).with_boxes(traffic(world_cfg, drive, spec, rng), "vehicle")


def bridge_route(drive: BridgeDriveConfig, spec: TransferRouteSpec, mount_height_m: float) -> Route:
    """The dense reference trajectory of one sequence, sampled every ``sample_spacing_m`` of path.

    y = ``lane_offset_m`` + a smooth wander (white noise filtered by a Gaussian of sigma
    ``lateral_wander_correlation_m`` of x, scaled to standard deviation ``lateral_wander_sigma_m``) over
    x from ``start_m``, resampled at uniform arc length and cut at ``length_m``; heading along the path.
    Speed ``speed_mps * (1 + speed_variation * u)`` with u a smooth profile (sigma ``speed_correlation_m``)
    scaled to max |u| = 1; stamps integrate ds / v from 0 s.
    """
    wander_seed, speed_seed = np.random.SeedSequence(spec.seed, spawn_key=(ROUTE_STREAM,)).spawn(2)
    spacing = drive.sample_spacing_m
    x = spec.start_m + np.arange(int(np.ceil(spec.length_m / spacing)) + 1) * spacing
    wander = drive.lateral_wander_sigma_m * smooth_noise(
        len(x), drive.lateral_wander_correlation_m / spacing, np.random.default_rng(wander_seed)
    )
    xy = resample_polyline(np.column_stack([x, spec.lane_offset_m + wander]), spacing, spec.length_m)
    profile = smooth_noise(len(xy), drive.speed_correlation_m / spacing, np.random.default_rng(speed_seed))
    speed = spec.speed_mps * (1.0 + spec.speed_variation * profile / np.abs(profile).max())
    step = np.diff(path_length(xy))
    stamps = np.concatenate([[0.0], np.cumsum(step / (0.5 * (speed[1:] + speed[:-1])))])
    return Route(np.column_stack([xy, polyline_heading(xy)]), stamps, mount_height_m)


def simulate_transfer_sequence(
    world_cfg: BridgeWorldConfig,
    drive: BridgeDriveConfig,
    spec: TransferRouteSpec,
    trajectory_spacing_m: float,
    lidar_cfg: LidarConfig,
    odometry_cfg: OdometryConfig,
    out_dir: str | Path,
    name: str = "",
    progress: bool = True,
) -> dict:
    """Write one bridge sequence (keyframes.parquet and scans/, the standard format) to ``out_dir``.

    One range image per keyframe (every ``trajectory_spacing_m`` of path) is ray-cast in the bridge with
    the sequence's traffic; ``frame_id`` is the keyframe's index into the dense trajectory, ``stamp`` its
    time in seconds, odometry from ``odometry_cfg`` as for the library sequences. The same arguments give
    byte-identical files. Summary keys: keyframes, length_m, duration_s, boxes, vehicles, seconds.
    """
    started = time.perf_counter()
    out_dir = Path(out_dir)
    world = sequence_world(world_cfg, drive, spec)
    lidar = RaycastLidar(*world.mesh(), lidar_cfg)
    route = bridge_route(drive, spec, lidar_cfg.mount_height_m)
    index = arc_length_samples(route.poses[:, :2], trajectory_spacing_m)
    if odometry_cfg.kind == "drift":
        rng = np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=(ODOMETRY_STREAM,)))
        odometry = drift_odometry(route.poses[index], odometry_cfg.drift, rng)
    else:
        odometry = kiss_icp_odometry(
            route, index, lidar, odometry_cfg.kiss_icp,
            lambda frame: np.random.default_rng([spec.seed, frame, KISS_STREAM]), progress,
        )
    out_dir.mkdir(parents=True, exist_ok=True)
    writer = RangeImageWriter(out_dir / "scans", len(index), lidar.elevation, lidar.azimuth)
    for k, frame in enumerate(progress_bar(index, desc=f"ray-cast {name}", unit="scan", disable=not progress)):
        writer.write(k, lidar.scan(route.poses[frame], np.random.default_rng([spec.seed, k])))
    writer.close()
    table = keyframe_table(
        index, route.stamps[index], route.sensor_poses(index), sensor_poses(odometry, lidar_cfg.mount_height_m)
    )
    write_keyframes(table, out_dir / "keyframes.parquet")
    return {
        "keyframes": int(len(index)),
        "length_m": route.length_m,
        "duration_s": float(route.stamps[-1]),
        "boxes": int(len(world.boxes)),
        "vehicles": int((world.category == _CATEGORY["vehicle"]).sum()),
        "seconds": time.perf_counter() - started,
    }
