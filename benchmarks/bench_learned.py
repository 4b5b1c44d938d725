"""Extraction speed of the learned families on the CPU, against ScanContext++ on the same scans, and the cost
of deterministic extraction.

Takes the keyframe scans of one simulated sequence (default
``results/library_sim/sequences/lib01``, the first ``--scans`` of them),
builds each learned family from config/config.yaml with seeded random weights
(speed does not depend on the values) and times, in the same run, per family
and for 1 and 2 threads:

* ``before``: the former extraction, one batch at a time with
  ``torch.set_num_threads(threads)`` (intra-op threads; its arrays depend on
  the thread count);
* ``after``: :meth:`LearnedDescriptor.extract` as the pipeline runs it (each
  batch on one torch thread, ``threads`` batches side by side), checked bit
  for bit between 1 and 2 threads.

ms/scan is wall time (preparing the inputs + the network) over the scans after
a warm-up batch; ScanContext++'s ``compute_all`` on the same scans is the
reference. ``--load`` runs that many CPU-bound processes beside the timings.

``--logg3d-voxels`` then times LoGG3D-Net's extraction (``after``, 1 and 2
threads) at each voxel size on the first ``--voxel-scans`` scans, with the
voxels per scan and the extraction time that size would cost the default
``all`` (ms/scan x the keyframes of the library and bridge sequences, on two
threads): the figures behind the family's voxel size (config/config.yaml;
the release's is 0.10 m).

    .venv/bin/python benchmarks/bench_learned.py [--sequence DIR] [--scans 48] [--families logg3d_net ...] [--load 1]
        [--logg3d-voxels 0.1 0.2 0.3 0.5 --voxel-scans 8 --keyframes 2879]
"""

from __future__ import annotations

import argparse
import multiprocessing
import time
from pathlib import Path

import numpy as np
import torch
import yaml

from qcsa.descriptors.learned.descriptor import LearnedDescriptor
from qcsa.descriptors.registry import build_descriptor
from qcsa.io.sequence import load_sequence

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = "scan_context_pp"


def intra_op_extract(descriptor: LearnedDescriptor, scans: list[np.ndarray], threads: int) -> np.ndarray:
    """The former extraction: batches in turn, each with ``threads`` torch intra-op threads."""
    previous = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        with torch.inference_mode():
            batches = [scans[i:i + descriptor.batch_size] for i in range(0, len(scans), descriptor.batch_size)]
            network = descriptor.network.eval()
            out = [network(descriptor.collate([descriptor.prepare(p) for p in b])).float().numpy() for b in batches]
    finally:
        torch.set_num_threads(previous)
    return np.concatenate(out)


def wall_ms(fn, scans: list[np.ndarray]) -> tuple[np.ndarray, float]:
    """The result of ``fn(scans)`` and its wall time, ms per scan."""
    start = time.perf_counter()
    result = fn(scans)
    return result, 1000.0 * (time.perf_counter() - start) / len(scans)


def spin(seconds: float) -> None:
    """Busy CPU work for ``seconds`` (the load beside the timings)."""
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        pass


def print_logg3d_voxels(entry: dict, scans: list[np.ndarray], voxels: list[float], keyframes: int) -> None:
    """LoGG3D-Net's voxels per scan and extraction ms/scan (1 and 2 threads) at each voxel size (m)."""
    print(f"\nLoGG3D-Net voxel size, {len(scans)} scans; 'all' = ms/scan on 2 threads x {keyframes} keyframes")
    print(f"{'voxel m':>8}{'voxels/scan':>13}{'ms/scan 1':>11}{'ms/scan 2':>11}{'all min':>9}")
    for voxel in voxels:
        descriptor = build_descriptor(entry["kind"], entry["params"] | {"voxel_m": voxel})
        descriptor.initialise(0)
        descriptor.extract(scans[: descriptor.batch_size], 1)  # warm-up
        voxel_counts = [len(descriptor.prepare(points).coords) for points in scans]
        ms = {t: wall_ms(lambda s, t=t, d=descriptor: d.extract(s, t)[0], scans)[1] for t in (1, 2)}
        print(f"{voxel:>8.2f}{np.mean(voxel_counts):>13.0f}{ms[1]:>11.1f}{ms[2]:>11.1f}"
              f"{ms[2] * keyframes / 60000.0:>9.1f}")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sequence", type=Path, default=ROOT / "results" / "library_sim" / "sequences" / "lib01")
    parser.add_argument("--scans", type=int, default=48, help="keyframe scans timed per family")
    parser.add_argument("--families", nargs="*", help="learned descriptor names of config/config.yaml (default: all)")
    parser.add_argument("--load", type=int, default=0, help="CPU-bound processes running beside the timings")
    parser.add_argument("--logg3d-voxels", type=float, nargs="*", default=[], help="LoGG3D-Net voxel sizes, m")
    parser.add_argument("--voxel-scans", type=int, default=8, help="scans timed per voxel size")
    parser.add_argument("--keyframes", type=int, default=2879, help="library + bridge keyframes of all")
    args = parser.parse_args()
    entries = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["descriptors"]
    sequence = load_sequence(args.sequence)
    scans = [sequence.scans.load(k) for k in range(min(args.scans, len(sequence)))]
    hogs = [multiprocessing.Process(target=spin, args=(86400.0,), daemon=True) for _ in range(args.load)]
    for hog in hogs:
        hog.start()
    try:
        reference = build_descriptor(entries[REFERENCE]["kind"], entries[REFERENCE]["params"])
        _, reference_ms = wall_ms(reference.compute_all, scans)
        print(f"{len(scans)} scans of {sequence.name}, {args.load} CPU-bound processes beside; "
              f"{REFERENCE}: {reference_ms:.1f} ms/scan (1 thread)")
        print(f"{'family':<22}{'batch':>6}{'before 1':>10}{'before 2':>10}{'after 1':>9}{'after 2':>9}"
              f"{'after 2 / before 2':>20}{f'x {REFERENCE}':>18}   bit-identical 1 vs 2 (before, after)")
        for name, entry in entries.items():
            descriptor = build_descriptor(entry["kind"], entry["params"])
            if not isinstance(descriptor, LearnedDescriptor) or (args.families and name not in args.families):
                continue
            descriptor.initialise(0)
            descriptor.extract(scans[: descriptor.batch_size], 1)  # warm-up
            before = {t: wall_ms(lambda s, t=t, d=descriptor: intra_op_extract(d, s, t), scans) for t in (1, 2)}
            after = {t: wall_ms(lambda s, t=t, d=descriptor: d.extract(s, t)[0], scans) for t in (1, 2)}
            same_before = np.array_equal(before[1][0], before[2][0])
            same_after = np.array_equal(after[1][0], after[2][0])
            print(f"{name:<22}{descriptor.batch_size:>6}{before[1][1]:>10.1f}{before[2][1]:>10.1f}"
                  f"{after[1][1]:>9.1f}{after[2][1]:>9.1f}{after[2][1] / before[2][1]:>20.2f}"
                  f"{after[descriptor.threads][1] / reference_ms:>18.1f}   {same_before}, {same_after}")
        if args.logg3d_voxels:
            print_logg3d_voxels(entries["logg3d_net"], scans[: args.voxel_scans], args.logg3d_voxels, args.keyframes)
    finally:
        for hog in hogs:
            hog.terminate()


if __name__ == "__main__":
    main()
