"""Scores -> calibration -> QCSA admission on a synthetic N-keyframe route, "paths" storage up to 20,000 keyframes.

The route visits L = N / 5 places in laps (every third lap reversed); a keyframe's descriptor is its place's
random 20-float pattern plus noise, and a tenth of the places copy another place's pattern (look-alikes), so
revisits form forward and reverse segments and hard negatives exist. The family is a Euclidean distance
between the vectors, built through the descriptor registry (``bench_score_scale:VectorDistance``). Labels come
from the construction: one motion cluster per keyframe, loop pairs = visits of the same place; the reference
segments are the lap pairs (the labels stage's own N x N construction is not what is measured here).

Per N, one subprocess (one thread) runs, with the default config's retrieval, qcsa, sweeps, labels, llr_tests
and scores values:

* scores: ``qcsa.scores.compute.paths_score_file`` ("paths") or ``score_matrix`` + ``ScoreFile.from_matrix`` ("dense");
* calibration: ``qcsa.calibration.calibration_samples``, ``calibration_sequence``, ``fit_fold_maps`` and
  ``calibrate_fold`` (the sequence calibrates a fold
  for itself under another name: in-sample, for timing only);
* admission: ``qcsa.admission.qcsa.triggered_representatives`` at the default delta;
* seqslam: ``qcsa.admission.seqslam.SeqSlamSearch`` over the score blocks at the default ``seqslam`` values (the
  score job runs it on the blocks as they pass; here the blocks are scored again, which the vector distance
  makes cheap), or ``seqslam_matches`` on the dense matrix.

It prints wall seconds and memory per stage (peak of numpy allocations by tracemalloc during the stage, and the
process's peak resident set, ru_maxrss, after it), the growth exponent of time vs N (least-squares slope of
log time on log N) per stage for "paths", and the targets (<= 8 GiB, <= 10 min at the largest N).

    OMP_NUM_THREADS=1 nice -n 10 .venv/bin/python benchmarks/bench_score_scale.py \\
        [--sizes 1000 2000 5000 10000 20000] [--dense-sizes 1000 2000 5000]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
import yaml

from qcsa.descriptors.base import Descriptor

ROOT = Path(__file__).resolve().parents[1]
STAGES = ("scores", "calibration", "admission", "seqslam")
DIMENSION, NOISE, LAPS = 20, 0.35, 5


class VectorDistance(Descriptor):
    """Euclidean distance between stacked float vectors (lower is better); no yaw estimate."""

    def compute(self, points: np.ndarray) -> np.ndarray:
        raise NotImplementedError("the benchmark's descriptors are synthetic vectors, not computed from scans")

    def distances(self, queries: np.ndarray, database: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(Q, D) float32 distances and NaN yaw."""
        q, d = np.asarray(queries, dtype=np.float64), np.asarray(database, dtype=np.float64)
        squared = (q**2).sum(axis=1)[:, None] + (d**2).sum(axis=1)[None, :] - 2.0 * (q @ d.T)
        scores = np.sqrt(np.maximum(squared, 0.0)).astype(np.float32)
        return scores, np.full(scores.shape, np.nan, dtype=np.float32)


def route(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(N,) place of each keyframe and (N, DIMENSION) float32 descriptors (module docstring)."""
    places = max(n // LAPS, 1)
    lap, position = np.divmod(np.arange(n), places)
    place = np.where(lap % 3 == 2, places - 1 - position, position)
    patterns = rng.normal(0.0, 1.0, (places, DIMENSION))
    alike = rng.choice(places, size=places // 10, replace=False)
    patterns[alike] = patterns[rng.choice(places, size=len(alike))] + rng.normal(0.0, 0.1, (len(alike), DIMENSION))
    descriptors = patterns[place] + rng.normal(0.0, NOISE, (n, DIMENSION))
    return place, descriptors.astype(np.float32)


def route_labels(place: np.ndarray, min_gap: int):
    """ReferenceLabels: one cluster per keyframe, loop pairs = visits of the same place at least ``min_gap``
    keyframes apart, one reference segment per pair of laps (direction +1 when both laps run the same way)."""
    from qcsa.labels import ReferenceLabels

    n, places = len(place), int(place.max()) + 1
    order = np.argsort(place, kind="stable")  # keyframes grouped by place, in time order
    counts = np.bincount(place, minlength=places)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    loops = [
        np.column_stack([order[first[counts > a] + a], order[first[counts > a] + b]])
        for a in range(counts.max())
        for b in range(a)
    ]
    loops = np.concatenate(loops) if loops else np.zeros((0, 2), dtype=np.int64)
    loops = loops[loops[:, 0] - loops[:, 1] >= min_gap]
    loops = loops[np.lexsort((loops[:, 1], loops[:, 0]))].astype(np.int64)
    laps = n // places + 1
    lap = np.arange(n) // places
    lap_pairs, segment = np.unique(lap[loops[:, 0]] * laps + lap[loops[:, 1]], return_inverse=True)
    lap_q, lap_t = np.divmod(lap_pairs, laps)
    direction = np.where((lap_q % 3 == 2) == (lap_t % 3 == 2), 1, -1).astype(np.int8)
    return ReferenceLabels(np.arange(n, dtype=np.int64), loops, loops.copy(), segment.astype(np.int64), direction)


def child(n: int, storage: str) -> dict:
    """Run the three stages once at N keyframes with ``storage``; wall s and memory per stage."""
    import torch

    torch.set_num_threads(1)
    from qcsa.admission.qcsa import SegmentSettings, triggered_representatives
    from qcsa.admission.seqslam import SeqSlamSearch, seqslam_matches
    from qcsa.calibration import calibrate_fold, calibration_samples, calibration_sequence, fit_fold_maps
    from qcsa.config import LabelsConfig, SeqSlamConfig
    from qcsa.descriptors.registry import build_descriptor
    from qcsa.scores.compute import paths_score_file, score_blocks, score_matrix
    from qcsa.scores.storage import ScoreFile

    config = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    retrieval, qcsa, scores_config = config["retrieval"], config["qcsa"], config["scores"]
    exclusion, m = retrieval["exclusion_frames"], retrieval["top_m"]
    horizon, directions = tuple(qcsa["horizon"]), qcsa["directions"]
    h_max = max(h[1] for h in [qcsa["horizon"], *config["sweeps"]["horizon"]])
    place, descriptors = route(n, np.random.default_rng(0))
    labels = route_labels(place, exclusion)
    family = build_descriptor("bench_score_scale:VectorDistance", {})
    result = {"n": n, "storage": storage, "loop_pairs": len(labels.loop_pairs)}
    tracemalloc.start()

    def stage(name, run):
        tracemalloc.reset_peak()
        start = time.perf_counter()
        value = run()
        result[f"{name}_s"] = time.perf_counter() - start
        result[f"{name}_traced_mib"] = tracemalloc.get_traced_memory()[1] / 2**20
        result[f"{name}_maxrss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**10
        return value

    def scores():
        if storage == "paths":
            return paths_score_file(
                "vec", "bench", family, descriptors, exclusion, m=m, directions=directions, h_max=h_max,
                null_pairs=scores_config["null_pairs"], rng=np.random.default_rng(scores_config["seed"]),
            )  # fmt: skip
        matrix, yaw = score_matrix(family, descriptors, exclusion)
        return ScoreFile.from_matrix("vec", "bench", "bench", exclusion, matrix, yaw, m)

    score_file = stage("scores", scores)

    def calibration():
        labels_config = LabelsConfig(**config["labels"])
        samples = calibration_samples(
            score_file, labels, labels_config=labels_config,
            generic_null_max_samples=config["llr_tests"]["generic_null_max_samples"],
            rng=np.random.default_rng(config["llr_tests"]["seed"]),
        )  # fmt: skip
        sequence = calibration_sequence(
            "bench-cal", score_file, labels, directions=directions, horizon=horizon, labels_config=labels_config
        )
        maps = fit_fold_maps(
            ["bench-cal"], {"bench-cal": samples}, clip=tuple(qcsa["llr_clip"]), grid_points=qcsa["kde_grid_points"],
            min_samples=qcsa["kde_min_samples"], min_bandwidth_fraction=qcsa["kde_min_bandwidth_fraction"],
        )  # fmt: skip
        return calibrate_fold("bench", [sequence], maps, horizon=horizon)

    fold = stage("calibration", calibration)
    settings = SegmentSettings(directions, horizon, qcsa["representatives"])
    trigger = stage("admission", lambda: triggered_representatives(score_file, fold, qcsa["delta"], settings))
    seqslam_config = SeqSlamConfig(**config["seqslam"])

    def seqslam():
        if storage == "dense":
            return seqslam_matches(score_file.dense_scores, seqslam_config, score_file.dense_yaw)
        search = SeqSlamSearch(n, seqslam_config)
        for start, _, block_scores, block_yaw in score_blocks(family, descriptors, exclusion):
            search.add_rows(start, block_scores, block_yaw)
        return search.matches()

    result["seqslam_matches"] = len(stage("seqslam", seqslam).q)
    result["stored_pairs"] = len(score_file.pairs.keys) if score_file.pairs is not None else n * n
    result["triggered_queries"] = int(trigger.triggered["segment_id"].nunique())
    result["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**10
    return result


def run_child(n: int, storage: str) -> dict:
    """:func:`child` in a fresh one-thread process (its own peak resident set)."""
    env = os.environ | {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    command = [sys.executable, str(Path(__file__).resolve()), "--child", str(n), storage]
    output = subprocess.run(command, check=True, capture_output=True, text=True, env=env).stdout
    return json.loads(output.strip().splitlines()[-1])


def growth_exponent(sizes: list[int], seconds: list[float]) -> float:
    """Slope of log(seconds) on log(N), least squares."""
    return float(np.polyfit(np.log(sizes), np.log(seconds), 1)[0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 2000, 5000, 10000, 20000])
    parser.add_argument("--dense-sizes", type=int, nargs="*", default=[1000, 2000, 5000])
    parser.add_argument("--child", nargs=2, metavar=("N", "STORAGE"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(child(int(args.child[0]), args.child[1])))
        return
    header = f"{'storage':<8}{'N':>7}{'stored pairs':>14}"
    header += "".join(f"{name + ' [s]':>16}{'traced MiB':>11}" for name in STAGES)
    print(header + f"{'total [s]':>11}{'peak RSS MiB':>14}{'triggered q':>13}")
    rows = {"paths": [], "dense": []}
    for storage, sizes in (("dense", args.dense_sizes), ("paths", args.sizes)):
        for n in sizes:
            row = run_child(n, storage)
            rows[storage].append(row)
            total = sum(row[f"{name}_s"] for name in STAGES)
            line = f"{storage:<8}{n:>7}{row['stored_pairs']:>14}"
            line += "".join(f"{row[name + '_s']:>16.2f}{row[name + '_traced_mib']:>11.1f}" for name in STAGES)
            print(line + f"{total:>11.2f}{row['peak_rss_mib']:>14.0f}{row['triggered_queries']:>13}", flush=True)
    paths = rows["paths"]
    if len(paths) >= 2:
        sizes = [row["n"] for row in paths]
        exponents = {name: growth_exponent(sizes, [row[f"{name}_s"] for row in paths]) for name in STAGES}
        totals = [sum(row[f"{name}_s"] for name in STAGES) for row in paths]
        exponents["total"] = growth_exponent(sizes, totals)
        print(f"growth exponent of time vs N, paths, N = {sizes[0]}..{sizes[-1]}: "
              + ", ".join(f"{name} {value:.2f}" for name, value in exponents.items()))  # fmt: skip
        largest = paths[-1]
        print(f"at N = {largest['n']}: total {totals[-1]:.1f} s (target <= 600 s), peak RSS "
              f"{largest['peak_rss_mib'] / 1024:.2f} GiB (target <= 8 GiB)")  # fmt: skip


if __name__ == "__main__":
    main()
