"""Dataset statistics of a simulated route from its poses and reference labels alone (no scan is ray-cast).

What the default routes were chosen by (``config/config.yaml``, ``tools/route_statistics.py``) and what
``tests/test_default_world.py`` checks: keyframes, query groups (keyframes beyond the exclusion window),
reference loop pairs, reference-positive cluster pairs, the odometry-only ATE (XY RMSE, m), and the route's
lateral offsets from its lane centre lines (m).
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from qcsa.config import KeyframeConfig, LabelsConfig, RetrievalConfig, SimulationConfig
from qcsa.io.sequence import keyframe_table, planar_poses
from qcsa.labels import labels_from_keyframes
from qcsa.metrics.trajectory import ate_xy_rmse
from qcsa.sim.generate import keyframe_poses, world_for
from qcsa.sim.route import Route, sensor_poses
from qcsa.sim.world import DriveGraph

#: Samples closer than this to a drive-graph node (a junction, where corners are rounded) are left out of the
#: lateral offsets, metres; so are samples whose heading is more than :data:`STRAIGHT_DEG` off the lane's axis.
JUNCTION_CLEARANCE_M = 2.0
STRAIGHT_DEG = 10.0


def route_statistics(config: Mapping[str, Any], seed: int, length_m: float) -> dict[str, float]:
    """Statistics of the route (``seed``, ``length_m``) in the world of a merged configuration (a plain mapping;
    its simulation, keyframes, labels and retrieval sections are validated and read)."""
    simulation = dict(config["simulation"], routes={"candidate": {"seed": seed, "length_m": length_m}})
    sim = SimulationConfig.model_validate(simulation)
    keyframes = KeyframeConfig.model_validate(config["keyframes"])
    exclusion = RetrievalConfig.model_validate(config["retrieval"]).exclusion_frames
    world = world_for(sim, sim.world.seed)
    route, index, odometry = keyframe_poses(sim, keyframes, "candidate", world)
    table = keyframe_table(
        index, route.stamps[index], route.sensor_poses(index), sensor_poses(odometry, sim.lidar.mount_height_m)
    )
    labels = labels_from_keyframes(table, LabelsConfig.model_validate(config["labels"]))
    queries = max(len(table) - exclusion, 0)
    reference, odo = planar_poses(table, "ref"), planar_poses(table, "odo")
    return {
        "keyframes": len(table),
        "query_groups": queries,
        "loop_pairs": len(labels.loop_pairs),
        "positive_pairs": len(labels.positive_cluster_pairs),
        "positive_per_query": len(labels.positive_cluster_pairs) / max(queries, 1),
        "odometry_ate_m": ate_xy_rmse(reference[:, :2], odo[:, :2]),
        "lateral_offset_sigma_m": float(np.std(lateral_offsets(route, world.graph))),
    }


def lateral_offsets(route: Route, graph: DriveGraph) -> np.ndarray:
    """(K,) signed distances (m) of the route's samples on straight lane stretches from the lane's centre line.

    The lanes are axis-aligned: a sample heading along x (within :data:`STRAIGHT_DEG`) and at least
    :data:`JUNCTION_CLEARANCE_M` from every node lies on the x-lane whose centre y is nearest, and so along y.
    """
    xy, heading = route.poses[:, :2], route.poses[:, 2]
    near_node = np.min(np.hypot(*(xy[:, None, :] - graph.nodes[None, :, :]).transpose(2, 0, 1)), axis=1)
    clear = near_node >= JUNCTION_CLEARANCE_M
    along_x = np.abs(np.sin(heading)) <= np.sin(np.deg2rad(STRAIGHT_DEG))
    along_y = np.abs(np.cos(heading)) <= np.sin(np.deg2rad(STRAIGHT_DEG))
    lanes_y, lanes_x = np.unique(graph.nodes[:, 1]), np.unique(graph.nodes[:, 0])
    offsets = []
    for mask, coordinate, lanes in ((clear & along_x, xy[:, 1], lanes_y), (clear & along_y, xy[:, 0], lanes_x)):
        values = coordinate[mask]
        nearest = lanes[np.argmin(np.abs(values[:, None] - lanes[None, :]), axis=1)]
        offsets.append(values - nearest)
    return np.concatenate(offsets)
