"""Extraction speed of the learned families on the CPU, against ScanContext++ on the same scans.

Takes the keyframe scans of one simulated sequence (default
``results/library_sim/sequences/lib01``, the first ``--scans`` of them),
builds each learned family from config/config.yaml with seeded random weights
(speed does not depend on the values), and times the batched extraction
(preparing the inputs + the network, the same path as the pipeline's extract
rule) with the family's configured ``threads`` and ``batch_size``. The
reference is ScanContext++'s ``compute_all`` on the same scans in the same run.

    .venv/bin/python benchmarks/bench_learned.py [--sequence DIR] [--scans 48] [--families logg3d_net ...]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import yaml

from qcsa.descriptors.learned.descriptor import LearnedDescriptor
from qcsa.descriptors.registry import build_descriptor
from qcsa.io.sequence import load_sequence

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = "scan_context_pp"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sequence", type=Path, default=ROOT / "results" / "library_sim" / "sequences" / "lib01")
    parser.add_argument("--scans", type=int, default=48, help="keyframe scans timed per family")
    parser.add_argument("--families", nargs="*", help="learned descriptor names of config/config.yaml (default: all)")
    args = parser.parse_args()
    entries = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["descriptors"]
    sequence = load_sequence(args.sequence)
    scans = [sequence.scans.load(k) for k in range(min(args.scans, len(sequence)))]
    reference = build_descriptor(entries[REFERENCE]["kind"], entries[REFERENCE]["params"])
    _, reference_s = reference.compute_all(scans)
    reference_ms = 1000.0 * reference_s / len(scans)
    print(f"{len(scans)} scans of {sequence.name}; {REFERENCE}: {reference_ms:.1f} ms/scan (1 thread)")
    print(f"{'family':<22}{'threads':>8}{'batch':>7}{'ms/scan':>10}{f'x {REFERENCE}':>20}")
    for name, entry in entries.items():
        descriptor = build_descriptor(entry["kind"], entry["params"])
        if not isinstance(descriptor, LearnedDescriptor) or (args.families and name not in args.families):
            continue
        descriptor.initialise(0)
        descriptor.extract(scans[: descriptor.batch_size], descriptor.threads)  # warm-up
        start = time.perf_counter()
        _, seconds = descriptor.extract(scans, descriptor.threads)
        wall = time.perf_counter() - start
        ms = 1000.0 * seconds / len(scans)
        print(
            f"{name:<22}{descriptor.threads:>8}{descriptor.batch_size:>7}{ms:>10.1f}{ms / reference_ms:>20.1f}"
            f"   (wall {1000.0 * wall / len(scans):.1f} ms/scan)"
        )


if __name__ == "__main__":
    main()
