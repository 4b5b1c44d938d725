"""The synthetic repetitive environment: library world, LiDAR, routes with revisits, odometry with drift."""

from qcsa.sim.generate import keyframe_poses, simulate_sequence, world_for
from qcsa.sim.lidar import RaycastLidar, beam_tables
from qcsa.sim.odometry import drift_odometry, kiss_icp_odometry
from qcsa.sim.route import Route, draw_route, sensor_poses
from qcsa.sim.world import CATEGORIES, DriveGraph, LibraryWorld, box_mesh, build_library_world

__all__ = [
    "CATEGORIES",
    "DriveGraph",
    "LibraryWorld",
    "RaycastLidar",
    "Route",
    "beam_tables",
    "box_mesh",
    "build_library_world",
    "draw_route",
    "drift_odometry",
    "keyframe_poses",
    "kiss_icp_odometry",
    "sensor_poses",
    "simulate_sequence",
    "world_for",
]
