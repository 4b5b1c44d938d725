"""G-ICP gate benchmark: small_gicp vs Open3D on the same pairs.

Prints milliseconds per pair for both backends (scan preprocessing, alignment
plus the fitness pass, and the standalone total of one pair with both scans
preprocessed), the Open3D / small_gicp ratio, how often the two gate decisions
agree, and the gate pass rates of true and look-alike pairs.

Pairs come from a simulated sequence when ``--sequence`` names a folder in the
standard format (true pairs: reference loop pairs; look-alike pairs: keyframes
more than ``aliasing.wrong_far_m`` apart with headings within the loop
rotation threshold), or otherwise from a ray-cast synthetic shelf hall. The
initial yaw is the reference relative yaw plus a uniform +-3 deg error (the
resolution of a 6 deg ScanContext sector). Settings come from
``config/config.yaml`` (``gate``), overridable on the command line.

    .venv/bin/python benchmarks/bench_gate.py [--sequence results/library_sim/sequences/lib01]
        [--pairs 40] [--voxel 0.25] [--max-corr 1.0] [--threads 1]
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sequence", type=Path, help="sequence folder (keyframes.parquet + scans/)")
    parser.add_argument("--pairs", type=int, default=40, help="pairs per kind (true, look-alike)")
    parser.add_argument("--voxel", type=float, help="override gate.voxel_m")
    parser.add_argument("--max-corr", type=float, help="override gate.max_correspondence_m")
    parser.add_argument(
        "--threads", type=int, default=1, help="threads of both libraries (OMP_NUM_THREADS for Open3D)"
    )
    parser.add_argument("--seed", type=int, default=0)
    return parser.parse_args()


ARGS = parse_args()
os.environ["OMP_NUM_THREADS"] = str(ARGS.threads)  # Open3D reads it when it is imported

import time  # noqa: E402

import numpy as np  # noqa: E402
import open3d as o3d  # noqa: E402
import yaml  # noqa: E402

from qcsa.config import GateConfig, LabelsConfig  # noqa: E402
from qcsa.gate.registration import prepare_scan, register  # noqa: E402
from qcsa.gate.table import passes_gate  # noqa: E402
from qcsa.io.sequence import load_sequence, planar_poses  # noqa: E402
from qcsa.labels import labels_from_keyframes  # noqa: E402
from qcsa.poses import relative_pose_error, se2_relative, transform_to_se2  # noqa: E402

SHELF_PERIOD_M = 3.0


def hall_mesh(rng: np.random.Generator) -> o3d.t.geometry.RaycastingScene:
    """A 60 x 14 x 3 m hall (floor, ceiling, walls) with two shelf rows every 3 m along x and a few boxes."""
    boxes = [([-5, -7, -0.1], [65, 7, 0]), ([-5, -7, 3], [65, 7, 3.1]), ([-5, -7.1, 0], [65, -7, 3]),
             ([-5, 7, 0], [65, 7.1, 3]), ([-5.1, -7, 0], [-5, 7, 3]), ([65, -7, 0], [65.1, 7, 3])]
    for x0 in np.arange(0.0, 60.0, SHELF_PERIOD_M):
        for y_lo, y_hi in ((-5.0, -1.0), (1.0, 5.0)):
            x = x0 + rng.uniform(-0.15, 0.15)
            boxes.append(([x, y_lo, 0], [x + 2.0, y_hi, rng.uniform(1.9, 2.3)]))
    for _ in range(10):
        cx, cy = rng.uniform([0, -6.5], [60, 6.5])
        boxes.append(([cx - 0.3, cy - 0.3, 0], [cx + 0.3, cy + 0.3, rng.uniform(0.5, 1.5)]))
    scene = o3d.t.geometry.RaycastingScene()
    for lo, hi in boxes:
        box = o3d.geometry.TriangleMesh.create_box(*(np.subtract(hi, lo)))
        scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(box.translate(lo)))
    return scene


def lidar_scan(
    scene: o3d.t.geometry.RaycastingScene, pose: np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    """A 64 x 1024 spinning-LiDAR scan (+-22.5 deg, 2 cm range noise) from pose (x, y, yaw) at 0.8 m."""
    elevation = np.deg2rad(np.linspace(-22.5, 22.5, 64))[:, None]
    azimuth = np.linspace(-np.pi, np.pi, 1024, endpoint=False)[None, :]
    directions = (np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth), np.sin(elevation))
    local = np.stack(np.broadcast_arrays(*directions), -1).reshape(-1, 3)
    c, s = np.cos(pose[2]), np.sin(pose[2])
    world = local @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T
    origin = np.broadcast_to([pose[0], pose[1], 0.8], world.shape)
    ranges = scene.cast_rays(o3d.core.Tensor(np.hstack([origin, world]).astype(np.float32)))["t_hit"].numpy()
    ok = np.isfinite(ranges) & (ranges > 0.5) & (ranges < 50.0)
    return (local[ok] * (ranges[ok] + rng.normal(0, 0.02, ok.sum()))[:, None]).astype(np.float32)


def synthetic_pairs(n: int, rng: np.random.Generator):
    """n true (0-0.3 m apart) and n look-alike (one shelf period or 7-15 m along the rows) scan pairs."""
    scene = hall_mesh(rng)
    pairs = []
    for kind in ("true", "look-alike"):
        for _ in range(n):
            query = np.array([rng.uniform(8, 52), rng.uniform(-0.3, 0.3), rng.uniform(-np.pi, np.pi)])
            step = 0.0 if kind == "true" else rng.choice([SHELF_PERIOD_M, rng.uniform(7, 15)])
            offset = [step * rng.choice([-1, 1]), 0.0, np.deg2rad(rng.uniform(-10, 10))]
            database = query + offset + [rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), 0.0]
            scans = lidar_scan(scene, query, rng), lidar_scan(scene, database, rng)
            pairs.append((kind, *scans, se2_relative(query, database)))
    return pairs


def sequence_pairs(folder: Path, n: int, raw: dict, rng: np.random.Generator):
    """n reference loop pairs and n look-alike pairs of one sequence, with their scans."""
    sequence = load_sequence(folder)
    reference = planar_poses(sequence.keyframes, "ref")
    labels = labels_from_keyframes(sequence.keyframes, LabelsConfig(**raw["labels"]))
    q, t = np.tril_indices(len(reference), k=-raw["retrieval"]["exclusion_frames"])
    relative = se2_relative(reference[q], reference[t])
    far = (np.hypot(relative[:, 0], relative[:, 1]) > raw["aliasing"]["wrong_far_m"]) & (
        np.abs(np.rad2deg(relative[:, 2])) < raw["labels"]["loop_max_rotation_deg"]
    )
    chosen = {
        "true": labels.loop_pairs[rng.permutation(len(labels.loop_pairs))[:n]],
        "look-alike": np.column_stack([q[far], t[far]])[rng.permutation(int(far.sum()))[:n]],
    }
    print(
        f"{folder}: {len(reference)} keyframes, {len(labels.loop_pairs)} reference loop pairs, "
        f"{int(far.sum())} look-alike candidates"
    )
    load = sequence.scans.load
    return [
        (kind, load(int(a)), load(int(b)), se2_relative(reference[a], reference[b]))
        for kind, pairs in chosen.items()
        for a, b in pairs
    ]


def run(pairs, config: GateConfig, threads: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Register every pair with one backend; per-pair times, decisions and pose errors."""
    yaw_error = np.deg2rad(rng.uniform(-3.0, 3.0, len(pairs)))
    prep_ms, align_ms, passed, translation_m, rotation_deg = [], [], [], [], []
    for (_, query_scan, database_scan, relative), error in zip(pairs, yaw_error):
        start = time.perf_counter()
        query = prepare_scan(query_scan, config, threads)
        database = prepare_scan(database_scan, config, threads)
        prep_ms.append(0.5e3 * (time.perf_counter() - start))
        result = register(query, database, relative[2] + error, config, threads)
        align_ms.append(result.runtime_ms)
        passed.append(bool(passes_gate(result.fitness, result.inlier_rmse, config)))
        e_t, e_r = relative_pose_error(transform_to_se2(result.transform), relative)
        translation_m.append(e_t)
        rotation_deg.append(e_r)
    return {k: np.array(v) for k, v in dict(prep_ms=prep_ms, align_ms=align_ms, passed=passed,
                                             translation_m=translation_m, rotation_deg=rotation_deg).items()}


def main() -> None:
    raw = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    gate = dict(raw["gate"])
    if ARGS.voxel is not None:
        gate["voxel_m"] = ARGS.voxel
    if ARGS.max_corr is not None:
        gate["max_correspondence_m"] = ARGS.max_corr
    rng = np.random.default_rng(ARGS.seed)
    if ARGS.sequence:
        pairs = sequence_pairs(ARGS.sequence, ARGS.pairs, raw, rng)
    else:
        pairs = synthetic_pairs(ARGS.pairs, rng)
    kinds = np.array([p[0] for p in pairs])
    print(f"{len(pairs)} pairs, median {np.median([len(p[1]) for p in pairs]):.0f} raw points per scan; "
          f"voxel {gate['voxel_m']} m, max correspondence {gate['max_correspondence_m']} m, "
          f"{gate['max_iterations']} iterations, {ARGS.threads} thread(s)")
    results = {}
    for backend in ("small_gicp", "open3d"):
        config = GateConfig(**{**gate, "backend": backend})
        results[backend] = run(pairs, config, ARGS.threads, np.random.default_rng(ARGS.seed + 1))
    header = ("backend", "prep ms/scan", "align ms p50", "align p95", "pair ms p50", "pair p95",
              "true pass", "look-alike pass", "true pose ok")
    print("\n" + "  ".join(f"{h:>{max(len(h), 10)}}" for h in header))
    medians = {}
    for backend, r in results.items():
        pair_ms = r["align_ms"] + 2 * r["prep_ms"]
        pose_ok = (r["translation_m"] < 0.3) & (r["rotation_deg"] < 3.0)
        medians[backend] = {
            "prep": np.median(r["prep_ms"]), "align": np.median(r["align_ms"]), "pair": np.median(pair_ms)
        }
        row = (
            np.median(r["prep_ms"]), np.median(r["align_ms"]), np.percentile(r["align_ms"], 95),
            np.median(pair_ms), np.percentile(pair_ms, 95),
            r["passed"][kinds == "true"].mean(), r["passed"][kinds != "true"].mean(),
            pose_ok[kinds == "true"].mean(),
        )
        print(f"{backend:>10}  " + "  ".join(f"{v:>{max(len(h), 10)}.2f}" for h, v in zip(header[1:], row)))
    ratio = {k: medians["open3d"][k] / medians["small_gicp"][k] for k in ("prep", "align", "pair")}
    print(
        f"\nOpen3D / small_gicp time ratio: alignment {ratio['align']:.2f}x, "
        f"preprocessing {ratio['prep']:.2f}x, whole pair {ratio['pair']:.2f}x"
    )
    small, o3d_ = results["small_gicp"], results["open3d"]
    agree = small["passed"] == o3d_["passed"]
    print(f"decision agreement: {agree.mean():.3f} ({int(agree.sum())}/{len(agree)} pairs)")


if __name__ == "__main__":
    sys.exit(main())
