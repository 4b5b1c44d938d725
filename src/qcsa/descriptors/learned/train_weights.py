"""The shipped checkpoints ``<weights_dir>/<family>.pt``: a long training run per learned family and its JSON card.

One run (:func:`train_family_weights`) trains a family with the loop of
:mod:`qcsa.descriptors.learned.training` on the ``weights_training`` routes
(library worlds other than the evaluation world, or outdoor bridge worlds:
``config/weights_outdoor.yaml``), validates on the held-out routes every
``eval_every`` steps (recall@1 of top-1 retrieval, :func:`held_out_recall`),
stops after ``patience`` validations without a new best and keeps the best
weights. A resume checkpoint
(``results/<dataset>/weights_checkpoints/<family>-<config hash>.pt``, every
``checkpoint_every`` steps) lets an interrupted run continue bit-identically.

Files written:

* ``<family>.pt``: the network's state dict alone (name -> float32 / int64
  tensor, ``torch.save``), the form of a released checkpoint, so
  :func:`~qcsa.descriptors.learned.checkpoints.load_strict` loads it as one;
  modules the forward pass never reads are stored as zeros taking no space
  (:func:`~qcsa.descriptors.learned.checkpoints.shipped_state_dict`).
* ``<family>.json``, the card: ``family``, ``command``, ``config_hash`` (of
  :class:`~qcsa.descriptors.learned.training_config.TrainingSetup` without ``checkpoint_every``), ``setup`` (the entry
  trained, schedule, retrieval keys, data), ``data`` (keyframes per training
  and validation sequence), ``steps``, ``best_step``, ``stopped_early``,
  ``seconds``, ``seconds_per_step``, ``loss`` (per step), ``validation``
  ([step, recall@1] pairs, step 0 = the untrained network),
  ``best_recall_at_1``, ``file`` (``sha256``, ``bytes`` of the .pt).

Command line: ``python -m qcsa.descriptors.learned.train_weights <family> [snakemake options]`` runs the
Snakemake target of that family's checkpoint (simulating the routes first), ``snakemake -j2 train_weights``
trains every learned family.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from qcsa.descriptors.learned.checkpoints import file_sha256, save_torch, shipped_state_dict
from qcsa.descriptors.learned.descriptor import LearnedDescriptor
from qcsa.descriptors.learned.training import ResumePoints, Validation, train
from qcsa.descriptors.learned.training_config import TrainingSetup
from qcsa.descriptors.registry import build_descriptor
from qcsa.io.atomic import atomic_write
from qcsa.io.sequence import Sequence, load_sequence, planar_poses
from qcsa.scores.compute import cross_score_matrix, score_matrix
from qcsa.scores.retrieval import retrieval_quality, top_m

#: Metres between the frames of two training worlds in the pooled positions: their keyframes are never positives.
WORLD_SEPARATION_M = 1.0e6


def training_positions(sequence: Sequence, setup: TrainingSetup) -> np.ndarray:
    """(N, 2) reference positions of a training route's keyframes, metres, in the pooled place frame: each world's
    frame shifted along x by ``WORLD_SEPARATION_M`` times the world's index in ``setup.data["worlds"]``, so that
    two keyframes are positives only when they are close in the same world."""
    worlds = list(setup.data["worlds"])
    world = setup.data["sequences"][sequence.name]["world"]
    return planar_poses(sequence.keyframes, "ref")[:, :2] + [worlds.index(world) * WORLD_SEPARATION_M, 0.0]


def held_out_recall(
    descriptor: LearnedDescriptor, sequences: list[Sequence], setup: TrainingSetup, threads: int
) -> float:
    """Recall@1 of top-1 retrieval on the held-out routes, pooled over their revisit queries; NaN if none has one.

    A route of a library world is retrieved within itself, as the retrieval table does
    (:func:`qcsa.scores.retrieval.retrieval_quality`: ``exclusion_frames``, ``revisit_radius_m``). The drives of a
    bridge world are one-way, so there each drive after the first queries the world's earlier held-out drives
    (cross-sequence, as Table VI's anchors), a query counting when some of their keyframes lies within
    ``transfer.anchors.positive_max_m`` (the HeLiPR protocol's positive distance, ``data["bridge"]``).
    """
    bridge = setup.data.get("bridge", {})
    earlier_drives: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    hits, queries = 0, 0
    for sequence in sequences:
        descriptors, _ = descriptor.extract((sequence.scans.load(k) for k in range(len(sequence))), threads)
        positions = planar_poses(sequence.keyframes, "ref")[:, :2]
        world = setup.data["sequences"][sequence.name]["world"]
        if world in bridge.get("worlds", ()):
            earlier = earlier_drives.setdefault(world, [])
            if earlier:
                found, answerable = _cross_drive_hits(descriptor, descriptors, positions, earlier,
                                                      bridge["positive_max_m"])  # fmt: skip
                hits, queries = hits + found, queries + answerable
            earlier.append((descriptors, positions))
        else:
            scores, _ = score_matrix(descriptor, descriptors, setup.exclusion_frames)
            top1 = top_m(scores, 1)[0][:, 0]
            quality = retrieval_quality(
                positions, top1, setup.exclusion_frames, setup.revisit_radius_m, setup.wrong_far_m
            )
            if quality.revisit_queries:
                hits += round(quality.recall_at_1 * quality.revisit_queries)
                queries += quality.revisit_queries
    return hits / queries if queries else float("nan")


def _cross_drive_hits(
    descriptor: LearnedDescriptor,
    descriptors: np.ndarray,
    positions: np.ndarray,
    earlier: list[tuple[np.ndarray, np.ndarray]],
    radius_m: float,
) -> tuple[int, int]:
    """(hits, answerable queries) of a drive's keyframes retrieving, top-1, among the earlier drives' keyframes:
    answerable when one of them lies within ``radius_m`` (metres, planar), a hit when the top-1 does."""
    database = np.concatenate([d for d, _ in earlier])
    database_positions = np.concatenate([p for _, p in earlier])
    scores, _ = cross_score_matrix(descriptor, descriptors, database)
    offset = np.linalg.norm(database_positions[np.argmin(scores, axis=1)] - positions, axis=1)
    nearest = np.linalg.norm(positions[:, None, :] - database_positions[None, :, :], axis=2).min(axis=1)
    answerable = nearest <= radius_m
    return int((offset[answerable] <= radius_m).sum()), int(answerable.sum())


def train_family_weights(
    setup: TrainingSetup,
    sequence_dirs: dict[str, Path],
    *,
    weights_path: Path,
    card_path: Path,
    resume_path: Path,
    threads: int,
    command: str,
    progress: bool = True,
) -> dict[str, Any]:
    """Train ``setup.family`` (resuming from ``resume_path`` if it holds this setup's checkpoint), write the best
    weights to ``weights_path`` and the card to ``card_path``; return the card."""
    descriptor = build_descriptor(setup.entry["kind"], {**setup.entry["params"], "weights": None, "threads": threads})
    training = [load_sequence(sequence_dirs[name]) for name in setup.training_sequences]
    validation = [load_sequence(sequence_dirs[name]) for name in setup.validation_sequences]
    scans = [lambda s=s, k=k: s.scans.load(k) for s in training for k in range(len(s))]
    positions = np.concatenate([training_positions(s, setup) for s in training])
    routes = np.concatenate([np.full(len(s), i) for i, s in enumerate(training)])
    result = train(
        descriptor,
        scans,
        positions,
        routes=routes,
        positive_min_gap=setup.positive_min_gap_frames,
        threads=threads,
        progress=progress,
        validation=Validation(
            lambda: held_out_recall(descriptor, validation, setup, threads), setup.eval_every, setup.patience
        ),
        resume=ResumePoints(resume_path, setup.checkpoint_every, setup.config_hash()),
    )
    weights_path.parent.mkdir(parents=True, exist_ok=True)
    save_torch(shipped_state_dict(descriptor.network), weights_path)
    steps = len(result.losses)
    card = {
        "family": setup.family,
        "command": command,
        "config_hash": setup.config_hash(),
        "setup": setup.model_dump(),
        "data": {
            "training": {s.name: len(s) for s in training},
            "validation": {s.name: len(s) for s in validation},
        },
        "steps": steps,
        "best_step": result.best_step,
        "stopped_early": result.stopped_early,
        "seconds": result.seconds,
        "seconds_per_step": result.seconds / steps if steps else None,
        "loss": result.losses,
        "validation": [list(point) for point in result.validation],
        "best_recall_at_1": dict(result.validation)[result.best_step],
        "file": {"sha256": file_sha256(weights_path), "bytes": weights_path.stat().st_size},
    }
    with atomic_write(card_path) as handle:  # a full disk leaves no truncated card
        handle.write((json.dumps(card, indent=2) + "\n").encode())
    return card


def main(argv: list[str] | None = None) -> None:
    """Run Snakemake on one family's checkpoint target; options after the family go to Snakemake."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("family", help="a learned family of the config's descriptors, e.g. overlap_transformer")
    parser.add_argument("--configfile", action="append", default=[], help="config overlays, as for Snakemake")
    args, snakemake_options = parser.parse_known_args(argv)
    from snakemake.utils import update_config  # only the command line needs Snakemake

    root = Path(__file__).resolve().parents[4]
    config: dict[str, Any] = yaml.safe_load((root / "config" / "config.yaml").read_text())
    for overlay in args.configfile:
        update_config(config, yaml.safe_load(Path(overlay).read_text()))
    target = f"{config['weights_training']['weights_dir']}/{args.family}.pt"
    overlays = [option for path in args.configfile for option in ("--configfile", path)]
    command = ["snakemake", "--snakefile", str(root / "Snakefile"), *overlays, *snakemake_options, "--", target]
    print(" ".join(command), file=sys.stderr)
    os.execvp(sys.executable, [sys.executable, "-m", *command])


if __name__ == "__main__":
    main()
