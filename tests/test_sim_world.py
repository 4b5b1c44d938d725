import numpy as np
import pytest
import yaml

from qcsa.config import SimulationConfig
from qcsa.sim.world import CATEGORIES, box_mesh, build_library_world
from tests.conftest import ROOT


def tiny_simulation(**sections) -> SimulationConfig:
    """The default simulation block shrunk to a small world and a 32x256 LiDAR; sections override keys."""
    raw = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["simulation"]
    raw["world"].update(n_rows=4, bays_per_segment=[4, 6], n_objects=4, wall_features=3, n_landmarks=1)
    raw["lidar"].update(beams=32, columns=256)
    raw["routes"] = {"a": {"seed": 1, "length_m": 40.0}, "b": {"seed": 2, "length_m": 40.0}}
    for section, values in sections.items():
        raw[section].update(values)
    return SimulationConfig.model_validate(raw)


def _count(world, name):
    return int((world.category == CATEGORIES.index(name)).sum())


def _rect_gap(a, b):
    dx = np.maximum(0.0, np.maximum(a[:, None, 0] - b[None, :, 2], b[None, :, 0] - a[:, None, 2]))
    dy = np.maximum(0.0, np.maximum(a[:, None, 1] - b[None, :, 3], b[None, :, 1] - a[:, None, 3]))
    return np.hypot(dx, dy)


@pytest.mark.parametrize(("n_rows", "bays"), [(4, [4, 6]), (3, [5, 2, 7]), (6, [3])])
def test_box_counts_and_extent_follow_the_knobs(n_rows, bays):
    cfg = tiny_simulation(world={"n_rows": n_rows, "bays_per_segment": bays}).world
    world = build_library_world(cfg)
    segments = len(bays)
    assert _count(world, "upright") == n_rows * sum(b + 1 for b in bays)
    assert _count(world, "back_panel") == n_rows * segments
    assert _count(world, "board") == n_rows * segments * 2 * (cfg.shelf_levels + 1)
    assert _count(world, "top_item") == n_rows * cfg.top_items_per_row
    assert _count(world, "wall_feature") == cfg.wall_features
    assert _count(world, "landmark") == cfg.n_landmarks
    assert _count(world, "object") >= cfg.n_objects
    slots = 2 * n_rows * sum(bays) * cfg.shelf_levels * cfg.bay_width_m / cfg.book_width_m[1]
    assert 0.5 * slots < _count(world, "book")
    depth = 2 * cfg.shelf_depth_m + cfg.back_panel_m
    size_x = 2 * cfg.perimeter_m + sum(bays) * cfg.bay_width_m + (segments - 1) * cfg.cross_corridor_m
    size_y = 2 * cfg.perimeter_m + n_rows * depth + (n_rows - 1) * cfg.aisle_width_m
    np.testing.assert_allclose(world.extent, [size_x, size_y, cfg.ceiling_m])
    # Drive graph: a grid of (segments + 1) x-positions by (n_rows + 1) lanes, aisles inside.
    assert len(world.graph.nodes) == (segments + 1) * (n_rows + 1)
    assert world.graph.is_aisle.sum() == segments * (n_rows - 1)
    boxes = world.boxes
    assert (boxes[:, 3:] >= boxes[:, :3]).all()
    assert (boxes[:, :3] >= -1e-9).all() and (boxes[:, 3:] <= world.extent + 1e-9).all()


def test_book_knobs():
    base = tiny_simulation().world
    none = build_library_world(base.model_copy(update={"p_book_missing": 1.0}))
    assert _count(none, "book") == 0
    identical = build_library_world(
        base.model_copy(
            update={"n_book_templates": 1, "p_book_missing": 0.0, "p_gap_run": 0.0, "book_setback_m": 0.0,
                    "p_unit_tall": 0.0}
        )
    )
    books = identical.boxes[identical.category == CATEGORIES.index("book")]
    # Every bay face holds the same books: x offsets within the bay and heights repeat exactly.
    bays = np.array(base.bays_per_segment)
    starts = base.perimeter_m + np.concatenate([[0], np.cumsum(bays[:-1] * base.bay_width_m + base.cross_corridor_m)])
    start = starts[np.searchsorted(starts, books[:, 0], side="right") - 1]
    within_bay = np.round(np.mod(books[:, 0] - start, base.bay_width_m), 6)
    faces = len(books) / len(np.unique(np.column_stack([within_bay, np.round(books[:, 2], 6)]), axis=0))
    assert faces == 2 * base.n_rows * sum(base.bays_per_segment)


def test_same_seed_same_world_other_seed_other_books():
    cfg = tiny_simulation().world
    a, b = build_library_world(cfg), build_library_world(cfg)
    np.testing.assert_array_equal(a.boxes, b.boxes)
    np.testing.assert_array_equal(a.category, b.category)
    c = build_library_world(cfg.model_copy(update={"seed": cfg.seed + 1}))
    assert a.boxes.shape != c.boxes.shape or not np.array_equal(a.boxes, c.boxes)


def test_free_standing_items_keep_clear_of_every_drive_line():
    cfg = tiny_simulation(world={"n_objects": 8, "n_landmarks": 3, "wall_features": 6}).world
    world = build_library_world(cfg)
    footprints, category = world.footprints()
    lanes = world.graph.segments()
    lane_boxes = np.column_stack(
        [np.minimum(lanes[:, 0], lanes[:, 2]), np.minimum(lanes[:, 1], lanes[:, 3]),
         np.maximum(lanes[:, 0], lanes[:, 2]), np.maximum(lanes[:, 1], lanes[:, 3])]
    )
    free = np.isin(category, ["object", "landmark", "wall_feature"])
    assert _rect_gap(footprints[free], lane_boxes).min() >= cfg.drive_clearance_m - 1e-9
    # Shelving never touches a drive line either.
    assert _rect_gap(footprints[~free], lane_boxes).min() > 0.5


def test_too_many_objects_fail_with_a_message():
    cfg = tiny_simulation(world={"n_objects": 150}).world
    with pytest.raises(ValueError, match="could not place 150 objects"):
        build_library_world(cfg)


def test_box_mesh_has_eight_vertices_and_twelve_closed_triangles_per_box():
    boxes = np.array([[0, 0, 0, 1, 2, 3], [5, 5, 5, 6, 7, 9]], dtype=float)
    vertices, triangles = box_mesh(boxes)
    assert vertices.shape == (16, 3) and vertices.dtype == np.float32
    assert triangles.shape == (24, 3) and triangles.dtype == np.uint32
    corners = vertices[triangles]
    area = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)
    np.testing.assert_allclose(area[:12].sum(), 2 * (1 * 2 + 2 * 3 + 1 * 3))
    # Every edge of a closed surface is shared by exactly two triangles.
    edges = np.sort(np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert (counts == 2).all()


def test_world_mesh_includes_the_room_shell():
    world = build_library_world(tiny_simulation().world)
    vertices, triangles = world.mesh()
    assert len(vertices) == 8 * (len(world.boxes) + 1)
    np.testing.assert_allclose(vertices[-8:].min(axis=0), 0.0)
    np.testing.assert_allclose(vertices[-8:].max(axis=0), world.extent, rtol=1e-6)
