"""QCSA admission speed: the vectorised stage against a per-query Python implementation of Algorithm 1.

Builds a random within-sequence score matrix (N keyframes, the default config's
M, exclusion, horizons and directions) with planted loops, a clipped LLR map,
and times (a) the vectorised stage: ``qcsa.admission.qcsa.query_segments``,
the boundary test and the representatives (all queries at once) and (b) a straightforward loop over q, m, s, h that sums
the LLRs of each path, keeps the best segment and its representatives. Both
must agree; the ratio is printed.

    .venv/bin/python benchmarks/bench_admission.py [--n 500] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import yaml

from qcsa.admission.qcsa import query_segments
from qcsa.calibration import LlrMap
from qcsa.scores.storage import ScoreFile

ROOT = Path(__file__).resolve().parents[1]


def per_query_algorithm_1(scores, topm_idx, llr_map, directions, horizon, exclusion, boundary):
    """Algorithm 1 query by query in plain Python: best segment, abstain or its first/middle/last pairs."""
    n = len(scores)
    admitted = []
    for q in range(n):
        best, best_path = -np.inf, None
        for t in topm_idx[q]:
            if t < 0:
                continue
            for s in directions:
                total, path = 0.0, []
                for i in range(horizon[1]):
                    qi, ti = q + i, t + s * i
                    if qi >= n or ti < 0 or ti > qi - exclusion:
                        break
                    total += float(llr_map(np.array([scores[qi, ti]]))[0])
                    path.append((qi, ti))
                    if len(path) >= horizon[0] and total > best:
                        best, best_path = total, list(path)
        if best_path is not None and best >= boundary:
            h = len(best_path)
            admitted += [best_path[0], best_path[(h - 1) // 2], best_path[h - 1]]
    return admitted


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, default=500, help="keyframes (queries)")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    config = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    qcsa, retrieval = config["qcsa"], config["retrieval"]
    directions, horizon, exclusion = qcsa["directions"], tuple(qcsa["horizon"]), retrieval["exclusion_frames"]
    rng = np.random.default_rng(0)
    n = args.n
    scores = rng.uniform(0.3, 0.9, (n, n)).astype(np.float32)
    for start in rng.integers(exclusion, n - 20, 10):  # planted loops: forward runs below the diagonal
        for i in range(15):
            if start + 40 + i < n:
                scores[start + 40 + i, start + i] = rng.uniform(0.1, 0.3)
    q, t = np.indices((n, n))
    scores[t > q - exclusion] = np.nan
    score_file = ScoreFile.from_matrix("bench", "s", "s", exclusion, scores, np.zeros_like(scores), retrieval["top_m"])
    grid = np.linspace(0.0, 1.0, qcsa["kde_grid_points"])
    llr_map = LlrMap(grid, np.clip(8.0 * (0.45 - grid), *qcsa["llr_clip"]), grid, grid, 100, 100, valid=True)
    boundary = 10.0

    def vectorised():
        paths, best = query_segments(score_file, llr_map, directions=directions, horizon=horizon)
        reps = best.representatives(paths, ["first", "middle", "last"])
        keep = best.z[reps["anchor"]] >= boundary
        return reps["q"][keep], reps["t"][keep]

    timings = {}
    for name, run in (
        ("vectorised", vectorised),
        (
            "per-query Python",
            lambda: per_query_algorithm_1(
                scores, score_file.topm_idx, llr_map, directions, horizon, exclusion, boundary
            ),
        ),
    ):
        best = np.inf
        for _ in range(args.repeats):
            start = time.perf_counter()
            result = run()
            best = min(best, time.perf_counter() - start)
        timings[name] = (best, result)
    fast, slow = timings["vectorised"][1], timings["per-query Python"][1]
    assert sorted(zip(*fast)) == sorted(slow), "the two implementations disagree"
    for name, (seconds, _) in timings.items():
        print(f"{name:>18}: {1000 * seconds / n:8.4f} ms/query ({seconds:.3f} s for {n} queries)")
    ratio = timings["per-query Python"][0] / timings["vectorised"][0]
    print(f"vectorised is {ratio:.0f}x faster ({len(slow)} admitted representative pairs in both)")


if __name__ == "__main__":
    main()
