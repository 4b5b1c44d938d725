"""Score-matrix speed per descriptor family: the vectorised N x N matrix against a pairwise Python loop.

For N keyframes per family (default 1000: descriptors of a few synthetic scans with
the default config's parameters, turned by random yaw steps), times
``qcsa.scores.compute.score_matrix`` (the configured exclusion; only the valid past is
scored) and the family's ``pair_distance`` over a random sample of valid pairs,
extrapolates the loop to all valid pairs and prints the ratio.

    .venv/bin/python benchmarks/bench_scores.py [--n 1000] [--sample 200] [--families lidar_iris ...]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import yaml

from qcsa.descriptors.registry import build_descriptor
from qcsa.descriptors.ring_pp import RingPP
from qcsa.scores.compute import score_matrix

ROOT = Path(__file__).resolve().parents[1]


def synthetic_scan(rng: np.random.Generator, pillars: int = 40, points: int = 150) -> np.ndarray:
    """Points on vertical cylinders around a sensor 0.8 m above the floor (metres)."""
    centre, radius = rng.uniform(-14, 14, (pillars, 1, 2)), rng.uniform(0.2, 1.2, (pillars, 1, 1))
    angle = rng.uniform(0, 2 * np.pi, (pillars, points, 1))
    xy = centre + radius * np.concatenate([np.cos(angle), np.sin(angle)], axis=2)
    z = -0.8 + rng.uniform(0, 1, (pillars, points, 1)) * rng.uniform(0.3, 3.0, (pillars, 1, 1))
    return np.concatenate([xy, z], axis=2).reshape(-1, 3)


def turned(descriptor, array: np.ndarray, steps: int) -> np.ndarray:
    """The descriptor of the same scan turned by ``steps`` yaw steps (columns; RING++: angles)."""
    if isinstance(descriptor, RingPP):
        out = np.roll(array, steps, axis=1)
        out[:, :steps, -1] *= -1  # rows that wrap past 180 degrees: the projection moment flips
        return out
    return np.roll(array, steps, axis=-1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1000, help="keyframes per family")
    parser.add_argument("--sample", type=int, default=200, help="pairs timed in the Python loop")
    parser.add_argument("--scans", type=int, default=24, help="distinct synthetic scans")
    parser.add_argument("--families", nargs="*", help="descriptor names of config/config.yaml (default: all)")
    args = parser.parse_args()
    config = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    exclusion = config["retrieval"]["exclusion_frames"]
    entries = config["descriptors"]
    rng = np.random.default_rng(0)
    scans = [synthetic_scan(rng) for _ in range(args.scans)]
    valid_pairs = (args.n - exclusion) * (args.n - exclusion + 1) // 2
    print(f"N = {args.n}, exclusion {exclusion}: {valid_pairs} valid pairs; loop timed on {args.sample} pairs")
    print(f"{'family':<16}{'matrix [s]':>11}{'loop [ms/pair]':>16}{'loop, all pairs [s]':>21}{'ratio':>9}")
    for name in args.families or list(entries):
        descriptor = build_descriptor(entries[name]["kind"], entries[name]["params"])
        base, _ = descriptor.compute_all(scans)
        steps = descriptor.shape[-1] if not isinstance(descriptor, RingPP) else descriptor.half_angles
        pick, turn = rng.integers(0, len(base), args.n), rng.integers(0, steps, args.n)
        descriptors = np.stack([turned(descriptor, base[i], int(s)) for i, s in zip(pick, turn)])
        start = time.perf_counter()
        score_matrix(descriptor, descriptors, exclusion)
        matrix_s = time.perf_counter() - start
        q = rng.integers(exclusion, args.n, args.sample)
        t = (rng.random(args.sample) * (q - exclusion + 1)).astype(int)
        start = time.perf_counter()
        for qi, ti in zip(q, t):
            descriptor.pair_distance(descriptors[qi], descriptors[ti])
        per_pair = (time.perf_counter() - start) / args.sample
        loop_s = per_pair * valid_pairs
        print(f"{name:<16}{matrix_s:>11.2f}{1000 * per_pair:>16.3f}{loop_s:>21.1f}{loop_s / matrix_s:>8.0f}x")


if __name__ == "__main__":
    main()
