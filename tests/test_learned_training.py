"""Training: batches from reference poses, the losses, a trained model beating the untrained one, the rule."""

import os
import re
import subprocess
import sys

import numpy as np
import pytest
import torch

from qcsa.config import KeyframeConfig
from qcsa.descriptors.learned.training import (
    Places,
    place_batch,
    train,
    triplet_batch,
    triplet_loss,
    truncated_smooth_ap_loss,
)
from qcsa.descriptors.learned.training_config import QuadrupletTraining, SmoothApTraining
from qcsa.descriptors.registry import build_descriptor
from qcsa.io.sequence import load_sequence, planar_poses
from qcsa.scores.compute import score_matrix
from qcsa.scores.retrieval import retrieval_quality, top_m
from qcsa.sim.generate import simulate_sequence
from tests.conftest import ROOT
from tests.synthetic_scans import default_params, pillars
from tests.test_sim_world import tiny_simulation

pytestmark = pytest.mark.usefixtures("one_torch_thread")  # the passes of the direct-training tests

COMMON = dict(steps=1, seed=0, learning_rate=1e-3, weight_decay=0.0, positive_m=1.0, negative_m=3.0)
QUAD = QuadrupletTraining(**COMMON, positives=2, negatives=3, margin=0.5, second_margin=0.3)
SMOOTH_AP = SmoothApTraining(**COMMON, places=3, scans_per_place=2, positives_per_query=4, tau=0.01)
LINE = Places(np.column_stack([np.arange(0.0, 30.0, 0.5), np.zeros(60)]))  # keyframes every 0.5 m on a line


def test_triplet_batches_respect_the_radii():
    rng = np.random.default_rng(0)
    for _ in range(20):
        batch = triplet_batch(LINE, QUAD, rng)
        assert len(batch) == 1 + 2 + 3 + 1
        distance = LINE.distance[batch[0]]
        assert (distance[batch[1:3]] <= 1.0).all() and (batch[1:3] != batch[0]).all()
        assert (distance[batch[3:]] > 3.0).all()
        assert (LINE.distance[batch[-1], batch[3:6]] > 3.0).all()  # the other negative: far from the negatives


def test_place_batches_are_far_apart_places_of_mutual_positives():
    batch = place_batch(LINE, SMOOTH_AP, np.random.default_rng(1)).reshape(3, 2)
    anchors = batch[:, 0]
    assert (LINE.distance[np.ix_(anchors, anchors)][~np.eye(3, dtype=bool)] > 3.0).all()
    assert (LINE.distance[batch[:, 0], batch[:, 1]] <= 1.0).all()


def test_a_route_s_near_frames_are_no_positives_with_a_gap():
    """Two drives along one line, 0.3 m apart laterally, keyframes every 0.5 m: with a 4-frame gap, a keyframe's
    positives within 1 m are the other drive's three nearest keyframes only (its own neighbours are 1-2 frames
    away); with no gap, its own neighbours too."""
    x = np.arange(0.0, 10.0, 0.5)
    positions = np.concatenate([np.column_stack([x, np.zeros(20)]), np.column_stack([x, np.full(20, 0.3)])])
    routes = np.repeat([0, 1], 20)
    gapped = Places(positions, routes, min_gap=4).positive(1.0)
    assert np.flatnonzero(gapped[10]).tolist() == [29, 30, 31]  # drive 1's keyframes at x = 4.5, 5.0, 5.5
    assert np.flatnonzero(Places(positions).positive(1.0)[10]).tolist() == [8, 9, 11, 12, 29, 30, 31]
    # A route revisiting its own place counts once the frames are far enough apart.
    loop = Places(np.zeros((6, 2)), np.zeros(6, dtype=int), min_gap=3).positive(1.0)
    assert np.flatnonzero(loop[0]).tolist() == [3, 4, 5]
    with pytest.raises(ValueError, match="contiguous"):
        Places(positions, np.tile([0, 1], 20), min_gap=4)


def test_triplet_and_quadruplet_loss_by_hand():
    # query 0; positives at squared distance 0.04 and 0.25 (hardest); negatives 1, 4, 0.09; other negative.
    e = torch.tensor([[0.0, 0.0], [0.2, 0.0], [0.0, 0.5], [1.0, 0.0], [0.0, 2.0], [0.3, 0.0], [1.0, 1.0]])
    cfg = QuadrupletTraining(**COMMON, positives=2, negatives=3, margin=0.5, second_margin=0.3)
    first = max(0, 0.5 + 0.25 - 1) + max(0, 0.5 + 0.25 - 4) + (0.5 + 0.25 - 0.09)
    # negatives to the other negative (1, 1): squared distances 1, 2, 1.49
    second = max(0, 0.3 + 0.25 - 1) + max(0, 0.3 + 0.25 - 2) + max(0, 0.3 + 0.25 - 1.49)
    assert triplet_loss(e, cfg).item() == pytest.approx(first + second)


def test_truncated_smooth_ap_by_hand():
    positive = torch.tensor([[0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1], [0, 0, 1, 0]], dtype=torch.bool)
    negative = ~positive & ~torch.eye(4, dtype=torch.bool)
    good = torch.tensor([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 1.0]])
    # Each anchor's positive ties one negative (step 0.5) and trails the other (step 1): AP = 1 / 2.5.
    bad = torch.tensor([[1.0, 0.0], [0.0, 1.0], [0.0, 1.0], [1.0, 0.0]])
    assert truncated_smooth_ap_loss(good, positive, negative, SMOOTH_AP).item() == pytest.approx(0.0, abs=1e-6)
    assert truncated_smooth_ap_loss(bad, positive, negative, SMOOTH_AP).item() == pytest.approx(1 - 1 / 2.5, abs=1e-6)


@pytest.fixture(scope="module")
def tiny_sequences(tmp_path_factory):
    """A training route in another world and a held-out route of the evaluation world (32x256 LiDAR)."""
    folder = tmp_path_factory.mktemp("learned")
    sim = tiny_simulation(routes={"train": {"seed": 31, "length_m": 80.0}, "held": {"seed": 32, "length_m": 80.0}})
    keyframes = KeyframeConfig(min_translation_m=0.5, min_rotation_deg=20.0)
    simulate_sequence(sim, keyframes, "train", sim.world.seed + 1000, folder / "train", progress=False)
    simulate_sequence(sim, keyframes, "held", sim.world.seed, folder / "held", progress=False)
    return load_sequence(folder / "train"), load_sequence(folder / "held")


def recall_at_1(descriptor, sequence):
    descriptors, _ = descriptor.extract((sequence.scans.load(k) for k in range(len(sequence))), threads=2)
    scores, _ = score_matrix(descriptor, descriptors, 25)
    top1 = top_m(scores, 1)[0][:, 0]
    quality = retrieval_quality(planar_poses(sequence.keyframes, "ref")[:, :2], top1, 25, 1.0, 5.0)
    assert quality.revisit_queries > 30
    return quality.recall_at_1


def test_a_trained_overlap_transformer_beats_the_untrained_one_on_a_held_out_sequence(tiny_sequences):
    training, held_out = tiny_sequences
    # The tiny LiDAR's 32 beams on 32 rows, 32 columns; the default training apart from the budget.
    params = default_params("overlap_transformer") | {"height": 32, "width": 32, "batch_size": 64}
    params["training"] |= {"steps": 40, "positives": 4, "negatives": 4}
    descriptor = build_descriptor("overlap_transformer", params)
    descriptor.initialise(params["training"]["seed"])
    untrained = recall_at_1(descriptor, held_out)
    scans = [lambda k=k: training.scans.load(k) for k in range(len(training))]
    result = train(descriptor, scans, planar_poses(training.keyframes, "ref")[:, :2], threads=2, progress=False)
    assert len(result.losses) == 40
    assert descriptor.origin.text == "untrained (seed 0)"  # train() starts from the same seeded weights
    trained = recall_at_1(descriptor, held_out)
    assert trained > untrained, (untrained, trained)


def dry_run(workdir, *config):
    command = [
        sys.executable, "-m", "snakemake", "-n", "-j1",
        "--snakefile", str(ROOT / "Snakefile"),
        "--directory", str(workdir),
        "--configfile", str(ROOT / "config" / "test.yaml"),
        # config/test.yaml runs two families end to end; this target needs OverlapTransformer.
        "--config", "run_descriptors=[scan_context_pp, overlap_transformer]", *config,
        "--", "results/library_test/descriptors/overlap_transformer/t01.npy",
    ]  # fmt: skip
    return subprocess.run(command, capture_output=True, text=True, timeout=300, env=dict(os.environ))


@pytest.mark.workflow
def test_the_training_rule_is_scheduled_only_without_weights(tmp_path):
    trained = dry_run(tmp_path)
    assert trained.returncode == 0, trained.stderr[-2000:]
    assert re.search(r"^train_descriptor\s+1$", trained.stdout, re.MULTILINE), trained.stdout[-2000:]
    assert "models/overlap_transformer.pt" in trained.stdout
    released = tmp_path / "pretrained_overlap_transformer.pth.tar"
    torch.save({"state_dict": {}}, released)  # the start checks only that it is a torch checkpoint
    given = dry_run(tmp_path, f"descriptors={{overlap_transformer: {{params: {{weights: {released}}}}}}}")
    assert given.returncode == 0, given.stderr[-2000:]
    assert re.search(r"^extract_descriptors\s+1$", given.stdout, re.MULTILINE), given.stdout[-2000:]
    assert "train_descriptor" not in given.stdout


#: Per family: cheap constructor arguments and the (B, B) place masks of an 8-scan batch (4 places x 2 scans).
FIXED_BATCH_PLACES = np.repeat(np.arange(4), 2)


def fixed_batch_loss(descriptor, inputs):
    """The family's training loss on one fixed batch: scans 2p and 2p + 1 are place p, the rest negatives."""
    torch.manual_seed(0)  # the same dropout masks for every evaluation
    embeddings = descriptor.embed(inputs)
    cfg = descriptor.training
    if isinstance(cfg, SmoothApTraining):
        same = torch.from_numpy(FIXED_BATCH_PLACES[:, None] == FIXED_BATCH_PLACES[None, :])
        return truncated_smooth_ap_loss(embeddings, same & ~torch.eye(8, dtype=torch.bool), ~same, cfg)
    return triplet_loss(embeddings, cfg)  # [query, positive, negatives..., other]: scan 0's place first


@pytest.mark.parametrize("family", ["overlap_transformer", "logg3d_net", "minkloc3d_v2"])
def test_a_few_training_steps_lower_the_training_loss_on_a_fixed_batch(family):
    """Three Adam steps at the default learning rate on one batch lower its loss: the gradient reaches the weights
    (a saturated loss, e.g. smooth AP on raw dot products at tau 0.01, stays where it is)."""
    params = default_params(family) | {"threads": 1}
    params |= {"overlap_transformer": {"height": 32, "width": 32}, "logg3d_net": {"voxel_m": 2.0},
               "minkloc3d_v2": {"n_points": 256}}[family]  # fmt: skip
    training = params["training"] | {"steps": 1}
    if family == "minkloc3d_v2":
        training |= {"places": 4, "scans_per_place": 2}
    else:
        training |= {"positives": 1, "negatives": 6 - (family == "logg3d_net")}
    descriptor = build_descriptor(family, params | {"training": training})
    scans = [pillars(100 + place, n=12, points_per_pillar=80) for place in FIXED_BATCH_PLACES]
    inputs = [descriptor.prepare(scan) for scan in scans]
    network = descriptor.initialise(0)
    network.train()
    optimiser = torch.optim.Adam(network.parameters(), lr=descriptor.training.learning_rate)
    with torch.no_grad():
        before = fixed_batch_loss(descriptor, inputs).item()
    for _ in range(3):
        optimiser.zero_grad()
        fixed_batch_loss(descriptor, inputs).backward()
        optimiser.step()
    with torch.no_grad():
        after = fixed_batch_loss(descriptor, inputs).item()
    assert after < before - 1e-3, (before, after)
