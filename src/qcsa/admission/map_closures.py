"""MapClosures (PRBonn's ``map-closures``, Gupta et al., ICRA 2024) as a loop-closure engine on our sequences.

MapClosures runs inside a SLAM system: it is fed local maps integrated along the robot's own *odometry*, turns
each into a bird's-eye density map, matches ORB features of it against every earlier map's and aligns the best
matches with 2D RANSAC. Here, per sequence:

1. **Local maps** (:func:`split_local_maps`, :func:`integrate_local_maps`). Keyframes are cut into consecutive
   maps of ``local_map_length_m`` of odometry travel (the cumulative path length of the ``odo_*`` positions; map
   m holds the keyframes whose travel lies in [m L, (m + 1) L), renumbered without gaps). Each map's points are
   the scans of its keyframes moved into the frame of its **anchor keyframe** along the odometry
   (``inv(T_odo[anchor]) @ T_odo[k]``, in elementwise arithmetic: :func:`qcsa.linalg.rigid_inverses`,
   ``qcsa.linalg.stacked_matmul`` and ``transform_points``, no BLAS or LAPACK), so no reference pose is used. The
   anchor is the map's *middle* keyframe by travel (the one whose travel is nearest to the midpoint of its first
   and last keyframes'): a map's cloud is rigid, so the anchor does not change what MapClosures aligns, but the
   factor joins the two anchors, and middle anchors of two maps that cover the same stretch are near each other
   whichever way it was driven (first-keyframe anchors, as the package's own pipeline uses, sit at opposite ends
   on a reverse revisit), and the odometry drift between an anchor and the rest of its map is half as large.
   Points are thinned to the first one per cube of ``density_map_resolution_m / 4`` (keyframe order, then scan
   order), which keeps the worker's input small; the worker then builds the map in MapClosures' own voxel map
   (``map_closures.voxel_map.VoxelMap``: voxels of the density-map resolution, at most 20 points each, no two
   closer than a voxel / sqrt(20)), as the package's pipeline does, so it keeps up to 20 of at most 64 thinned
   points per voxel where the pipeline keeps up to 20 of every raw point. Nothing of an earlier map is carried
   into the next (the package's pipeline keeps the previous map's points within its 100 m range), so every map
   is only its own keyframes' scans.
2. **Closures** (:func:`run_map_closures`): the worker ``map_closures_worker.py`` runs in the second venv
   ``<venv>-map-closures`` (tools/setup.sh; map-closures pins numpy<2.3 and pydantic<2.14, which conflict with
   the project's) and calls ``MapClosures.get_closures(map_id, points)`` once per map in order. A closure joins
   the query map (the later one; MapClosures only compares a map with maps at least 4 ids earlier) to a
   reference map, with ``pose`` (4 x 4) mapping reference-map points into the query map's frame
   (``p_query = pose @ p_reference``; MapClosures' ``ClosureCandidate.pose``: its 2D RANSAC aligns reference
   keypoints onto query keypoints, then ``inv(T_ground[query]) @ pose2d @ T_ground[reference]``) and its RANSAC
   inlier count.
3. **Factors** (:func:`closure_factors`): a closure becomes the keyframe-pair loop factor (q, t) = (anchor of
   the query map, anchor of the reference map), q > t. Its measurement is the factor files' convention
   (:mod:`qcsa.admission.factors`): the pose of keyframe t in keyframe q's frame, as in
   ``BetweenFactorPose2(q, t, meas)``, the same as the gate's ``T`` (database into query frame) projected to
   SE(2). A map's points are in its anchor's frame, so ``pose`` *is* the pose of t's frame in q's frame and
   ``(meas_x, meas_y, meas_yaw) = transform_to_se2(pose)`` with no inversion. ``passed`` keeps the closures with
   more inliers than ``inlier_threshold`` (strictly more, as the package's pipeline keeps them).

File ``map_closures/closures/<seq>.npz`` (:class:`MapClosuresResult`): per local map (M,) ``map_start``,
``map_stop`` (its keyframes are ``map_start <= k < map_stop``), ``map_anchor``, ``map_points`` (points of the
voxel map MapClosures was given), ``integration_ms`` (loading and moving its scans) and ``closure_ms`` (the
worker's voxel map and closure search), wall clock; per closure candidate (C,) ``query_map``, ``reference_map``,
``pose`` (C, 4, 4), ``inliers``, the factor ``q``, ``t``, ``meas_x``, ``meas_y`` (m), ``meas_yaw`` (rad) and
``passed``; scalars ``seq``, ``local_map_length_m``, ``density_map_resolution_m``, ``inlier_threshold``,
``map_closures_version``.

**Determinism.** MapClosures' 2D RANSAC (``map_closures::RansacAlignment2D``, 688 trials per compared map pair)
seeds a fresh ``std::mt19937`` from ``std::random_device{}()`` on every trial, and the package exposes no seed
(``MapClosuresConfig`` has four fields, none a seed). Unseeded, four runs on train02 (10 m maps, 0.15 m cells, 23
candidates) gave two different outputs: one 5-inlier candidate moved by 0.7 m and 7 deg; earlier trials moved 3-4
inlier ones by 180 deg. The tables must be the same bytes on every rerun, so the worker runs with a fixed
``std::random_device``: the wheel's extension imports libstdc++'s ``std::random_device::_M_getval()`` dynamically
(``nm -D``: ``U _ZNSt13random_device9_M_getvalEv@GLIBCXX_3.4.18``, checked by a test), and
envs/map_closures_random_device.c, which tools/setup.sh compiles into the venv as ``lib/qcsa_random_device.so``
(and stops with a message when there is no C compiler), defines that symbol as SplitMix64 over a draw counter
starting at 0. :func:`run_map_closures` preloads it (``LD_PRELOAD``, in the worker's environment only) with one
OpenCV thread, so the n-th draw of a run is the n-th of every run; the worker refuses to start without it, and
:func:`run_map_closures` refuses a result with fewer draws than candidates (a build whose RANSAC would not call
it). With it, three runs on train02 gave the same bytes and 32,336 draws (47 RANSACs) each, and
``tests/test_map_closures.py`` runs the worker twice on the same maps and compares the bytes. OpenCV (static in
the extension, 4.11) dispatches SIMD kernels by CPU up to AVX-512: they are held at AVX2 as torch's are
(:data:`WORKER_ENVIRONMENT`), and the closures of train01-03 (10 m maps at 0.15 m cells, and the configured 30 m
at 0.2 m) and of the test's maps are the same bytes with every kernel above the baseline switched off, and with
AVX-512 on. On the test configuration, rerunning every MapClosures job leaves every tracked table but runtime.tex
byte-identical. The other parts are deterministic by construction: ORB on the density
image, the Hamming tree (srrg_hbst, even splits), Eigen without runtime dispatch; the timings
(``integration_ms``, ``closure_ms``) are the only fields that differ between runs, and no table prints them but
the runtime table.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import pandas as pd

from qcsa.config import MapClosuresConfig
from qcsa.errors import QcsaError
from qcsa.io.atomic import atomic_write
from qcsa.io.errors import QcsaFormatError
from qcsa.io.files import read_npz
from qcsa.io.scans import ScanStore
from qcsa.linalg import rigid_inverses, stacked_matmul
from qcsa.poses import path_length, quaternion_to_matrix, transform_points, transform_to_se2

#: The worker script, run with the map-closures venv's interpreter (it imports no qcsa).
WORKER = Path(__file__).resolve().with_name("map_closures_worker.py")
#: Environment variable naming the map-closures venv's python, in place of the default beside the running venv.
PYTHON_VARIABLE = "QCSA_MAP_CLOSURES_PYTHON"
#: Suffix of the second venv's folder: tools/setup.sh builds ``<venv>-map-closures`` beside ``<venv>``.
VENV_SUFFIX = "-map-closures"
#: The pre-thinning cube of :func:`integrate_local_maps`, as a fraction of the density-map resolution.
THINNING_FRACTION = 0.25
#: The fixed std::random_device the worker runs with (module docstring, "Determinism"): tools/setup.sh compiles
#: envs/map_closures_random_device.c to ``<map-closures venv>/lib/<SHIM_NAME>``.
SHIM_NAME = "qcsa_random_device.so"
#: The worker's environment besides the inherited one: one OpenCV thread (its ORB runs in a thread pool otherwise)
#: and OpenCV's dispatched kernels held at AVX2, as the project holds torch's (qcsa.cpu_kernels).
WORKER_ENVIRONMENT = {"OPENCV_FOR_THREADS_NUM": "1", "OPENCV_CPU_DISABLE": "AVX512_SKX"}


class MapClosuresFormatError(QcsaFormatError):
    """A MapClosures closures file does not follow its format; the message names the file."""


class MapClosuresEnvironmentError(QcsaError, RuntimeError):
    """The map-closures venv is missing or its worker failed; the message names the interpreter."""


# --------------------------------------------------------------------------- local maps


@dataclass(frozen=True, eq=False)
class LocalMaps:
    """Local maps of one sequence: keyframe ranges, anchors and points in each anchor's frame.

    ``start``, ``stop``, ``anchor`` int64 (M,): map m holds keyframes ``start[m] <= k < stop[m]`` and is anchored
    at keyframe ``anchor[m]``; ``anchor_pose`` float64 (M, 4, 4): the anchor's odometry pose (world <- anchor);
    ``points`` float32 (P, 3), metres, ``offsets`` int64 (M + 1,): map m's points are
    ``points[offsets[m]:offsets[m + 1]]``, in the anchor's frame; ``integration_ms`` float64 (M,).
    """

    start: np.ndarray
    stop: np.ndarray
    anchor: np.ndarray
    anchor_pose: np.ndarray
    points: np.ndarray
    offsets: np.ndarray
    integration_ms: np.ndarray

    def __len__(self) -> int:
        return len(self.start)

    def map_points(self, m: int) -> np.ndarray:
        return self.points[self.offsets[m] : self.offsets[m + 1]]


def odometry_matrices(keyframes: pd.DataFrame) -> np.ndarray:
    """(N, 4, 4) odometry poses (world <- sensor) of a keyframe table's ``odo_*`` columns."""
    matrices = np.tile(np.eye(4), (len(keyframes), 1, 1))
    matrices[:, :3, :3] = quaternion_to_matrix(keyframes[[f"odo_q{a}" for a in "wxyz"]].to_numpy())
    matrices[:, :3, 3] = keyframes[["odo_x", "odo_y", "odo_z"]].to_numpy(dtype=np.float64)
    return matrices


def split_local_maps(positions: np.ndarray, length_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(start, stop, anchor) int64 (M,) of the local maps along (N, 3) odometry positions (module docstring, 1)."""
    if length_m <= 0:
        raise ValueError(f"local_map_length_m must be positive, got {length_m}")
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    if len(positions) == 0:
        raise ValueError("no keyframes")
    travel = path_length(positions)
    _, map_of = np.unique(np.floor(travel / length_m).astype(np.int64), return_inverse=True)
    start = np.flatnonzero(np.r_[True, map_of[1:] != map_of[:-1]])
    stop = np.r_[start[1:], len(travel)]
    anchor = np.empty(len(start), dtype=np.int64)
    for m, (first, end) in enumerate(zip(start, stop)):
        middle = 0.5 * (travel[first] + travel[end - 1])
        anchor[m] = first + int(np.argmin(np.abs(travel[first:end] - middle)))  # the earlier one on a tie
    return start.astype(np.int64), stop.astype(np.int64), anchor


def thin_points(points: np.ndarray, cell_m: float) -> np.ndarray:
    """The first point (in array order) of each occupied cube of side ``cell_m``; order kept."""
    if len(points) == 0:
        return points
    cells = np.floor(points / cell_m).astype(np.int64)
    cells -= cells.min(axis=0)
    extent = cells.max(axis=0) + 1
    key = (cells[:, 0] * extent[1] + cells[:, 1]) * extent[2] + cells[:, 2]  # one int64 per cube
    _, first = np.unique(key, return_index=True)
    return points[np.sort(first)]


def integrate_local_maps(
    keyframes: pd.DataFrame, scans: ScanStore, length_m: float, density_map_resolution_m: float
) -> LocalMaps:
    """Local maps of a sequence from its keyframe table and scans, along the odometry (module docstring, 1)."""
    if len(scans) != len(keyframes):
        raise ValueError(f"{len(scans)} scans for {len(keyframes)} keyframes")
    poses = odometry_matrices(keyframes)
    start, stop, anchor = split_local_maps(poses[:, :3, 3], length_m)
    cell = THINNING_FRACTION * density_map_resolution_m
    parts, timing = [], np.zeros(len(start))
    for m, (first, end) in enumerate(zip(start, stop)):
        began = time.perf_counter()
        to_anchor = stacked_matmul(rigid_inverses(poses[anchor[m]])[None], poses[first:end])
        moved = [transform_points(np.asarray(scans.load(k))[:, :3], to_anchor[k - first]) for k in range(first, end)]
        parts.append(thin_points(np.concatenate(moved), cell).astype(np.float32))
        timing[m] = 1e3 * (time.perf_counter() - began)
    offsets = np.concatenate([[0], np.cumsum([len(p) for p in parts])]).astype(np.int64)
    return LocalMaps(
        start=start,
        stop=stop,
        anchor=anchor,
        anchor_pose=poses[anchor],
        points=np.concatenate(parts) if parts else np.zeros((0, 3), np.float32),
        offsets=offsets,
        integration_ms=timing,
    )


# --------------------------------------------------------------------------- the worker in the second venv


def default_python() -> Path:
    """The map-closures venv's interpreter: ``$QCSA_MAP_CLOSURES_PYTHON`` if set, else
    ``<running venv>-map-closures/bin/python`` (tools/setup.sh builds it beside the main venv)."""
    configured = os.environ.get(PYTHON_VARIABLE)
    if configured:
        return Path(configured)
    return Path(sys.prefix.rstrip(os.sep) + VENV_SUFFIX) / "bin" / "python"


def shim_path(python: str | Path) -> Path:
    """The fixed std::random_device library of the map-closures venv whose interpreter is ``python``."""
    return Path(python).parent.parent / "lib" / SHIM_NAME


def worker_environment(python: str | Path) -> dict[str, str]:
    """The worker's environment: this process's, the fixed std::random_device preloaded (in place of any
    LD_PRELOAD) and :data:`WORKER_ENVIRONMENT` (module docstring, "Determinism")."""
    return {**os.environ, "LD_PRELOAD": str(shim_path(python)), **WORKER_ENVIRONMENT}


def run_map_closures(maps: LocalMaps, density_map_resolution_m: float, python: str | Path | None = None) -> dict:
    """MapClosures' closure candidates between ``maps``, from the worker in the map-closures venv.

    Returns the worker's arrays (:mod:`qcsa.admission.map_closures_worker`): ``query_map``, ``reference_map``,
    ``pose`` (C, 4, 4), ``inliers``, ``map_points``, ``map_ms``, ``map_closures_version``, ``random_device_draws``.
    """
    python = Path(python) if python is not None else default_python()
    setup = (
        f"The MapClosures engine runs in its own venv ({python.parent.parent}, map-closures==2.2.0 and "
        f"envs/map_closures.txt, with the fixed std::random_device lib/{SHIM_NAME}), which `make setup` "
        f"(tools/setup.sh <venv> <python3.11>) builds beside the main venv as <venv>{VENV_SUFFIX}; run it, or set "
        f"{PYTHON_VARIABLE} to that venv's python"
    )
    if not python.is_file():
        raise MapClosuresEnvironmentError(f"{python}: no such interpreter. {setup}")
    if not shim_path(python).is_file():
        raise MapClosuresEnvironmentError(f"{shim_path(python)}: no such library. {setup}")
    with tempfile.TemporaryDirectory(prefix="qcsa-map-closures-") as scratch:
        request, reply = Path(scratch) / "local_maps.npz", Path(scratch) / "closures.npz"
        np.savez(
            request,
            points=maps.points,
            offsets=maps.offsets,
            anchor_pose=maps.anchor_pose,
            density_map_resolution=np.float64(density_map_resolution_m),
        )
        # -I: isolated mode, so neither the worker's folder (whose map_closures.py is this module, which would shadow
        # the package) nor PYTHONPATH and user site-packages reach the venv's imports.
        command = [str(python), "-I", str(WORKER), str(request), str(reply)]
        done = subprocess.run(command, capture_output=True, text=True, env=worker_environment(python))
        if done.returncode != 0:
            raise MapClosuresEnvironmentError(
                f"{python} {WORKER.name} exited with {done.returncode}:\n{done.stderr[-3000:]}"
            )
        with np.load(reply, allow_pickle=False) as data:
            result = {key: data[key] for key in data.files}
    n_maps = len(maps)
    if result["map_points"].shape != (n_maps,) or result["pose"].shape != (len(result["inliers"]), 4, 4):
        raise MapClosuresEnvironmentError(f"{python} {WORKER.name}: output does not match {n_maps} local maps")
    if len(result["inliers"]) and int(result["random_device_draws"]) < len(result["inliers"]):
        # Every candidate comes out of a RANSAC that draws once per trial: the preloaded shim was not the one called.
        raise MapClosuresEnvironmentError(
            f"{python} {WORKER.name}: {len(result['inliers'])} closure candidates but "
            f"{int(result['random_device_draws'])} draws from the fixed std::random_device ({shim_path(python)}): "
            "this map_closures build does not call libstdc++'s std::random_device, its RANSAC is not fixed"
        )
    return result


# --------------------------------------------------------------------------- closures -> loop factors


def closure_factors(
    query_map: np.ndarray, reference_map: np.ndarray, pose: np.ndarray, anchor: np.ndarray
) -> pd.DataFrame:
    """Keyframe-pair loop factors of closures between local maps (module docstring, 3).

    ``query_map``, ``reference_map`` (C,) map indices, ``pose`` (C, 4, 4) reference-map points into the query
    map's frame, ``anchor`` (M,) the maps' anchor keyframes. Returns columns ``q, t`` (int64; q = anchor of the
    query map, t = anchor of the reference map) and ``meas_x, meas_y`` (m), ``meas_yaw`` (rad): the pose of t
    in q's frame.
    """
    query_map = np.asarray(query_map, dtype=np.int64).reshape(-1)
    reference_map = np.asarray(reference_map, dtype=np.int64).reshape(-1)
    pose = np.asarray(pose, dtype=np.float64).reshape(-1, 4, 4)
    anchor = np.asarray(anchor, dtype=np.int64)
    if not len(query_map) == len(reference_map) == len(pose):
        raise ValueError(f"{len(query_map)} query maps, {len(reference_map)} reference maps, {len(pose)} poses")
    if len(query_map) and (
        (reference_map >= query_map).any() or reference_map.min() < 0 or query_map.max() >= len(anchor)
    ):
        raise ValueError(f"closures must join a query map to an earlier reference map among {len(anchor)} maps")
    measurement = transform_to_se2(pose).reshape(-1, 3)
    return pd.DataFrame(
        {
            "q": anchor[query_map],
            "t": anchor[reference_map],
            "meas_x": measurement[:, 0],
            "meas_y": measurement[:, 1],
            "meas_yaw": measurement[:, 2],
        }
    )


# --------------------------------------------------------------------------- the closures file


_MAP_KEYS = ("map_start", "map_stop", "map_anchor", "map_points", "integration_ms", "closure_ms")
_CLOSURE_KEYS = ("query_map", "reference_map", "pose", "inliers", "q", "t", "meas_x", "meas_y", "meas_yaw", "passed")
_SCALAR_KEYS = ("seq", "local_map_length_m", "density_map_resolution_m", "inlier_threshold", "map_closures_version")


@dataclass(frozen=True, eq=False)
class MapClosuresResult:
    """One sequence's local maps and MapClosures closures with their loop factors (the module docstring's file)."""

    map_start: np.ndarray
    map_stop: np.ndarray
    map_anchor: np.ndarray
    map_points: np.ndarray
    integration_ms: np.ndarray
    closure_ms: np.ndarray
    query_map: np.ndarray
    reference_map: np.ndarray
    pose: np.ndarray
    inliers: np.ndarray
    q: np.ndarray
    t: np.ndarray
    meas_x: np.ndarray
    meas_y: np.ndarray
    meas_yaw: np.ndarray
    passed: np.ndarray
    seq: str
    local_map_length_m: float
    density_map_resolution_m: float
    inlier_threshold: int
    map_closures_version: str

    @property
    def n_keyframes(self) -> int:
        return int(self.map_stop[-1]) if len(self.map_stop) else 0

    def ms_per_keyframe(self) -> tuple[float, float]:
        """Wall-clock milliseconds per keyframe of building the local maps (loading and moving the scans) and of
        MapClosures' own work (its voxel maps and closure search), over the sequence (NaN without keyframes)."""
        n = self.n_keyframes
        if n == 0:
            return float("nan"), float("nan")
        return float(np.sum(self.integration_ms)) / n, float(np.sum(self.closure_ms)) / n

    def factors(self, passed_only: bool = True) -> pd.DataFrame:
        """``q, t, meas_x, meas_y, meas_yaw, inliers`` of the closures (those above the threshold by default)."""
        table = pd.DataFrame({key: getattr(self, key) for key in ("q", "t", "meas_x", "meas_y", "meas_yaw")})
        table["inliers"] = self.inliers
        return table[self.passed].reset_index(drop=True) if passed_only else table

    def save(self, path: str | Path) -> None:
        with atomic_write(path) as handle:
            np.savez_compressed(handle, **{f.name: np.asarray(getattr(self, f.name)) for f in fields(self)})

    @classmethod
    def load(cls, path: str | Path) -> "MapClosuresResult":
        arrays = read_npz(
            path, "MapClosures closures file", (*_MAP_KEYS, *_CLOSURE_KEYS, *_SCALAR_KEYS), MapClosuresFormatError
        )
        n_maps, n_closures = len(arrays["map_start"]), len(arrays["query_map"])
        bad = [k for k in _MAP_KEYS if arrays[k].shape != (n_maps,)]
        bad += [k for k in _CLOSURE_KEYS if k != "pose" and arrays[k].shape != (n_closures,)]
        if arrays["pose"].shape != (n_closures, 4, 4):
            bad.append("pose")
        if bad:
            raise MapClosuresFormatError(f"{path}: {bad} do not match {n_maps} maps and {n_closures} closures")
        scalars = {
            "seq": str(arrays["seq"]),
            "local_map_length_m": float(arrays["local_map_length_m"]),
            "density_map_resolution_m": float(arrays["density_map_resolution_m"]),
            "inlier_threshold": int(arrays["inlier_threshold"]),
            "map_closures_version": str(arrays["map_closures_version"]),
        }
        return cls(**{k: arrays[k] for k in (*_MAP_KEYS, *_CLOSURE_KEYS)}, **scalars)


def sequence_closures(
    seq: str,
    keyframes: pd.DataFrame,
    scans: ScanStore,
    config: MapClosuresConfig,
    python: str | Path | None = None,
) -> MapClosuresResult:
    """Local maps, MapClosures' closures and their loop factors for one sequence."""
    maps = integrate_local_maps(keyframes, scans, config.local_map_length_m, config.density_map_resolution_m)
    raw = run_map_closures(maps, config.density_map_resolution_m, python)
    factors = closure_factors(raw["query_map"], raw["reference_map"], raw["pose"], maps.anchor)
    return MapClosuresResult(
        map_start=maps.start,
        map_stop=maps.stop,
        map_anchor=maps.anchor,
        map_points=raw["map_points"].astype(np.int64),
        integration_ms=maps.integration_ms,
        closure_ms=raw["map_ms"].astype(np.float64),
        query_map=raw["query_map"].astype(np.int64),
        reference_map=raw["reference_map"].astype(np.int64),
        pose=raw["pose"].astype(np.float64),
        inliers=raw["inliers"].astype(np.int64),
        q=factors["q"].to_numpy(np.int64),
        t=factors["t"].to_numpy(np.int64),
        meas_x=factors["meas_x"].to_numpy(np.float64),
        meas_y=factors["meas_y"].to_numpy(np.float64),
        meas_yaw=factors["meas_yaw"].to_numpy(np.float64),
        passed=raw["inliers"] > config.inlier_threshold,
        seq=seq,
        local_map_length_m=float(config.local_map_length_m),
        density_map_resolution_m=float(config.density_map_resolution_m),
        inlier_threshold=int(config.inlier_threshold),
        map_closures_version=str(raw["map_closures_version"]),
    )
