"""Ray-casting cost of the simulated LiDAR on the default world, per beam pattern.

Prints milliseconds per scan (median over poses along the aisles) for the full
scan (rays, Embree cast, noise, dropout) and its ratio to the 64x1024 default.
Run: .venv/bin/python benchmarks/bench_raycast.py
"""

from __future__ import annotations

import time

import numpy as np
import yaml

from qcsa.config import SimulationConfig
from qcsa.sim.lidar import RaycastLidar
from qcsa.sim.world import build_library_world

PATTERNS = [(32, 512), (64, 1024), (128, 1024)]
REPEATS = 30


def main() -> None:
    sim = SimulationConfig.model_validate(yaml.safe_load(open("config/config.yaml"))["simulation"])
    started = time.perf_counter()
    world = build_library_world(sim.world)
    vertices, triangles = world.mesh()
    built_s = time.perf_counter() - started
    print(f"world: {len(world.boxes)} boxes, {len(triangles)} triangles, built in {built_s:.2f} s")
    nodes = world.graph.nodes
    poses = np.column_stack([nodes[:, 0], nodes[:, 1], np.linspace(0, 2 * np.pi, len(nodes))])
    timings = {}
    for beams, columns in PATTERNS:
        lidar = RaycastLidar(vertices, triangles, sim.lidar.model_copy(update={"beams": beams, "columns": columns}))
        lidar.scan(poses[0], np.random.default_rng(0))  # builds the BVH
        times = []
        for k in range(REPEATS):
            t0 = time.perf_counter()
            lidar.scan(poses[k % len(poses)], np.random.default_rng([0, k]))
            times.append(time.perf_counter() - t0)
        timings[beams, columns] = 1e3 * float(np.median(times))
    base = timings[64, 1024]
    for (beams, columns), ms in timings.items():
        print(f"{beams:4d}x{columns:<5d} {ms:7.2f} ms/scan  x{ms / base:.2f} of 64x1024")


if __name__ == "__main__":
    main()
