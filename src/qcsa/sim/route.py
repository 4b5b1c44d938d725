"""Robot routes through the library: a random walk on the drive graph, smoothed and time-stamped.

A route is drawn in five steps, from four generators spawned from
``SeedSequence(spec.seed, spawn_key=(ROUTE_STREAM,))`` (walk, offset, speed, heading):

1. **Walk.** Start at a random node and move edge by edge without U-turns.
   While wandering, each junction first offers, with probability
   ``loop_preference``, to drive ``loop_laps`` laps around a block of
   shelving: a lane rectangle with the junction as a corner, of lap length in
   ``loop_length_m``, drawn uniformly among those not starting with a U-turn
   (see :func:`block_loops`), each lap in the same direction, as a mapping
   robot closing loops does. Otherwise it offers, with probability
   ``revisit_preference``, to head back to an earlier-visited junction (drawn
   with probability proportional to its lane distance); the robot then follows
   a shortest lane path there (no U-turn at its start; among equally short paths
   it keeps to lanes driven before) and wanders again from the next junction.
   A wandering step takes an aisle with probability ``aisle_preference`` when
   both aisles and corridors leave the junction, then picks uniformly. Homing
   drives known aisles again, from either end, so the route revisits places in
   the same and in the opposite direction.
2. **Smoothing.** The node polyline is sampled every ``sample_spacing_m``, its
   corners are rounded by a moving average over ``corner_smoothing_m`` and it is
   resampled at uniform arc length.
3. **Lateral offset.** A smooth random offset along the left normal: white noise
   filtered by a Gaussian of sigma ``lateral_offset_correlation_m`` (metres of
   path), scaled to standard deviation ``lateral_offset_sigma_m``. The walk is
   extended until this path reaches ``length_m``; it is then resampled at
   uniform arc length and cut there.
4. **Speed.** ``speed_mps * (1 + speed_variation * u(s))`` with u a smooth
   random profile (Gaussian sigma ``speed_correlation_m``) scaled to max |u| = 1;
   stamps integrate ds / v from 0 s.
5. **Heading.** The sensor's yaw is the direction of travel plus, when
   ``heading_jitter_sigma_deg`` > 0, a smooth random angle made like the lateral
   offset (Gaussian sigma ``heading_jitter_correlation_m``, standard deviation
   ``heading_jitter_sigma_deg``): the robot wobbles around the lane direction.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

import numpy as np
from scipy.ndimage import gaussian_filter1d, uniform_filter1d
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from qcsa.config import RouteConfig, RouteSpec
from qcsa.poses import path_length, wrap_angle, yaw_to_quaternion
from qcsa.sim.world import DriveGraph

#: Spawn key of the route's random stream under the sequence seed (see qcsa.sim.generate).
ROUTE_STREAM = 0


@dataclass(frozen=True)
class Route:
    """Dense reference trajectory: (M, 3) planar sensor poses (x, y, yaw) and (M,) stamps in seconds."""

    poses: np.ndarray
    stamps: np.ndarray
    mount_height_m: float

    @property
    def length_m(self) -> float:
        """Driven path length, metres."""
        return float(path_length(self.poses[:, :2])[-1])

    def sensor_poses(self, index: np.ndarray | slice = slice(None)) -> np.ndarray:
        """(N, 7) sensor poses (x, y, z, qw, qx, qy, qz) of the selected samples."""
        return sensor_poses(self.poses[index], self.mount_height_m)


def sensor_poses(planar: np.ndarray, mount_height_m: float) -> np.ndarray:
    """(N, 3) planar poses -> (N, 7) poses at height ``mount_height_m`` with yaw-only quaternions."""
    planar = np.asarray(planar, dtype=np.float64).reshape(-1, 3)
    z = np.full((len(planar), 1), mount_height_m)
    return np.hstack([planar[:, :2], z, yaw_to_quaternion(planar[:, 2])])


def block_loops(graph: DriveGraph, node: int, length_m: list[float]) -> list[list[int]]:
    """Every rectangular lap around a block of shelving that starts and ends at ``node``.

    The lane graph is a full grid; a lap runs along the lanes around the
    rectangle spanned by ``node`` and another grid node, clockwise or
    counter-clockwise, and its length (metres) lies in ``length_m`` [min, max].
    Each lap is the node list after ``node``, ending with ``node`` itself.
    """
    xs, ys = np.unique(graph.nodes[:, 0]), np.unique(graph.nodes[:, 1])
    cell = {(int(i), int(j)): n for n, (i, j) in enumerate(
        zip(np.searchsorted(xs, graph.nodes[:, 0]), np.searchsorted(ys, graph.nodes[:, 1])))}
    i0, j0 = int(np.searchsorted(xs, graph.nodes[node, 0])), int(np.searchsorted(ys, graph.nodes[node, 1]))

    def line(a: tuple[int, int], b: tuple[int, int]) -> list[tuple[int, int]]:
        """Grid cells after a up to b along one axis."""
        (ia, ja), (ib, jb) = a, b
        if ia != ib:
            step = 1 if ib > ia else -1
            return [(i, ja) for i in range(ia + step, ib + step, step)]
        step = 1 if jb > ja else -1
        return [(ia, j) for j in range(ja + step, jb + step, step)]

    laps = []
    for i1 in range(len(xs)):
        for j1 in range(len(ys)):
            if i1 == i0 or j1 == j0:
                continue
            length = 2 * (abs(xs[i1] - xs[i0]) + abs(ys[j1] - ys[j0]))
            if not length_m[0] <= length <= length_m[1]:
                continue
            for corners in (((i1, j0), (i1, j1), (i0, j1)), ((i0, j1), (i1, j1), (i1, j0))):
                path, at = [], (i0, j0)
                for corner in (*corners, (i0, j0)):
                    path += line(at, corner)
                    at = corner
                laps.append([cell[c] for c in path])
    return laps


def walk(graph: DriveGraph, cfg: RouteConfig, rng: np.random.Generator) -> Iterator[int]:
    """Endless node sequence of the random walk described in the module docstring."""
    lengths = np.linalg.norm(graph.nodes[graph.edges[:, 0]] - graph.nodes[graph.edges[:, 1]], axis=1)
    adjacency = csr_matrix(
        (np.concatenate([lengths, lengths]), (graph.edges.ravel("F"), graph.edges[:, ::-1].ravel("F"))),
        shape=(len(graph.nodes), len(graph.nodes)),
    )
    neighbours: list[list[tuple[int, int]]] = [[] for _ in range(len(graph.nodes))]
    edge_of: dict[tuple[int, int], int] = {}
    for e, (a, b) in enumerate(graph.edges):
        neighbours[a].append((int(b), e))
        neighbours[b].append((int(a), e))
        edge_of[int(a), int(b)] = edge_of[int(b), int(a)] = e
    visited: list[int] = []
    driven = np.zeros(len(graph.edges), dtype=bool)
    to_target: np.ndarray | None = None  # lane distance of every node to the current homing target
    planned: list[int] = []  # nodes still to drive on the current block loop
    node, previous = int(rng.integers(len(graph.nodes))), -1
    while True:
        yield node
        visited.append(node)
        # No draw when laps are off, so such a walk keeps the random stream of the plain homing walk.
        if not planned and to_target is None and cfg.loop_preference > 0 and rng.random() < cfg.loop_preference:
            laps = [lap for lap in block_loops(graph, node, cfg.loop_length_m) if lap[0] != previous]
            if laps:
                planned = laps[int(rng.integers(len(laps)))] * cfg.loop_laps
        if planned:
            nxt = planned.pop(0)
            driven[edge_of[node, nxt]] = True
            previous, node = node, nxt
            continue
        arrived = to_target is not None and to_target[node] == 0
        if arrived:
            to_target = None
        earlier = np.array(sorted(set(visited) - {node, previous}), dtype=np.int64)
        if to_target is None and not arrived and len(earlier) and rng.random() < cfg.revisit_preference:
            distance = dijkstra(adjacency, indices=node)[earlier]
            target = int(rng.choice(earlier, p=distance / distance.sum()))
            to_target = dijkstra(adjacency, indices=target)
        options = [(n, e) for n, e in neighbours[node] if n != previous] or neighbours[node]
        if to_target is not None:
            cost = np.array([lengths[e] + to_target[n] for n, e in options])
            options = [o for o, c in zip(options, cost) if c <= cost.min() + 1e-9]
            options = [o for o in options if driven[o[1]]] or options
        else:
            aisles = [(n, e) for n, e in options if graph.is_aisle[e]]
            corridors = [(n, e) for n, e in options if not graph.is_aisle[e]]
            if aisles and corridors:
                options = aisles if rng.random() < cfg.aisle_preference else corridors
        nxt, edge = options[int(rng.integers(len(options)))]
        driven[edge] = True
        previous, node = node, nxt


def resample_polyline(points: np.ndarray, spacing: float, length: float | None = None) -> np.ndarray:
    """Points at uniform arc-length steps of ``spacing`` along a polyline (up to ``length`` if given)."""
    s = path_length(points)
    end = s[-1] if length is None else length
    grid = np.arange(int(np.floor(end / spacing + 1e-9)) + 1) * spacing
    return np.column_stack([np.interp(grid, s, points[:, 0]), np.interp(grid, s, points[:, 1])])


def smooth_noise(count: int, correlation_samples: float, rng: np.random.Generator) -> np.ndarray:
    """(count,) zero-mean Gaussian-filtered white noise with unit standard deviation."""
    noise = gaussian_filter1d(rng.standard_normal(count), correlation_samples, mode="reflect")
    noise -= noise.mean()
    return noise / noise.std()


def polyline_heading(points: np.ndarray) -> np.ndarray:
    """(M,) direction of travel of a densely sampled path, radians."""
    tangent = np.gradient(points, axis=0)
    return np.arctan2(tangent[:, 1], tangent[:, 0])


def draw_route(graph: DriveGraph, spec: RouteSpec, cfg: RouteConfig, mount_height_m: float) -> Route:
    """The route of ``spec.length_m`` metres for ``spec.seed`` on ``graph`` (see the module docstring)."""
    streams = np.random.SeedSequence(spec.seed, spawn_key=(ROUTE_STREAM,)).spawn(4)
    walk_seed, offset_seed, speed_seed, heading_seed = streams
    spacing = cfg.sample_spacing_m
    window = max(1, int(round(cfg.corner_smoothing_m / spacing)))
    steps = walk(graph, cfg, np.random.default_rng(walk_seed))
    nodes = [next(steps)]
    while True:
        nodes.append(next(steps))
        polyline = graph.nodes[nodes]
        if path_length(polyline)[-1] < spec.length_m:
            continue
        dense = resample_polyline(polyline, spacing)
        centre = resample_polyline(uniform_filter1d(dense, window, axis=0, mode="nearest"), spacing)
        heading = polyline_heading(centre)
        offset = cfg.lateral_offset_sigma_m * smooth_noise(
            len(centre), cfg.lateral_offset_correlation_m / spacing, np.random.default_rng(offset_seed)
        )
        shifted = centre + offset[:, None] * np.column_stack([-np.sin(heading), np.cos(heading)])
        if path_length(shifted)[-1] >= spec.length_m:
            break
    xy = resample_polyline(shifted, spacing, spec.length_m)
    profile = smooth_noise(len(xy), cfg.speed_correlation_m / spacing, np.random.default_rng(speed_seed))
    speed = cfg.speed_mps * (1.0 + cfg.speed_variation * profile / np.abs(profile).max())
    step = np.diff(path_length(xy))
    stamps = np.concatenate([[0.0], np.cumsum(step / (0.5 * (speed[1:] + speed[:-1])))])
    yaw = polyline_heading(xy)
    if cfg.heading_jitter_sigma_deg > 0:
        jitter = smooth_noise(len(xy), cfg.heading_jitter_correlation_m / spacing, np.random.default_rng(heading_seed))
        yaw = wrap_angle(yaw + np.deg2rad(cfg.heading_jitter_sigma_deg) * jitter)
    return Route(np.column_stack([xy, yaw]), stamps, mount_height_m)
