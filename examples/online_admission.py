"""Run the streaming QCSA admitter over a standard-format sequence and write its loop factors.

Feeds ``qcsa.online.Admitter`` keyframe by keyframe (scan, odometry pose) as a SLAM front end would, then
writes the factors in the pipeline's factor format (``qcsa.admission.factors.FactorSet``), reference
columns from the sequence's keyframes and labels. Example on the pipeline's simulated library::

    .venv/bin/python examples/online_admission.py results/library_sim/sequences/lib01 \\
        --calibration results/library_sim/calibration/scan_context_pp/h5-11/fold-lib01.npz \\
        --labels results/library_sim/labels/lib01.npz --descriptor scan_context_pp --output online-lib01.parquet

``--descriptors`` feeds stored descriptors (``descriptors/<descriptor>/<seq>.npy``) instead of extracting
them from the scans; the scans still go to the G-ICP gate.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import yaml

from qcsa.admission.factors import FactorSet, factor_rows
from qcsa.io.sequence import load_sequence, planar_poses
from qcsa.labels import ReferenceLabels
from qcsa.online import Admitter, factor_proposal_rows
from qcsa.poses import quaternion_to_matrix

ROOT = Path(__file__).resolve().parents[1]


def merged_config(files: list[Path]) -> dict:
    """The configuration of ``config/config.yaml`` with each file of ``files`` laid over it (mappings merge)."""

    def merge(base: dict, overlay: dict) -> dict:
        return {**base, **{k: merge(base[k], v) if isinstance(v, dict) and isinstance(base.get(k), dict) else v
                           for k, v in overlay.items()}}  # fmt: skip

    config = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    for file in files:
        config = merge(config, yaml.safe_load(file.read_text()))
    return config


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sequence", type=Path, help="sequence folder (keyframes.parquet, scans/)")
    parser.add_argument("--calibration", type=Path, required=True, help="calibration fold .npz")
    parser.add_argument("--labels", type=Path, required=True, help="the sequence's labels .npz (reference columns)")
    parser.add_argument("--descriptor", required=True, help="a key of descriptors: in the configuration")
    parser.add_argument("--config", type=Path, action="append", default=[], help="overlay on config/config.yaml")
    parser.add_argument("--descriptors", type=Path, help="stored descriptors (N, ...) .npy instead of extracting")
    parser.add_argument("--output", type=Path, required=True, help="factor table .parquet")
    args = parser.parse_args()

    sequence = load_sequence(args.sequence)
    admitter = Admitter.from_config(args.calibration, merged_config(args.config), args.descriptor)
    stored = np.load(args.descriptors, mmap_mode="r") if args.descriptors else None
    keyframes = sequence.keyframes
    poses = np.repeat(np.eye(4)[None], len(keyframes), axis=0)
    poses[:, :3, :3] = quaternion_to_matrix(keyframes[[f"odo_q{a}" for a in "wxyz"]].to_numpy())
    poses[:, :3, 3] = keyframes[["odo_x", "odo_y", "odo_z"]].to_numpy()
    factors, start = [], time.perf_counter()
    for k in range(len(keyframes)):
        descriptor = None if stored is None else np.asarray(stored[k])
        factors += admitter.add(k, odometry_pose=poses[k], scan=sequence.scans.load(k), descriptor=descriptor)
    factors += admitter.finish()
    seconds = time.perf_counter() - start

    labels = ReferenceLabels.load(args.labels)
    rows = factor_rows(factor_proposal_rows(factors, sequence.name), planar_poses(keyframes, "ref"), labels)
    counters = {"seq": sequence.name, "n_query_groups": admitter.n_query_groups,
                "n_gate_evaluations": admitter.n_gate_evaluations}  # fmt: skip
    FactorSet.concat([(rows, counters)]).save(args.output)
    print(f"{sequence.name}: {len(keyframes)} keyframes in {seconds:.1f} s, {admitter.n_gate_evaluations} gate "
          f"evaluations, {len(rows)} factors ({int(rows['reference_positive'].sum())} reference-positive) "
          f"-> {args.output}")


if __name__ == "__main__":
    main()
