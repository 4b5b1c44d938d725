"""MapClosures worker: runs inside the map-closures venv (``<venv>-map-closures``, envs/map_closures.txt).

Imports only numpy, map_closures and the standard library (the venv has no qcsa, and its numpy is older than
the project's). ``qcsa.admission.map_closures.run_map_closures`` writes the input, starts this script with the
venv's interpreter and reads the output:

    python -I map_closures_worker.py <local_maps.npz> <closures.npz>

(``-I``, isolated mode: without it Python puts this script's folder first on ``sys.path``, and the
``map_closures.py`` there, ``qcsa.admission.map_closures``, would shadow the package.)

Input (.npz, no pickles):

* ``points`` float (P, 3), metres: the local maps' points one map after another, each map's points in the frame
  of its anchor keyframe; ``offsets`` int64 (M + 1,): map m is ``points[offsets[m]:offsets[m + 1]]``;
* ``anchor_pose`` float64 (M, 4, 4): each map's anchor pose (odometry, world <- anchor); MapClosures does not
  read it (its closures are relative), the worker only checks that there is one per map;
* ``density_map_resolution`` (scalar, metres): MapClosures' density-map cell and the voxel size of the local map
  (``map_closures.voxel_map.VoxelMap``), as in the package's own pipeline.

Output (.npz): one row per closure candidate ``MapClosures.get_closures`` returns (every one with more than two
RANSAC inliers; the inlier threshold is left to the caller): ``query_map``, ``reference_map`` int64 (C,),
``pose`` float64 (C, 4, 4), MapClosures' ``ClosureCandidate.pose``, which maps reference-map points into the
query map's frame (p_query = pose @ p_reference), ``inliers`` int64 (C,); per map ``map_points`` int64 (M,) (the
voxel map's points MapClosures was given) and ``map_ms`` float64 (M,) (voxel map + closure search, wall clock);
``map_closures_version`` (str); ``random_device_draws`` int64 (scalar): the values MapClosures drew from
``std::random_device``.

Determinism: the process must run with the fixed ``std::random_device`` preloaded (``LD_PRELOAD`` of
``<venv>/lib/qcsa_random_device.so``, envs/map_closures_random_device.c, which ``run_map_closures`` sets with one
OpenCV thread); the worker refuses to start without it. Then the n-th draw is the same on every run, and so is
every closure.

Maps are added in order with their index as MapClosures' map id (0, 1, ...): it compares a query map with every
map of id below query - 3. An empty map is not added (its id then never closes).
"""

import ctypes
import sys
import time

import numpy as np
from map_closures import __version__ as MAP_CLOSURES_VERSION
from map_closures.config import MapClosuresConfig
from map_closures.map_closures import MapClosures
from map_closures.voxel_map import VoxelMap

#: The voxel map's range limit, metres: the package pipeline's (KISS-ICP max_range 100 m); it only matters to
#: VoxelMap.remove_far_away_points, which the worker never calls.
VOXEL_MAP_MAX_DISTANCE_M = 100.0


#: What the fixed std::random_device exports (envs/map_closures_random_device.c).
DRAWS_SYMBOL = "qcsa_random_device_draws"


def random_device_draws():
    """The preloaded fixed std::random_device's draw counter (a function of no argument); SystemExit without it."""
    try:
        counter = getattr(ctypes.CDLL(None), DRAWS_SYMBOL)
    except AttributeError:
        raise SystemExit(
            "the fixed std::random_device is not preloaded (LD_PRELOAD=<venv>/lib/qcsa_random_device.so, built by "
            "tools/setup.sh; qcsa.admission.map_closures.run_map_closures sets it): MapClosures' RANSAC would draw "
            "from the system's entropy and its closures would change between runs"
        ) from None
    counter.restype = ctypes.c_uint64
    counter.argtypes = []
    return counter


def run(maps: dict, draws=None) -> dict:
    offsets = np.asarray(maps["offsets"], dtype=np.int64)
    points = np.asarray(maps["points"], dtype=np.float64).reshape(-1, 3)
    n_maps = len(offsets) - 1
    if n_maps < 0 or offsets[0] != 0 or offsets[-1] != len(points) or (np.diff(offsets) < 0).any():
        raise ValueError(f"offsets must run from 0 to {len(points)} without decreasing")
    if np.shape(maps["anchor_pose"]) != (n_maps, 4, 4):
        raise ValueError(f"anchor_pose must be ({n_maps}, 4, 4), got {np.shape(maps['anchor_pose'])}")
    resolution = float(maps["density_map_resolution"])
    engine = MapClosures(MapClosuresConfig(density_map_resolution=resolution))
    rows, map_points, map_ms = [], np.zeros(n_maps, dtype=np.int64), np.zeros(n_maps)
    for m in range(n_maps):
        start = time.perf_counter()
        local_map = VoxelMap(voxel_size=resolution, max_distance=VOXEL_MAP_MAX_DISTANCE_M)
        local_map.add_points(points[offsets[m] : offsets[m + 1]])
        cloud = local_map.point_cloud()
        if len(cloud):
            for closure in engine.get_closures(m, cloud):
                pose = np.asarray(closure.pose, dtype=np.float64)
                rows.append((closure.target_id, closure.source_id, pose, closure.number_of_inliers))
        map_points[m] = len(cloud)
        map_ms[m] = 1e3 * (time.perf_counter() - start)
    return {
        "query_map": np.array([r[0] for r in rows], dtype=np.int64),
        "reference_map": np.array([r[1] for r in rows], dtype=np.int64),
        "pose": np.array([r[2] for r in rows], dtype=np.float64).reshape(-1, 4, 4),
        "inliers": np.array([r[3] for r in rows], dtype=np.int64),
        "map_points": map_points,
        "map_ms": map_ms,
        "map_closures_version": np.array(MAP_CLOSURES_VERSION),
        "random_device_draws": np.int64(draws() if draws is not None else -1),
    }


def main(argv: list) -> int:
    if len(argv) != 3:
        print(f"usage: {argv[0]} <local_maps.npz> <closures.npz>", file=sys.stderr)
        return 2
    draws = random_device_draws()
    with np.load(argv[1], allow_pickle=False) as data:
        maps = {key: data[key] for key in data.files}
    result = run(maps, draws)
    with open(argv[2], "wb") as handle:
        np.savez(handle, **result)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
