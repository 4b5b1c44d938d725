"""Extraction speed of the four handcrafted families, one thread, with RING++ and NDT-MC against their former code.

Reads ``--scans`` keyframe scans spread over one simulated sequence (default
``results/library_sim/sequences/lib04``; synthetic pillar scans when it is
absent), builds ScanContext++, LiDAR-Iris, RING++ and NDT-Map-Code from
config/config.yaml and times ``compute`` per scan in one BLAS/OpenMP/torch
thread: wall and CPU (process) ms/scan, against the 20 ms/scan target of
RING++ and NDT-MC. For those two, ``before`` is a verbatim copy of the
extraction they had before the vectorised rewrite, and for RING++ ``d50d50b``
one of its extraction at that commit (scipy's cKDTree for the neighbours), both
kept here only, to measure the speed-up in the same run; each such row also
prints the current code's CPU speed-up over it and the largest absolute and
relative difference between the two descriptors (0 = bit-identical). CPU time
is the steadier measure on a busy machine. Last, the loading of a range-image
scan into points (what every extraction, gate and training job does per scan)
against the former masked (H, W, 3) direction array, with the same columns.

    .venv/bin/python benchmarks/bench_extraction.py [--sequence DIR] [--scans 20] [--repeats 2]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
import torch
import yaml
from scipy.spatial import cKDTree
from threadpoolctl import threadpool_limits

from qcsa.descriptors.base import as_points
from qcsa.descriptors.ndt_map_code import MIN_EIGENVALUE_RATIO, NdtMapCode
from qcsa.descriptors.registry import build_descriptor
from qcsa.descriptors.ring_pp import RingPP, neighbourhood_features
from qcsa.io.scans import RangeImageScans, beam_directions, open_scans

ROOT = Path(__file__).resolve().parents[1]
FAMILIES = ("scan_context_pp", "lidar_iris", "ring_pp", "ndt_map_code")
TARGET_MS = {"ring_pp": 20.0, "ndt_map_code": 20.0}


class FormerRingPP(RingPP):
    """RING++ with the extraction before the rewrite: row-wise voxel unique, dense BEV, LAPACK eigenvalues."""

    def compute(self, points: np.ndarray) -> np.ndarray:
        xyz = as_points(points)
        height = xyz[:, 2] + self.height_offset_m
        keep = (
            (np.abs(xyz[:, 0]) < self.range_m)
            & (np.abs(xyz[:, 1]) < self.range_m)
            & (height > self.ground_m)
            & (height < self.max_height_m)
        )
        kept = np.column_stack([xyz[keep, :2], height[keep]])
        if self.voxel_m > 0:
            _, inverse, counts = np.unique(
                np.floor(kept / self.voxel_m).astype(np.int64), axis=0, return_inverse=True, return_counts=True
            )
            inverse = inverse.ravel()
            kept = np.stack([np.bincount(inverse, weights=kept[:, i]) for i in range(3)], 1) / counts[:, None]
        else:
            kept = np.unique(kept, axis=0)
        normalised = kept / np.array([self.range_m, self.range_m, self.max_height_m])
        row = np.clip(np.floor((normalised[:, 0] + 1.0) * 0.5 * self.cells), 0, self.cells - 1).astype(np.int64)
        col = np.clip(np.floor((normalised[:, 1] + 1.0) * 0.5 * self.cells), 0, self.cells - 1).astype(np.int64)
        cell = row * self.cells + col
        image = np.zeros((self.channels, self.cells * self.cells))
        if self.bev == "occupancy":
            image[0, cell] = 1.0
        elif len(normalised):
            features = former_point_features(normalised, self.neighbours)
            for channel in range(self.channels):
                np.maximum.at(image[channel], cell, features[:, channel])
        sinogram = (self.radon.tocsr() @ image.T).T.reshape(self.channels, self.half_angles, self.cells)
        tiring = np.abs(np.fft.rfft(sinogram, axis=-1))
        moment = sinogram @ self.detector
        return np.concatenate([tiring, moment[..., None]], axis=-1).astype(np.float32)


def former_point_features(points: np.ndarray, neighbours: int) -> np.ndarray:
    """The former RING++ point features (balanced k-d tree, einsum covariances, LAPACK eigenvalues)."""
    k = min(neighbours, len(points))
    _, index = cKDTree(points).query(points, k=k)
    index = np.asarray(index).reshape(len(points), k)
    hood = points[index]
    centred = hood - hood.mean(axis=1, keepdims=True)
    covariance = np.einsum("nki,nkj->nij", centred, centred) / k
    eigen = np.linalg.eigvalsh(covariance)[:, ::-1].clip(min=0.0)
    total = eigen.sum(axis=1)
    safe_total = np.where(total > 0, total, 1.0)
    share = eigen / safe_total[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        entropy = -np.where(share > 0, share * np.log(share), 0.0).sum(axis=1)
    planar = np.linalg.eigvalsh(covariance[:, :2, :2]).clip(min=0.0)
    features = np.column_stack(
        [
            eigen[:, 2] / safe_total,
            np.cbrt(eigen.prod(axis=1)) / safe_total,
            entropy,
            np.where(planar[:, 1] > 0, planar[:, 0] / np.where(planar[:, 1] > 0, planar[:, 1], 1.0), 0.0),
            hood[:, :, 2].max(axis=1) - hood[:, :, 2].min(axis=1),
            hood[:, :, 2].var(axis=1),
        ]
    )
    return np.where(total[:, None] > 0, features, 0.0)


class HeadRingPP(RingPP):
    """RING++ with the extraction of commit d50d50b: the point features' neighbours from scipy's cKDTree."""

    def bev_cells(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        normalised = self.normalised_points(points)
        row = np.clip(np.floor((normalised[:, 0] + 1.0) * 0.5 * self.cells), 0, self.cells - 1).astype(np.int64)
        col = np.clip(np.floor((normalised[:, 1] + 1.0) * 0.5 * self.cells), 0, self.cells - 1).astype(np.int64)
        cell = row * self.cells + col
        if self.bev == "occupancy" or not len(normalised):
            occupied = np.unique(cell)
            return occupied, np.ones((len(occupied), self.channels))
        order = np.argsort(cell, kind="stable")
        cell = cell[order]
        starts = np.flatnonzero(np.r_[True, cell[1:] != cell[:-1]])
        features = head_point_features(normalised, self.neighbours)[order]
        return cell[starts], np.maximum(np.maximum.reduceat(features, starts, axis=0), 0.0)


def head_point_features(points: np.ndarray, neighbours: int) -> np.ndarray:
    """The RING++ point features with the neighbour search of commit d50d50b (unbalanced cKDTree)."""
    k = min(neighbours, len(points))
    tree = cKDTree(points, leafsize=24, balanced_tree=False, compact_nodes=False)
    return neighbourhood_features(points, np.asarray(tree.query(points, k=k)[1]).reshape(len(points), k))


class FormerNdtMapCode(NdtMapCode):
    """NDT-Map-Code with the NDT cells before the rewrite: row-wise voxel unique, nine covariance bincounts."""

    def cells(self, points: np.ndarray) -> dict[str, np.ndarray]:
        xyz = as_points(points)
        xyz[:, 2] += self.height_offset_m
        voxel_of_point = np.floor(xyz / self.cell_m).astype(np.int64)
        voxels, inverse, counts = np.unique(voxel_of_point[:, ::-1], axis=0, return_inverse=True, return_counts=True)
        inverse = inverse.ravel()
        sums = np.stack([np.bincount(inverse, weights=xyz[:, i], minlength=len(voxels)) for i in range(3)], 1)
        means = sums / counts[:, None]
        centred = xyz - means[inverse]
        outer = centred[:, :, None] * centred[:, None, :]
        population = (
            np.stack(
                [
                    np.bincount(inverse, weights=outer[:, i, j], minlength=len(voxels))
                    for i in range(3)
                    for j in range(3)
                ],
                axis=1,
            ).reshape(-1, 3, 3)
            / counts[:, None, None]
        )
        enough = counts >= self.min_points
        covariance = population[enough] * ((counts[enough] - 1.0) / counts[enough])[:, None, None]
        eigenvalues = np.linalg.eigvalsh(covariance)
        valid = (eigenvalues[:, 0] >= 0) & (eigenvalues[:, 2] > 0)
        eigenvalues = eigenvalues[valid]
        floor = MIN_EIGENVALUE_RATIO * eigenvalues[:, 2:3]
        eigenvalues[:, :2] = np.maximum(eigenvalues[:, :2], floor)
        return {"mean": means[enough][valid], "eigenvalues": eigenvalues}


#: Former code per family, oldest first: row label and class.
FORMER = {
    "ring_pp": [("before", FormerRingPP), ("d50d50b", HeadRingPP)],
    "ndt_map_code": [("before", FormerNdtMapCode)],
}


def load_scans(folder: Path, count: int) -> tuple[list[np.ndarray], str]:
    """``count`` scans spread evenly over the sequence in ``folder``, or synthetic pillar scans if it is absent."""
    if (folder / "scans").is_dir():
        store = open_scans(folder / "scans")
        picks = np.linspace(0, len(store) - 1, min(count, len(store))).round().astype(int)
        return [store.load(int(k)) for k in picks], f"{folder} (scans {picks[0]}..{picks[-1]})"
    rng = np.random.default_rng(0)
    scans = []
    for _ in range(count):
        centre, radius = rng.uniform(-18, 18, (120, 1, 2)), rng.uniform(0.2, 1.2, (120, 1, 1))
        angle = rng.uniform(0, 2 * np.pi, (120, 500, 1))
        xy = centre + radius * np.concatenate([np.cos(angle), np.sin(angle)], axis=2)
        z = -0.8 + rng.uniform(0, 1, (120, 500, 1)) * rng.uniform(0.3, 3.0, (120, 1, 1))
        scans.append(np.concatenate([xy, z], axis=2).reshape(-1, 3).astype(np.float32))
    return scans, f"synthetic pillar scans ({folder} not found)"


def time_compute(descriptor, scans: list[np.ndarray], repeats: int) -> tuple[float, float, np.ndarray]:
    """Best-of-``repeats`` wall and CPU ms/scan of ``descriptor.compute`` over ``scans`` (after one warm-up scan)."""
    descriptor.compute(scans[0])
    wall, cpu = np.inf, np.inf
    for _ in range(repeats):
        start_wall, start_cpu = time.perf_counter(), time.process_time()
        descriptors = np.stack([descriptor.compute(points) for points in scans])
        wall = min(wall, 1000.0 * (time.perf_counter() - start_wall) / len(scans))
        cpu = min(cpu, 1000.0 * (time.process_time() - start_cpu) / len(scans))
    return wall, cpu, descriptors


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sequence", type=Path, default=ROOT / "results" / "library_sim" / "sequences" / "lib04")
    parser.add_argument("--scans", type=int, default=20, help="scans timed per family")
    parser.add_argument("--repeats", type=int, default=2, help="timed passes over the scans (the best is printed)")
    args = parser.parse_args()
    entries = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["descriptors"]
    scans, source = load_scans(args.sequence, args.scans)
    torch.set_num_threads(1)
    print(f"{len(scans)} scans from {source}, {np.mean([len(p) for p in scans]):.0f} points each")
    print(f"one thread; load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    header = f"{'family':<16}{'code':<8}{'wall ms/scan':>13}{'CPU ms/scan':>13}{'target':>8}"
    print(f"{header}{'after x':>9}{'max |diff|':>12}{'max rel':>10}  (after's CPU speed-up and difference vs the row)")
    with threadpool_limits(limits=1):
        for name in FAMILIES:
            params = entries[name]["params"]
            wall, cpu, descriptors = time_compute(build_descriptor(entries[name]["kind"], params), scans, args.repeats)
            target = f"{TARGET_MS[name]:.0f}" if name in TARGET_MS else ""
            label = "after" if name in FORMER else "now"
            for former_label, former_class in FORMER.get(name, []):
                former_wall, former_cpu, former = time_compute(former_class(**params), scans, args.repeats)
                absolute, relative = differences(descriptors, former)
                print(
                    f"{name:<16}{former_label:<8}{former_wall:>13.1f}{former_cpu:>13.1f}{target:>8}"
                    f"{former_cpu / cpu:>8.1f}x{absolute:>12.2e}{relative:>10.1e}"
                )
            print(f"{name:<16}{label:<8}{wall:>13.1f}{cpu:>13.1f}{target:>8}")
    if (args.sequence / "scans" / "ranges.npy").is_file():
        print_scan_loading(RangeImageScans(args.sequence / "scans"), args.repeats)


def former_load(store: RangeImageScans, k: int) -> np.ndarray:
    """Scan k as points the former way: the (H, W, 3) beam directions indexed with the return mask."""
    ranges = store.load_range_image(k)
    valid = ranges > 0
    return (beam_directions(store.elevation, store.azimuth)[valid] * ranges[valid][:, None]).astype(np.float32)


def print_scan_loading(store: RangeImageScans, repeats: int) -> None:
    """Best-of-``repeats`` wall/CPU ms per scan of loading every scan of ``store``, former vs current code."""
    timings = {}
    for label, load in (("before", lambda k: former_load(store, k)), ("now", store.load)):
        wall, cpu = np.inf, np.inf
        for _ in range(repeats):
            start_wall, start_cpu = time.perf_counter(), time.process_time()
            for k in range(len(store)):
                load(k)
            wall = min(wall, 1000.0 * (time.perf_counter() - start_wall) / len(store))
            cpu = min(cpu, 1000.0 * (time.process_time() - start_cpu) / len(store))
        timings[label] = wall, cpu
    (former_wall, former_cpu), (wall, cpu) = timings["before"], timings["now"]
    identical = all(np.array_equal(store.load(k), former_load(store, k)) for k in range(len(store)))
    verdict = "bit-identical" if identical else "DIFFERENT"
    print(f"{'scan loading':<16}{'before':<8}{former_wall:>13.2f}{former_cpu:>13.2f}{'':>8}"
          f"{former_cpu / cpu:>8.1f}x{verdict:>22}  ({len(store)} scans)")  # fmt: skip
    print(f"{'scan loading':<16}{'now':<8}{wall:>13.2f}{cpu:>13.2f}")


def differences(descriptors: np.ndarray, former: np.ndarray) -> tuple[float, float]:
    """Largest absolute and relative (to the former value; 0 where both are 0) difference of two descriptor stacks."""
    absolute = np.abs(descriptors.astype(np.float64) - former)
    reference = np.abs(former.astype(np.float64))
    relative = np.divide(absolute, reference, out=np.where(absolute > 0, np.inf, 0.0), where=reference > 0)
    return float(absolute.max()), float(relative.max())


if __name__ == "__main__":
    main()
