"""Streaming admitter latency: per-keyframe cost of the descriptor stage against the database size, one thread.

Feeds ``qcsa.online.Admitter`` up to 20k keyframes of random unit descriptors (``--dim`` floats, 20 by
default: the size of a ScanContext ring key; 256 is a learned global descriptor) scored by cosine distance,
with a revisit of an earlier stretch every 500 keyframes so that queries trigger, representatives go to the
gate and suppression acts. The gate is a constant-time stub (G-ICP is excluded), extraction is excluded (the
descriptors are given). At each database size the median wall time of ``add()`` over ``--window`` keyframes
is printed, split into the family's scoring (``distances`` on one query row) and QCSA's own work (top-M
selection, look-ahead window, paths, LLR lookups, best segment, a_delta, representatives, suppression);
the growth exponent is the slope of log(latency) against log(size).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_online.py [--dim 20] [--window 200]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
import yaml

from qcsa.calibration import FoldCalibration, LlrMap
from qcsa.config import GateConfig
from qcsa.descriptors.base import Descriptor
from qcsa.gate.registration import Registration
from qcsa.online import Admitter

ROOT = Path(__file__).resolve().parents[1]
SIZES = (1_000, 2_000, 5_000, 10_000, 20_000)


class TimedCosine(Descriptor):
    """Unit vectors scored by cosine distance 1 - <a, b> (no yaw); accumulates the seconds spent scoring."""

    def __init__(self):
        self.seconds = 0.0

    def compute(self, points: np.ndarray) -> np.ndarray:
        raise NotImplementedError("the benchmark gives descriptors")

    def distances(self, queries: np.ndarray, database: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        start = time.perf_counter()
        scores = (1.0 - queries @ database.T).astype(np.float32)
        yaw = np.full(scores.shape, np.nan, dtype=np.float32)
        self.seconds += time.perf_counter() - start
        return scores, yaw


def descriptors(n: int, dim: int, rng: np.random.Generator) -> np.ndarray:
    """(n, dim) float32 unit vectors; every 500th keyframe starts a 30-keyframe revisit of an older stretch."""
    values = rng.normal(size=(n, dim))
    for start in range(500, n - 30, 500):
        old = rng.integers(0, start - 100)
        values[start : start + 30] = values[old : old + 30] + 0.1 * rng.normal(size=(30, dim))
    return (values / np.linalg.norm(values, axis=1, keepdims=True)).astype(np.float32)


def calibration(horizon: tuple[int, int]) -> FoldCalibration:
    """A fold whose LLR rewards distances below 0.5 and whose a_delta only revisit segments reach."""
    grid = np.linspace(0.0, 2.0, 201)
    llr = np.clip(3.0 - 6.0 * grid, -3.0, 3.0)
    maxima = np.sort(np.random.default_rng(0).normal(0.0, 3.0, 200))
    llr_map = LlrMap(grid, llr, grid * 0, grid * 0, 100, 100, valid=True)
    return FoldCalibration("bench", ("a", "b"), horizon, llr_map, llr_map, maxima, maxima, ())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--dim", type=int, default=20, help="descriptor length (floats)")
    parser.add_argument("--window", type=int, default=200, help="keyframes timed at each database size")
    args = parser.parse_args()
    config = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    qcsa, retrieval = config["qcsa"], config["retrieval"]
    horizon = tuple(qcsa["horizon"])
    family = TimedCosine()
    stub = Registration(np.eye(4), 1.0, 0.0, 0.0)  # passes: factors are inserted and suppress later pairs
    admitter = Admitter(
        calibration(horizon), family, delta=qcsa["delta"], top_m=retrieval["top_m"],
        exclusion=retrieval["exclusion_frames"], horizon=horizon, directions=qcsa["directions"],
        representatives=qcsa["representatives"], suppression_frames=qcsa["suppression_frames"],
        cluster_size_m=config["labels"]["cluster_size_m"], gate_config=GateConfig.model_validate(config["gate"]),
        gate=lambda request: stub,
    )  # fmt: skip
    n_total = SIZES[-1] + args.window
    values = descriptors(n_total, args.dim, np.random.default_rng(1))
    pose = np.eye(4)
    print(f"dim {args.dim}, M {retrieval['top_m']}, horizon {horizon}, directions {qcsa['directions']}, "
          f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}")  # fmt: skip
    print(f"{'database':>9} {'add ms':>8} {'scoring ms':>11} {'QCSA ms':>8}")
    medians, factors = [], 0
    k = 0
    for size in SIZES:
        while k < size:
            pose[0, 3] = 0.3 * k
            factors += len(admitter.add(k, odometry_pose=pose, descriptor=values[k]))
            k += 1
        total, scoring = [], []
        for _ in range(args.window):
            pose[0, 3] = 0.3 * k
            before, start = family.seconds, time.perf_counter()
            factors += len(admitter.add(k, odometry_pose=pose, descriptor=values[k]))
            total.append(time.perf_counter() - start)
            scoring.append(family.seconds - before)
            k += 1
        total_ms, scoring_ms = 1e3 * np.median(total), 1e3 * np.median(scoring)
        own_ms = 1e3 * np.median(np.subtract(total, scoring))
        medians.append(total_ms)
        print(f"{size:>9} {total_ms:>8.3f} {scoring_ms:>11.3f} {own_ms:>8.3f}")
    factors += len(admitter.finish())
    slope = np.polyfit(np.log(SIZES), np.log(medians), 1)[0]
    print(f"growth exponent (median add() latency ~ size^a): a = {slope:.2f}; {factors} factors, "
          f"{admitter.n_gate_evaluations} gate evaluations over {admitter.n_keyframes} keyframes")  # fmt: skip
    target = "meets" if medians[-1] < 1.0 else "misses"
    print(f"at {SIZES[-1]} keyframes: {medians[-1]:.3f} ms per keyframe ({target} the 1 ms target)")


if __name__ == "__main__":
    main()
