"""Dataset statistics of candidate simulated routes, without ray casting: how the default routes were chosen.

For each seed of a route length it prints the keyframes, query groups (keyframes beyond
``retrieval.exclusion_frames``), reference loop pairs, reference-positive cluster pairs (per query group), the
odometry-only ATE (XY RMSE, m) and the lateral offsets' standard deviation (m) of that route in the configured
world, from poses and labels alone (no scans, no descriptor, no admission result; qcsa.sim.statistics).
``config/config.yaml`` states the rule its routes were picked by.

    python tools/route_statistics.py --length 70 --seeds 101-130
    python tools/route_statistics.py --configfile config/world_ideal_repeats.yaml --length 250 --seeds 169
"""

from __future__ import annotations

import argparse
from pathlib import Path

from qcsa.pipeline.worlds import merged_config
from qcsa.sim.statistics import route_statistics

ROOT = Path(__file__).resolve().parents[1]


def seed_range(text: str) -> list[int]:
    """'101-130' or '101,104' -> seeds."""
    seeds = []
    for part in text.split(","):
        low, _, high = part.partition("-")
        seeds.extend(range(int(low), int(high or low) + 1))
    return seeds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--configfile", type=Path, action="append", default=[], help="overlay(s) on config.yaml")
    parser.add_argument("--length", type=float, required=True, help="route length, metres")
    parser.add_argument("--seeds", type=seed_range, required=True, help="e.g. 101-130")
    args = parser.parse_args()
    config = merged_config(ROOT, args.configfile)
    print("seed keyframes query_groups loop_pairs positive_pairs positive_per_query odometry_ate_m lateral_sigma_m")
    for seed in args.seeds:
        stats = route_statistics(config, seed, args.length)
        print(seed, " ".join(f"{value:.3f}" if isinstance(value, float) else str(value) for value in stats.values()))


if __name__ == "__main__":
    main()
