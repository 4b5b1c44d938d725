"""Reference labels and retrieval quality on a long synthetic route: wall time and memory up to 20,000 keyframes.

The route drives laps of a 60 m x 20 m rectangle (every other lap reversed, 0.5 m keyframe steps at 1 m/s,
a few centimetres of lateral and heading jitter), so each lap revisits every earlier one in both headings, the
loop pairs, clusters and segments of a long warehouse or library shift. Per N, one subprocess (one thread)
runs, with the default config's labels, retrieval and aliasing values:

* labels: ``qcsa.labels.labels_from_keyframes`` (loop pairs, motion clusters, segments);
* retrieval: ``qcsa.scores.retrieval.retrieval_quality`` with a random top-1 per query (the dataset and retrieval
  tables' recall@1 and wrong-far rate).

It prints wall seconds, the peak of numpy allocations during the stage (tracemalloc) and the process's peak
resident set (ru_maxrss), the loop pairs and segments found, and the growth exponent of time vs N
(least-squares slope of log time on log N). It calls only the public functions, so the same file measures an
older commit (``PYTHONPATH=<clone>/src``) for a before/after comparison.

    OMP_NUM_THREADS=1 nice -n 10 .venv/bin/python benchmarks/bench_labels.py [--sizes 1000 2000 5000 10000 20000]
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

ROOT = Path(__file__).resolve().parents[1]
STAGES = ("labels", "retrieval")
LOOP_X_M, LOOP_Y_M, STEP_M, SPEED_M_S = 60.0, 20.0, 0.5, 1.0


def rectangle_laps(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(n, 3) positions (m), (n, 4) quaternions (w, x, y, z) and (n,) stamps (s) of the lap route."""
    from qcsa.poses import yaw_to_quaternion

    rng = np.random.default_rng(seed)
    perimeter = 2 * (LOOP_X_M + LOOP_Y_M)
    arc = np.arange(n) * STEP_M
    lap, along = np.divmod(arc, perimeter)
    along = np.where(lap % 2 == 1, perimeter - along, along)  # odd laps drive the other way round
    corners = np.array([0.0, LOOP_X_M, LOOP_X_M + LOOP_Y_M, 2 * LOOP_X_M + LOOP_Y_M, perimeter])
    side = np.clip(np.searchsorted(corners, along, side="right") - 1, 0, 3)
    offset = along - corners[side]
    x = np.choose(side, [offset, np.full(n, LOOP_X_M), LOOP_X_M - offset, np.zeros(n)])
    y = np.choose(side, [np.zeros(n), offset, np.full(n, LOOP_Y_M), LOOP_Y_M - offset])
    yaw = np.array([0.0, np.pi / 2, np.pi, -np.pi / 2])[side] + np.where(lap % 2 == 1, np.pi, 0.0)
    position = np.column_stack([x, y, np.zeros(n)]) + rng.normal(0, 0.05, (n, 3)) * [1, 1, 0]
    return position, yaw_to_quaternion(yaw + rng.normal(0, 0.02, n)), arc / SPEED_M_S


def measure(n: int) -> dict:
    """Run both stages on the n-keyframe route (in this process); seconds and memory per stage."""
    from qcsa.config import AliasingConfig, LabelsConfig, RetrievalConfig
    from qcsa.io.sequence import keyframe_table
    from qcsa.labels import labels_from_keyframes
    from qcsa.scores.retrieval import retrieval_quality

    config = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    labels_config = LabelsConfig.model_validate(config["labels"])
    aliasing = AliasingConfig.model_validate(config["aliasing"])
    exclusion = RetrievalConfig.model_validate(config["retrieval"]).exclusion_frames
    position, quaternion, stamp = rectangle_laps(n)
    pose = np.column_stack([position, quaternion])
    table = keyframe_table(np.arange(n), stamp, pose, pose)
    top1 = np.random.default_rng(1).integers(0, n, n)
    record: dict = {"n": n}
    for stage in STAGES:
        tracemalloc.start()
        start = time.perf_counter()
        if stage == "labels":
            labels = labels_from_keyframes(table, labels_config)
            record["loop_pairs"], record["segments"] = len(labels.loop_pairs), labels.n_segments
        else:
            quality = retrieval_quality(position[:, :2], top1, exclusion, aliasing.revisit_radius_m,
                                        aliasing.wrong_far_m)  # fmt: skip
            record["revisit_queries"] = quality.revisit_queries
        record[f"{stage}_s"] = time.perf_counter() - start
        record[f"{stage}_peak_mb"] = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
    record["max_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return record


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 2000, 5000, 10000, 20000])
    parser.add_argument("--one", type=int, help=argparse.SUPPRESS)  # internal: measure one size, print JSON
    args = parser.parse_args()
    if args.one:
        print(json.dumps(measure(args.one)))
        return
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    records = []
    print(f"{'N':>6} {'loop pairs':>10} {'segments':>8} " + " ".join(f"{s + ' s':>12} {s + ' MB':>12}" for s in STAGES)
          + f" {'max RSS MB':>10}")  # fmt: skip
    for n in args.sizes:
        out = subprocess.run([sys.executable, __file__, "--one", str(n)], env=env, capture_output=True, text=True)
        if out.returncode != 0:
            print(f"{n:>6} failed: {out.stderr.strip().splitlines()[-1] if out.stderr.strip() else out.returncode}")
            continue
        r = json.loads(out.stdout)
        records.append(r)
        stages = " ".join(f"{r[f'{s}_s']:>12.3f} {r[f'{s}_peak_mb']:>12.1f}" for s in STAGES)
        print(f"{n:>6} {r['loop_pairs']:>10} {r['segments']:>8} {stages} {r['max_rss_mb']:>10.0f}", flush=True)
    if len(records) >= 2:
        sizes = np.log([r["n"] for r in records])
        for stage in STAGES:
            slope = np.polyfit(sizes, np.log([max(r[f"{stage}_s"], 1e-6) for r in records]), 1)[0]
            print(f"growth exponent of {stage} time vs N: {slope:.2f}")


if __name__ == "__main__":
    main()
