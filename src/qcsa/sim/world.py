"""The library-stacks world: axis-aligned boxes, their triangle mesh and the drive graph.

Frame: the room spans ``[0, Lx] x [0, Ly]`` on the floor ``z = 0`` up to the
ceiling; all lengths are metres. Rows of double-sided shelving run along x.
Each row is split into segments (``bays_per_segment``) by cross corridors
running along y, consecutive rows are separated by aisles, and a perimeter
corridor runs between the row ends and the walls::

    y  perimeter corridor
    ^  ===== row ==== | ====== row ====== | ==== row ====
    |     aisle       x-corridor          x-corridor
    |  ===== row ==== | ====== row ====== | ==== row ====
    +--> x

A row is two shelf sides of ``shelf_depth_m`` back to back with a back panel
between them; books fill the bays in runs, and fixtures hang from the ceiling
at irregular positions (above every shelf, so the drive lines stay free). The
robot drives on the lane lines of the drive graph: aisle centres and corridor
centres; graph nodes are their intersections.

What differs between sequences of the same world is drawn from each sequence's
own generator (see :mod:`qcsa.sim.generate`): :func:`changed_world` removes book
runs, pushes others in or pulls them out and moves objects (``cfg.changes``);
:func:`dynamic_boxes` places people and carts beside the drive lanes
(``cfg.dynamic``), cast together with the world's mesh.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from qcsa.config import WorldConfig

#: Names of the box categories; ``LibraryWorld.category`` indexes this tuple.
CATEGORIES = (
    "upright", "board", "back_panel", "book", "top_item", "object", "landmark", "wall_feature", "ceiling_fixture"
)
_CATEGORY = {name: i for i, name in enumerate(CATEGORIES)}

# Corner c of a box takes hi/lo per axis from bits (x: bit 0, y: bit 1, z: bit 2).
_CORNER_BITS = ((np.arange(8)[:, None] >> np.arange(3)[None, :]) & 1).astype(bool)
# Two triangles per face, as corner indices.
_BOX_TRIANGLES = np.array(
    [
        [0, 1, 3], [0, 3, 2],  # z = lo
        [4, 6, 7], [4, 7, 5],  # z = hi
        [0, 4, 5], [0, 5, 1],  # y = lo
        [2, 3, 7], [2, 7, 6],  # y = hi
        [0, 2, 6], [0, 6, 4],  # x = lo
        [1, 5, 7], [1, 7, 3],  # x = hi
    ],
    dtype=np.uint32,
)
# Object kinds placed off the drive lines, and the most boxes in one box stack.
_OBJECT_KINDS = ("table", "cart", "stack")
_MAX_STACK = 3
# Candidate positions drawn per placement round, per item still missing, and the number of rounds.
_CANDIDATES_PER_ITEM = 64
_PLACEMENT_ROUNDS = 20


def box_mesh(boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(K, 6) boxes (xmin, ymin, zmin, xmax, ymax, zmax) -> float32 (8K, 3) vertices, uint32 (12K, 3) triangles."""
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 6)
    vertices = np.where(_CORNER_BITS[None], boxes[:, None, 3:], boxes[:, None, :3])
    offsets = (8 * np.arange(len(boxes), dtype=np.uint32))[:, None, None]
    triangles = _BOX_TRIANGLES[None] + offsets
    return vertices.reshape(-1, 3).astype(np.float32), triangles.reshape(-1, 3)


@dataclass(frozen=True)
class DriveGraph:
    """Lane graph: nodes (V, 2) in metres, undirected edges (E, 2) node indices, aisle flag per edge."""

    nodes: np.ndarray
    edges: np.ndarray
    is_aisle: np.ndarray

    def segments(self) -> np.ndarray:
        """(E, 4) lane segments x0, y0, x1, y1 in metres."""
        return np.concatenate([self.nodes[self.edges[:, 0]], self.nodes[self.edges[:, 1]]], axis=1)


@dataclass(frozen=True)
class LibraryWorld:
    """The world: boxes (K, 6) in metres with a category index each, the room size and the drive graph.

    ``extent`` is (Lx, Ly, ceiling height). The room shell (floor, walls and
    ceiling) is the faces of the box ``[0, Lx] x [0, Ly] x [0, ceiling]``; it is
    part of :meth:`mesh` but not of ``boxes``. ``group`` (K,) int64 names the
    item a box belongs to within its category: the book run of a book, the
    placed item (object, landmark, wall feature) of its boxes; -1 for the rest.
    """

    boxes: np.ndarray
    category: np.ndarray
    extent: np.ndarray
    graph: DriveGraph
    group: np.ndarray

    def footprints(self) -> tuple[np.ndarray, np.ndarray]:
        """Top view: (K, 4) xmin, ymin, xmax, ymax per box and (K,) category names."""
        return self.boxes[:, [0, 1, 3, 4]], np.asarray(CATEGORIES)[self.category]

    def mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """float32 (8(K+1), 3) vertices and uint32 (12(K+1), 3) triangles of the boxes and the room shell."""
        shell = np.concatenate([[0.0, 0.0, 0.0], self.extent])
        return box_mesh(np.vstack([self.boxes, shell]))


@dataclass(frozen=True)
class _Layout:
    """Row and segment placement derived from the config (metres)."""

    segment_x0: np.ndarray  # (S,) start of each row segment along x
    segment_bays: np.ndarray  # (S,)
    row_y0: np.ndarray  # (R,) lower edge of each row
    row_depth: float
    size_x: float
    size_y: float

    @classmethod
    def from_config(cls, cfg: WorldConfig) -> "_Layout":
        bays = np.asarray(cfg.bays_per_segment, dtype=np.int64)
        lengths = bays * cfg.bay_width_m
        starts = cfg.perimeter_m + np.concatenate([[0.0], np.cumsum(lengths[:-1] + cfg.cross_corridor_m)])
        depth = 2 * cfg.shelf_depth_m + cfg.back_panel_m
        rows = cfg.perimeter_m + np.arange(cfg.n_rows) * (depth + cfg.aisle_width_m)
        return cls(
            segment_x0=starts,
            segment_bays=bays,
            row_y0=rows,
            row_depth=depth,
            size_x=float(starts[-1] + lengths[-1] + cfg.perimeter_m),
            size_y=float(rows[-1] + depth + cfg.perimeter_m),
        )

    def unit_footprints(self, bay_width: float) -> np.ndarray:
        """(R * S, 4) footprint of every row segment, row-major."""
        x0 = np.tile(self.segment_x0, len(self.row_y0))
        x1 = x0 + np.tile(self.segment_bays * bay_width, len(self.row_y0))
        y0 = np.repeat(self.row_y0, len(self.segment_x0))
        return np.column_stack([x0, y0, x1, y0 + self.row_depth])


def drive_graph(cfg: WorldConfig) -> DriveGraph:
    """Lane grid: x lanes at the perimeter and aisle centres, y lanes at the perimeter and cross-corridor centres."""
    layout = _Layout.from_config(cfg)
    half = cfg.perimeter_m / 2
    segment_ends = layout.segment_x0 + layout.segment_bays * cfg.bay_width_m
    xs = np.concatenate([[half], segment_ends[:-1] + cfg.cross_corridor_m / 2, [layout.size_x - half]])
    aisles = layout.row_y0[:-1] + layout.row_depth + cfg.aisle_width_m / 2
    ys = np.concatenate([[half], aisles, [layout.size_y - half]])
    ix, iy = np.meshgrid(np.arange(len(xs)), np.arange(len(ys)), indexing="ij")
    nodes = np.column_stack([xs[ix.ravel()], ys[iy.ravel()]])
    index = np.arange(len(nodes)).reshape(len(xs), len(ys))
    along_x = np.column_stack([index[:-1].ravel(), index[1:].ravel()])
    along_y = np.column_stack([index[:, :-1].ravel(), index[:, 1:].ravel()])
    lane_is_aisle = np.zeros(len(ys), dtype=bool)
    lane_is_aisle[1:-1] = True
    is_aisle = np.concatenate([np.broadcast_to(lane_is_aisle, index[:-1].shape).ravel(), np.zeros(len(along_y), bool)])
    return DriveGraph(nodes=nodes, edges=np.vstack([along_x, along_y]), is_aisle=is_aisle)


def build_library_world(cfg: WorldConfig) -> LibraryWorld:
    """Build the deterministic world for ``cfg`` (one generator seeded with ``cfg.seed``)."""
    rng = np.random.default_rng(cfg.seed)
    layout = _Layout.from_config(cfg)
    graph = drive_graph(cfg)
    heights = _unit_heights(cfg, layout, rng)
    shelving = _shelving(cfg, layout, heights)
    parts = [
        (*shelving, np.full(len(shelving[0]), -1)),
        _books(cfg, layout, heights, rng),
        (*_top_items(cfg, layout, heights, rng), np.full(len(layout.row_y0) * cfg.top_items_per_row, -1)),
        (*_ceiling_fixtures(cfg, layout, rng), np.full(cfg.n_ceiling_fixtures, -1)),
    ]
    occupied = layout.unit_footprints(cfg.bay_width_m)
    lanes = graph.segments()
    for name, placer in (("wall_feature", _wall_features), ("landmark", _landmarks), ("object", _objects)):
        boxes, footprints, owner = placer(cfg, layout, lanes, occupied, rng)
        parts.append((boxes, np.full(len(boxes), _CATEGORY[name], dtype=np.uint8), owner))
        occupied = np.vstack([occupied, footprints])
    return LibraryWorld(
        boxes=np.vstack([p[0] for p in parts]),
        category=np.concatenate([p[1] for p in parts]),
        extent=np.array([layout.size_x, layout.size_y, cfg.ceiling_m]),
        graph=graph,
        group=np.concatenate([p[2] for p in parts]).astype(np.int64),
    )


# --------------------------------------------------------------------------- shelving and books


def _unit_heights(cfg: WorldConfig, layout: _Layout, rng: np.random.Generator) -> np.ndarray:
    """(R, S) unit height per row segment: nominal, or +- jitter with chance p_unit_tall."""
    shape = (len(layout.row_y0), len(layout.segment_x0))
    changed = rng.random(shape) < cfg.p_unit_tall
    sign = rng.choice([-1.0, 1.0], size=shape)
    return cfg.unit_height_m + changed * sign * cfg.unit_height_jitter_m


def _board_bottoms(cfg: WorldConfig, heights: np.ndarray) -> np.ndarray:
    """(..., levels + 1) bottom z of each board for unit heights (...): one under every level, one on top."""
    spacing = (heights - cfg.member_thickness_m) / cfg.shelf_levels
    return spacing[..., None] * np.arange(cfg.shelf_levels + 1)


def _shelving(cfg: WorldConfig, layout: _Layout, heights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Uprights at every bay boundary, a back panel and the boards of both sides of every row segment."""
    t, d, w = cfg.member_thickness_m, cfg.shelf_depth_m, cfg.bay_width_m
    n_rows, n_segments = heights.shape
    row = np.repeat(np.arange(n_rows), n_segments)
    segment = np.tile(np.arange(n_segments), n_rows)
    x0 = layout.segment_x0[segment]
    x1 = x0 + layout.segment_bays[segment] * w
    y0 = layout.row_y0[row]
    h = heights[row, segment]

    # Uprights: bay boundaries b = 0..bays, clipped to the segment.
    counts = layout.segment_bays[segment] + 1
    unit = np.repeat(np.arange(len(row)), counts)
    boundary = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    centre = x0[unit] + boundary * w
    uprights = np.column_stack(
        [
            np.maximum(centre - t / 2, x0[unit]),
            y0[unit],
            np.zeros(len(unit)),
            np.minimum(centre + t / 2, x1[unit]),
            y0[unit] + layout.row_depth,
            h[unit],
        ]
    )
    back = np.column_stack([x0, y0 + d, np.zeros_like(x0), x1, y0 + d + cfg.back_panel_m, h])

    # Boards: (unit, side, board); side 0 = lower y half, side 1 = upper y half.
    bottoms = _board_bottoms(cfg, h)  # (U, levels + 1)
    side_y0 = np.stack([y0, y0 + d + cfg.back_panel_m], axis=1)  # (U, 2)
    shape = (len(row), 2, cfg.shelf_levels + 1)
    z0 = np.broadcast_to(bottoms[:, None, :], shape)
    by0 = np.broadcast_to(side_y0[:, :, None], shape)
    bx0 = np.broadcast_to(x0[:, None, None], shape)
    bx1 = np.broadcast_to(x1[:, None, None], shape)
    boards = np.stack([bx0, by0, z0, bx1, by0 + d, z0 + t], axis=-1).reshape(-1, 6)

    boxes = np.vstack([uprights, back, boards])
    category = np.concatenate(
        [
            np.full(len(uprights), _CATEGORY["upright"]),
            np.full(len(back), _CATEGORY["back_panel"]),
            np.full(len(boards), _CATEGORY["board"]),
        ]
    ).astype(np.uint8)
    return boxes, category


def _books(
    cfg: WorldConfig, layout: _Layout, heights: np.ndarray, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Books on every level of every bay face, copied from random templates with dropout, gaps and setback:
    (boxes, categories, run id of each book, unique over the world).

    A template fills one bay face (all levels) left to right with books of random
    width. Consecutive books form runs (a series or a subject section) of
    ``book_run_length`` books that share a depth, a recess behind the shelf
    front of U(0, book_setback_m) and a height fraction, each book's height
    varying by U(-book_height_jitter, +book_height_jitter) around it (clipped
    to ``book_height_fraction``). Bay faces take the templates in a random
    order, each template equally often, so ``n_book_templates`` >= the number
    of bay faces gives every face its own books. Each book is then missing
    with ``p_book_missing`` and each level has an empty run with ``p_gap_run``.
    """
    t, w, levels = cfg.member_thickness_m, cfg.bay_width_m, cfg.shelf_levels
    interior = w - t
    slots = int(np.ceil(interior / cfg.book_width_m[0]))
    n_templates = cfg.n_book_templates
    shape_tpl = (n_templates, levels, slots)
    tpl_width = rng.uniform(*cfg.book_width_m, size=shape_tpl)
    tpl_end = np.cumsum(tpl_width, axis=2)
    tpl_valid = tpl_end <= interior
    run_low, run_high = cfg.book_run_length
    run_end = np.cumsum(rng.integers(run_low, run_high + 1, size=shape_tpl), axis=2)
    starts = np.zeros((n_templates, levels, slots + 1), dtype=bool)
    np.put_along_axis(starts, np.minimum(run_end, slots), True, axis=2)
    run = np.cumsum(starts[..., :slots], axis=2)  # (T, levels, slots) run index of each book slot
    low, high = cfg.book_height_fraction
    run_height = np.take_along_axis(rng.uniform(low, high, size=shape_tpl), run, axis=2)
    jitter = rng.uniform(-cfg.book_height_jitter, cfg.book_height_jitter, size=shape_tpl)
    tpl_height = np.clip(run_height + jitter, low, high)
    tpl_depth = np.take_along_axis(rng.uniform(*cfg.book_depth_m, size=shape_tpl), run, axis=2)
    tpl_setback = np.take_along_axis(rng.uniform(0.0, cfg.book_setback_m, size=shape_tpl), run, axis=2)

    # Bay faces, ordered (row, segment, bay, side).
    n_rows, n_segments = heights.shape
    bays = layout.segment_bays
    unit_of_bay_row = np.repeat(np.arange(n_segments), bays)  # segment of each bay within a row
    bay_in_segment = np.arange(bays.sum()) - np.repeat(np.cumsum(bays) - bays, bays)
    row = np.repeat(np.arange(n_rows), 2 * bays.sum())
    segment = np.tile(np.repeat(unit_of_bay_row, 2), n_rows)
    bay = np.tile(np.repeat(bay_in_segment, 2), n_rows)
    side = np.tile([0, 1], n_rows * bays.sum())
    n_faces = len(row)

    template = rng.permutation(n_faces) % n_templates
    missing = rng.random((n_faces, levels, slots)) < cfg.p_book_missing
    has_gap = rng.random((n_faces, levels)) < cfg.p_gap_run
    gap_length = rng.uniform(*cfg.gap_run_m, size=(n_faces, levels))
    gap_start = rng.random((n_faces, levels)) * np.maximum(interior - gap_length, 0.0)

    width = tpl_width[template]
    end = tpl_end[template]
    start = end - width
    in_gap = has_gap[..., None] & (end > gap_start[..., None]) & (start < (gap_start + gap_length)[..., None])
    keep = tpl_valid[template] & ~missing & ~in_gap

    h = heights[row, segment]
    bottoms = _board_bottoms(cfg, h)[:, :levels] + t  # (F, levels) top of the board under each level
    clearance = (h - t) / levels - t  # (F,)
    face_x = layout.segment_x0[segment] + bay * w + t / 2
    front = np.where(side == 0, layout.row_y0[row], layout.row_y0[row] + layout.row_depth)
    inward = np.where(side == 0, 1.0, -1.0)  # direction from the aisle-facing front into the shelf

    setback = tpl_setback[template]
    depth = np.minimum(tpl_depth[template], cfg.shelf_depth_m - setback)
    shape = (n_faces, levels, slots)
    x0 = face_x[:, None, None] + start
    ya = front[:, None, None] + inward[:, None, None] * setback
    yb = ya + inward[:, None, None] * depth
    z0 = np.broadcast_to(bottoms[..., None], shape)
    z1 = z0 + tpl_height[template] * clearance[:, None, None]
    books = np.stack(
        [x0, np.minimum(ya, yb), z0, x0 + width, np.maximum(ya, yb), z1], axis=-1
    )[keep]
    face_level = np.arange(n_faces)[:, None, None] * levels + np.arange(levels)[None, :, None]
    run_id = (face_level * (slots + 1) + run[template])[keep]
    return books, np.full(len(books), _CATEGORY["book"], dtype=np.uint8), run_id


def _top_items(
    cfg: WorldConfig, layout: _Layout, heights: np.ndarray, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """``top_items_per_row`` boxes lying on top of random row segments of every row."""
    n_rows, n_segments = heights.shape
    count = n_rows * cfg.top_items_per_row
    row = np.repeat(np.arange(n_rows), cfg.top_items_per_row)
    segment = rng.integers(n_segments, size=count)
    size = rng.uniform(*cfg.top_item_size_m, size=(count, 3))
    size[:, 1] = np.minimum(size[:, 1], layout.row_depth)
    length = layout.segment_bays[segment] * cfg.bay_width_m
    x0 = layout.segment_x0[segment] + rng.random(count) * np.maximum(length - size[:, 0], 0.0)
    y0 = layout.row_y0[row] + rng.random(count) * (layout.row_depth - size[:, 1])
    z0 = heights[row, segment]
    boxes = np.column_stack([x0, y0, z0, x0 + size[:, 0], y0 + size[:, 1], z0 + size[:, 2]])
    return boxes, np.full(count, _CATEGORY["top_item"], dtype=np.uint8)


def _ceiling_fixtures(cfg: WorldConfig, layout: _Layout, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``n_ceiling_fixtures`` light fittings, ducts and signs hanging from the ceiling at irregular positions.

    Each is a box of length ``ceiling_fixture_length_m`` along x or y (equally
    likely), width ``ceiling_fixture_width_m`` across it, hanging
    ``ceiling_fixture_drop_m`` below the ceiling, with a uniform centre inside
    the room (clipped to the walls). They sit above every shelf and item.
    """
    count = cfg.n_ceiling_fixtures
    length = rng.uniform(*cfg.ceiling_fixture_length_m, size=count)
    width = rng.uniform(*cfg.ceiling_fixture_width_m, size=count)
    along_x = rng.random(count) < 0.5
    half = np.column_stack([np.where(along_x, length, width), np.where(along_x, width, length)]) / 2
    centre = rng.random((count, 2)) * [layout.size_x, layout.size_y]
    low = np.maximum(centre - half, 0.0)
    high = np.minimum(centre + half, [layout.size_x, layout.size_y])
    bottom = cfg.ceiling_m - rng.uniform(*cfg.ceiling_fixture_drop_m, size=count)
    boxes = np.column_stack([low, bottom, high, np.full(count, cfg.ceiling_m)])
    return boxes, np.full(count, _CATEGORY["ceiling_fixture"], dtype=np.uint8)


# --------------------------------------------------------------------------- free-standing items


def _rect_gap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N, M) Euclidean gap between axis-aligned rectangles a (N, 4) and b (M, 4), 0 where they touch."""
    dx = np.maximum(0.0, np.maximum(a[:, None, 0] - b[None, :, 2], b[None, :, 0] - a[:, None, 2]))
    dy = np.maximum(0.0, np.maximum(a[:, None, 1] - b[None, :, 3], b[None, :, 1] - a[:, None, 3]))
    return np.hypot(dx, dy)


def _place(
    count: int,
    draw: Callable[[int], np.ndarray],
    layout: _Layout,
    lanes: np.ndarray,
    occupied: np.ndarray,
    clearance: float,
    what: str,
) -> np.ndarray:
    """Footprints (count, 4) drawn by ``draw(n)`` that lie in the room, keep ``clearance`` from every lane
    segment and overlap neither ``occupied`` nor each other (rejection sampling, first come first served)."""
    lane_boxes = np.column_stack(
        [np.minimum(lanes[:, 0], lanes[:, 2]), np.minimum(lanes[:, 1], lanes[:, 3]),
         np.maximum(lanes[:, 0], lanes[:, 2]), np.maximum(lanes[:, 1], lanes[:, 3])]
    )
    accepted: list[np.ndarray] = []
    for _ in range(_PLACEMENT_ROUNDS):
        if len(accepted) == count:
            break
        candidates = draw(_CANDIDATES_PER_ITEM * (count - len(accepted)))
        inside = (
            (candidates[:, 0] >= 0) & (candidates[:, 1] >= 0)
            & (candidates[:, 2] <= layout.size_x) & (candidates[:, 3] <= layout.size_y)
        )
        free = inside & (_rect_gap(candidates, lane_boxes).min(axis=1) >= clearance)
        if len(occupied):
            free &= (_rect_gap(candidates, occupied) > 0).all(axis=1)
        for footprint in candidates[free]:
            if len(accepted) == count:
                break
            if not accepted or (_rect_gap(footprint[None], np.array(accepted)) > 0).all():
                accepted.append(footprint)
    if len(accepted) < count:
        raise ValueError(
            f"could not place {count} {what}s off the drive lines (placed {len(accepted)}); "
            "lower the count or their size, or widen the corridors"
        )
    return np.array(accepted).reshape(-1, 4)


def _random_footprints(
    layout: _Layout, side_range: list[float], rng: np.random.Generator
) -> Callable[[int], np.ndarray]:
    """A draw(n) returning (n, 4) footprints with uniform centres in the room and sides in side_range."""

    def draw(n: int) -> np.ndarray:
        centre = rng.random((n, 2)) * [layout.size_x, layout.size_y]
        half = rng.uniform(*side_range, size=(n, 2)) / 2
        return np.hstack([centre - half, centre + half])

    return draw


def _wall_features(
    cfg: WorldConfig, layout: _Layout, lanes: np.ndarray, occupied: np.ndarray, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Boxes standing against the four walls: (boxes, footprints, feature index of each box)."""

    def draw(n: int) -> np.ndarray:
        wall = rng.integers(4, size=n)  # 0: y = 0, 1: y = Ly, 2: x = 0, 3: x = Lx
        length = rng.uniform(*cfg.wall_feature_length_m, size=n)
        depth = rng.uniform(*cfg.wall_feature_depth_m, size=n)
        along = rng.random(n)
        wall_length = np.where(wall < 2, layout.size_x, layout.size_y)
        a0 = along * (wall_length - length)
        d0 = np.where(wall % 2 == 0, 0.0, np.where(wall < 2, layout.size_y, layout.size_x) - depth)
        along_x = wall < 2
        x0 = np.where(along_x, a0, d0)
        y0 = np.where(along_x, d0, a0)
        return np.column_stack([x0, y0, x0 + np.where(along_x, length, depth), y0 + np.where(along_x, depth, length)])

    footprints = _place(cfg.wall_features, draw, layout, lanes, occupied, cfg.drive_clearance_m, "wall feature")
    height = rng.uniform(*cfg.wall_feature_height_m, size=len(footprints))
    return _extrude(footprints, height), footprints, np.arange(len(footprints))


def _landmarks(
    cfg: WorldConfig, layout: _Layout, lanes: np.ndarray, occupied: np.ndarray, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tall kiosks or cabinets off the drive lines: (boxes, footprints, landmark index of each box)."""
    draw = _random_footprints(layout, cfg.landmark_footprint_m, rng)
    footprints = _place(cfg.n_landmarks, draw, layout, lanes, occupied, cfg.drive_clearance_m, "landmark")
    height = rng.uniform(*cfg.landmark_height_m, size=len(footprints))
    return _extrude(footprints, height), footprints, np.arange(len(footprints))


def _objects(
    cfg: WorldConfig, layout: _Layout, lanes: np.ndarray, occupied: np.ndarray, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tables, carts and box stacks off the drive lines: (boxes, footprints, object index of each box)."""
    draw = _random_footprints(layout, cfg.object_footprint_m, rng)
    footprints = _place(cfg.n_objects, draw, layout, lanes, occupied, cfg.drive_clearance_m, "object")
    height = rng.uniform(*cfg.object_height_m, size=len(footprints))
    kind = rng.integers(len(_OBJECT_KINDS), size=len(footprints))
    stack_count = rng.integers(1, _MAX_STACK + 1, size=len(footprints))
    stack_sides = rng.uniform(*cfg.object_footprint_m, size=(len(footprints), _MAX_STACK, 2))
    boxes = [np.zeros((0, 6))]
    t = cfg.member_thickness_m
    for fp, h, k, n, sides in zip(footprints, height, kind, stack_count, stack_sides):
        name = _OBJECT_KINDS[k]
        if name == "stack":
            boxes.append(_stack(fp, h, sides[:n]))
        else:
            slabs = [h] if name == "table" else [h / 2, h]
            boxes.append(_legged(fp, slabs, t))
    owner = np.repeat(np.arange(len(footprints)), [len(b) for b in boxes[1:]])
    return np.vstack(boxes), footprints, owner


def _extrude(footprints: np.ndarray, height: np.ndarray) -> np.ndarray:
    """(N, 6) boxes from floor to ``height`` over (N, 4) footprints."""
    zeros = np.zeros(len(footprints))
    return np.column_stack([footprints[:, :2], zeros, footprints[:, 2:], height])


def _legged(footprint: np.ndarray, slab_tops: list[float], t: float) -> np.ndarray:
    """A table or cart: four square legs of side t and a slab of thickness t at each height in slab_tops."""
    x0, y0, x1, y1 = footprint
    top = max(slab_tops)
    legs = [[x, y, 0.0, x + t, y + t, top - t] for x in (x0, x1 - t) for y in (y0, y1 - t)]
    slabs = [[x0, y0, z - t, x1, y1, z] for z in slab_tops]
    return np.array(legs + slabs)


def _stack(footprint: np.ndarray, height: float, sides: np.ndarray) -> np.ndarray:
    """A pile of len(sides) boxes of equal height, centred on the footprint: the bottom one fills it, each
    upper one has the drawn (n, 2) side lengths capped by the box below."""
    count = len(sides)
    centre = (footprint[:2] + footprint[2:]) / 2
    half = np.minimum.accumulate(np.vstack([footprint[2:] - footprint[:2], sides[1:]]), axis=0) / 2
    z = height * np.arange(count) / count
    return np.column_stack([centre - half, z, centre + half, z + height / count])


# --------------------------------------------------------------------------- what differs between sequences


def _item_footprints(world: LibraryWorld, names: tuple[str, ...]) -> np.ndarray:
    """(N, 4) xy bounds of every box of the named categories."""
    selected = np.isin(world.category, [_CATEGORY[name] for name in names])
    return world.boxes[selected][:, [0, 1, 3, 4]]


def _footprints_of_size(layout: _Layout, size: np.ndarray, rng: np.random.Generator) -> Callable[[int], np.ndarray]:
    """A draw(n) returning (n, 4) footprints of the (2,) ``size`` with uniform centres in the room."""

    def draw(n: int) -> np.ndarray:
        centre = rng.random((n, 2)) * [layout.size_x, layout.size_y]
        return np.hstack([centre - size / 2, centre + size / 2])

    return draw


def changed_world(world: LibraryWorld, cfg: WorldConfig, rng: np.random.Generator) -> LibraryWorld:
    """The world as one sequence sees it (``cfg.changes``; ``world`` itself when every chance is 0).

    Each book run is absent with ``p_run_removed``; each remaining run, with
    ``p_run_moved``, is pushed in or pulled out by U(-run_move_m, run_move_m)
    metres along the shelf depth, clipped so that every book of the run stays
    between the shelf front and the back panel. Each object (all its boxes)
    stands elsewhere with ``p_object_moved``: a uniform new place in the room
    keeping ``drive_clearance_m`` from the drive lines and free of the shelving,
    the wall features, the landmarks and the other objects.
    """
    changes = cfg.changes
    if not (changes.p_run_removed or changes.p_run_moved or changes.p_object_moved):
        return world
    layout = _Layout.from_config(cfg)
    boxes = world.boxes.copy()
    keep = np.ones(len(boxes), dtype=bool)

    book = np.flatnonzero(world.category == _CATEGORY["book"])
    runs, run_of_book = np.unique(world.group[book], return_inverse=True)
    removed = rng.random(len(runs)) < changes.p_run_removed
    moved = ~removed & (rng.random(len(runs)) < changes.p_run_moved)
    shift = rng.uniform(-changes.run_move_m, changes.run_move_m, size=len(runs))
    books = boxes[book]
    row = np.searchsorted(layout.row_y0, books[:, 1], side="right") - 1
    upper_side = books[:, 1] >= layout.row_y0[row] + cfg.shelf_depth_m  # the side facing +y
    front = np.where(upper_side, layout.row_y0[row] + layout.row_depth, layout.row_y0[row])
    inward = np.where(upper_side, -1.0, 1.0)
    setback = np.where(upper_side, front - books[:, 4], books[:, 1] - front)
    deepest = cfg.shelf_depth_m - setback - (books[:, 4] - books[:, 1])
    low, high = np.full(len(runs), -np.inf), np.full(len(runs), np.inf)
    np.maximum.at(low, run_of_book, -setback)
    np.minimum.at(high, run_of_book, deepest)
    step = (np.where(moved, np.clip(shift, low, high), 0.0)[run_of_book]) * inward
    boxes[book, 1] += step
    boxes[book, 4] += step
    keep[book[removed[run_of_book]]] = False

    is_object = world.category == _CATEGORY["object"]
    owner = world.group[is_object]
    object_rows = np.flatnonzero(is_object)
    footprints = np.array([
        [*boxes[object_rows[owner == i]][:, :2].min(axis=0), *boxes[object_rows[owner == i]][:, 3:5].max(axis=0)]
        for i in range(owner.max() + 1 if len(owner) else 0)
    ]).reshape(-1, 4)
    fixed = np.vstack([layout.unit_footprints(cfg.bay_width_m), _item_footprints(world, ("wall_feature", "landmark"))])
    lanes = world.graph.segments()
    for i in np.flatnonzero(rng.random(len(footprints)) < changes.p_object_moved):
        draw = _footprints_of_size(layout, footprints[i, 2:] - footprints[i, :2], rng)
        others = np.delete(footprints, i, axis=0)
        new = _place(1, draw, layout, lanes, np.vstack([fixed, others]), cfg.drive_clearance_m, "moved object")[0]
        offset = new[:2] - footprints[i, :2]
        rows = object_rows[owner == i]
        boxes[rows, 0] += offset[0]
        boxes[rows, 3] += offset[0]
        boxes[rows, 1] += offset[1]
        boxes[rows, 4] += offset[1]
        footprints[i] = new
    return LibraryWorld(boxes[keep], world.category[keep], world.extent, world.graph, world.group[keep])


def dynamic_boxes(world: LibraryWorld, cfg: WorldConfig, rng: np.random.Generator) -> np.ndarray:
    """(N, 6) boxes of the people and carts of one epoch (``cfg.dynamic``), metres.

    Each stands beside a lane drawn with probability proportional to its
    length, at a uniform position along it, on a random side, its near side a
    gap U(lane_gap_m) from the lane centre line, its length along the lane and
    its width across it uniform in their ranges. It keeps at least
    ``lane_gap_m[0]`` from every lane (so the robot, near the centre lines,
    never drives through it) and overlaps neither the shelving, the wall
    features, landmarks and objects of ``world`` nor another person or cart.
    A person is one box from the floor; a cart is four legs and two shelves.
    """
    dyn = cfg.dynamic
    layout = _Layout.from_config(cfg)
    lanes = world.graph.segments()
    along = lanes[:, 2:] - lanes[:, :2]
    lane_length = np.linalg.norm(along, axis=1)
    direction = along / lane_length[:, None]
    normal = np.column_stack([-direction[:, 1], direction[:, 0]])

    def draw_beside_lanes(length_m: list[float], width_m: list[float]) -> Callable[[int], np.ndarray]:
        def draw(n: int) -> np.ndarray:
            lane = rng.choice(len(lanes), size=n, p=lane_length / lane_length.sum())
            length, width = rng.uniform(*length_m, size=n), rng.uniform(*width_m, size=n)
            offset = rng.choice([-1.0, 1.0], size=n) * (rng.uniform(*dyn.lane_gap_m, size=n) + width / 2)
            centre = (lanes[lane, :2] + direction[lane] * (rng.random(n) * lane_length[lane])[:, None]
                      + normal[lane] * offset[:, None])
            half = (np.abs(direction[lane]) * length[:, None] + np.abs(normal[lane]) * width[:, None]) / 2
            return np.hstack([centre - half, centre + half])

        return draw

    occupied = np.vstack([
        layout.unit_footprints(cfg.bay_width_m), _item_footprints(world, ("wall_feature", "landmark", "object"))
    ])
    clearance = dyn.lane_gap_m[0]
    people = _place(dyn.n_people, draw_beside_lanes(dyn.person_length_m, dyn.person_width_m), layout, lanes,
                    occupied, clearance, "person")
    carts = _place(dyn.n_carts, draw_beside_lanes(dyn.cart_length_m, dyn.cart_width_m), layout, lanes,
                   np.vstack([occupied, people]), clearance, "cart")
    person_height = rng.uniform(*dyn.person_height_m, size=len(people))
    cart_height = rng.uniform(*dyn.cart_height_m, size=len(carts))
    cart_boxes = [_legged(fp, [h / 2, h], cfg.member_thickness_m) for fp, h in zip(carts, cart_height)]
    return np.vstack([_extrude(people, person_height), *cart_boxes]).reshape(-1, 6)
