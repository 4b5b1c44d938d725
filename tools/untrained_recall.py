"""Recall@1 of the learned families with an untrained (seeded) network on a finished run's sequences.

The retrieval table reports each learned family with the weights the run used (the shipped checkpoints by default);
this tool scores the same keyframes with the same family parameters but a freshly initialised network (seed 0, the
untrained baseline of weights/README.md), pooled over the evaluation sequences exactly as the retrieval table's
"All" row (queries with a true revisit beyond the exclusion, top-1 within the revisit radius). A checkpoint that
does not beat this baseline has learned nothing the world rewards.

    .venv/bin/python tools/untrained_recall.py results/library_sim [--families logg3d_net ...] [--threads 2]
        [--configfile <the run's overlay>]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from qcsa.descriptors.learned.descriptor import LearnedDescriptor
from qcsa.descriptors.registry import build_descriptor
from qcsa.io.sequence import load_sequence, planar_poses
from qcsa.pipeline.worlds import merged_config
from qcsa.scores.compute import score_matrix
from qcsa.scores.retrieval import retrieval_quality, top_m

ROOT = Path(__file__).resolve().parents[1]
LEARNED = ("overlap_transformer", "logg3d_net", "minkloc3d_v2")


def untrained_recall(results: Path, config: dict, family: str, threads: int) -> tuple[int, float, float]:
    """(revisit queries, recall@1, wrong-far rate) of ``family`` untrained, pooled over the run's sequences."""
    entry = config["descriptors"][family]
    params = {"weights": None, **entry["params"]}  # an overlay's weights: null arrives removed
    descriptor = build_descriptor(entry["kind"], params)
    assert isinstance(descriptor, LearnedDescriptor), family
    counts, recalls, wrong = [], [], []
    for seq in config["sequences"]:
        descriptor.initialise(0)
        sequence = load_sequence(results / "sequences" / seq)
        stack, _ = descriptor.extract((sequence.scans.load(k) for k in range(len(sequence))), threads)
        scores, _ = score_matrix(descriptor, stack, config["retrieval"]["exclusion_frames"])
        top1 = top_m(scores, 1)[0][:, 0]  # as the score files' topm_idx[:, 0]
        quality = retrieval_quality(
            planar_poses(sequence.keyframes, "ref")[:, :2], top1, config["retrieval"]["exclusion_frames"],
            config["aliasing"]["revisit_radius_m"], config["aliasing"]["wrong_far_m"],
        )  # fmt: skip
        counts.append(quality.revisit_queries)
        recalls.append(quality.recall_at_1)
        wrong.append(quality.wrong_far_top1)
    weight = np.asarray(counts, dtype=np.float64)
    return int(weight.sum()), float(np.average(recalls, weights=weight)), float(np.average(wrong, weights=weight))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path, help="results/<dataset> of a finished run of config/config.yaml")
    parser.add_argument("--families", nargs="+", default=list(LEARNED))
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--configfile", type=Path, action="append", default=[], help="overlay(s) the run used")
    args = parser.parse_args()
    config = merged_config(ROOT, args.configfile)
    print("family revisit_queries recall_at_1 wrong_far_top1 (untrained, seed 0)")
    for family in args.families:
        queries, recall, wrong = untrained_recall(args.results, config, family, args.threads)
        print(f"{family} {queries} {recall:.3f} {wrong:.3f}")


if __name__ == "__main__":
    main()
