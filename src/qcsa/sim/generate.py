"""Generate one simulated sequence in the standard sequence format.

Random streams, all derived from the route seed ``s = simulation.routes[name].seed``
(the world has its own seed):

* route:     ``SeedSequence(s, spawn_key=(ROUTE_STREAM,))`` (see :mod:`qcsa.sim.route`);
* odometry:  ``SeedSequence(s, spawn_key=(ODOMETRY_STREAM,))``;
* scan k:    ``default_rng([s, k])`` for keyframe k, so any scan regenerates alone;
* KISS-ICP stream frame f (dense sample index): ``default_rng([s, f, KISS_STREAM])``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from qcsa.config import KeyframeConfig, SimulationConfig
from qcsa.io.keyframes import require_keyframes, select_keyframes
from qcsa.io.scans import RangeImageWriter
from qcsa.io.sequence import keyframe_table, write_keyframes
from qcsa.sim.lidar import RaycastLidar
from qcsa.sim.odometry import drift_odometry, kiss_icp_odometry
from qcsa.sim.route import Route, draw_route, sensor_poses
from qcsa.sim.world import LibraryWorld, build_library_world

ODOMETRY_STREAM = 1
KISS_STREAM = 1


def world_for(sim: SimulationConfig, world_seed: int) -> LibraryWorld:
    """The library world of ``sim.world`` with its seed replaced by ``world_seed``."""
    return build_library_world(sim.world.model_copy(update={"seed": world_seed}))


def keyframe_poses(
    sim: SimulationConfig,
    keyframes: KeyframeConfig,
    name: str,
    world: LibraryWorld,
    lidar: RaycastLidar | None = None,
    progress: bool = False,
) -> tuple[Route, np.ndarray, np.ndarray]:
    """(dense route, (K,) keyframe indices into it, (K, 3) planar odometry poses) of sequence ``name``.

    Keyframes are selected on the reference route. The odometry model is
    ``sim.odometry.kind``; "kiss_icp" ray-casts its scan stream with ``lidar``
    (built from ``world`` when not given).
    """
    spec = sim.routes[name]
    route = draw_route(world.graph, spec, sim.route, sim.lidar.mount_height_m)
    sensor = route.sensor_poses()
    index = select_keyframes(sensor[:, :3], sensor[:, 3:], keyframes.min_translation_m, keyframes.min_rotation_deg)
    if sim.odometry.kind == "drift":
        rng = np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=(ODOMETRY_STREAM,)))
        odometry = drift_odometry(route.poses[index], sim.odometry.drift, rng)
    else:
        lidar = lidar or RaycastLidar(*world.mesh(), sim.lidar)
        odometry = kiss_icp_odometry(
            route,
            index,
            lidar,
            sim.odometry.kiss_icp,
            lambda frame: np.random.default_rng([spec.seed, frame, KISS_STREAM]),
            progress,
        )
    return route, index, odometry


def simulate_sequence(
    sim: SimulationConfig,
    keyframes: KeyframeConfig,
    name: str,
    world_seed: int,
    out_dir: str | Path,
    min_keyframes: int = 1,
    progress: bool = True,
) -> dict:
    """Write sequence ``name`` (keyframes.parquet and scans/) to ``out_dir``; return a summary.

    A route with fewer than ``min_keyframes`` keyframes
    (:func:`qcsa.io.keyframes.minimum_keyframes`) raises SequenceFormatError before anything is written.

    The world is ``sim.world`` with seed ``world_seed`` (``sim.world.seed`` for
    evaluation sequences, ``sim.training_world_seed`` for training ones). One
    range image per keyframe is ray-cast; ``frame_id`` is the keyframe's index
    into the dense reference trajectory and ``stamp`` its time in seconds. The
    same arguments give byte-identical ``ranges.npy`` and ``keyframes.parquet``.
    Summary keys: keyframes, length_m, duration_s, seconds (wall time).
    """
    started = time.perf_counter()
    out_dir = Path(out_dir)
    world = world_for(sim, world_seed)
    lidar = RaycastLidar(*world.mesh(), sim.lidar)
    route, index, odometry = keyframe_poses(sim, keyframes, name, world, lidar, progress)
    require_keyframes(f"simulated sequence {name}", len(index), min_keyframes)
    out_dir.mkdir(parents=True, exist_ok=True)
    seed = sim.routes[name].seed
    writer = RangeImageWriter(out_dir / "scans", len(index), lidar.elevation, lidar.azimuth)
    for k, frame in enumerate(tqdm(index, desc=f"ray-cast {name}", unit="scan", disable=not progress)):
        writer.write(k, lidar.scan(route.poses[frame], np.random.default_rng([seed, k])))
    writer.close()
    reference = route.sensor_poses(index)
    table = keyframe_table(index, route.stamps[index], reference, sensor_poses(odometry, sim.lidar.mount_height_m))
    write_keyframes(table, out_dir / "keyframes.parquet")
    return {
        "keyframes": int(len(index)),
        "length_m": route.length_m,
        "duration_s": float(route.stamps[-1]),
        "seconds": time.perf_counter() - started,
    }
