"""Training a learned descriptor on the synthetic training sequences with its family's own loss.

Places come from the reference poses: two keyframes of the training sequences
(pooled; they share one world) are positives when their reference positions
lie within ``positive_m`` of each other, negatives beyond ``negative_m``
(between the two: neither). Every step draws one batch with a
``numpy.random.Generator`` seeded by ``seed`` (torch is seeded too, for the
initial weights), and the passes run on one torch thread, so a budget of
``steps`` reproduces the same network bit for bit. Losses, on the network's 256-D
outputs:

* ``triplet`` (OverlapTransformer, after PointNetVLAD): one query, ``positives``
  positives, ``negatives`` negatives; sum over negatives of
  max(0, margin + max_pos d^2 - d^2(q, neg)), d^2 the squared L2 distance.
* ``quadruplet`` (LoGG3D-Net's scene loss, non-lazy): the triplet terms plus
  max(0, second_margin + max_pos d^2 - d^2(neg, other)) over the negatives,
  ``other`` a negative of the query and of every negative. (LoGG3D-Net's
  point-level contrastive loss needs point correspondences and is not used.)
* ``truncated_smooth_ap`` (MinkLoc3Dv2): a batch of ``places`` places x
  ``scans_per_place`` keyframes; 1 - mean over anchors and their
  ``positives_per_query`` most similar positives of the smoothed AP, with the
  cosine similarity (the release's ``similarity='cosine'``, on L2-normalised
  embeddings) and a sigmoid of temperature ``tau`` as the step. On the raw dot
  product the untrained network's similarities spread over tens of units
  (norms ~15), every sigmoid saturates at tau = 0.01 and the gradient vanishes.

Optimiser: Adam (``learning_rate``, ``weight_decay``), constant rate.

A long run (the shipped checkpoints, :mod:`qcsa.descriptors.learned.train_weights`)
adds to the same loop a held-out validation with early stopping
(:class:`Validation`) and resume checkpoints (:class:`ResumePoints`): model,
optimiser, the numpy and torch random states, step and curves, so a run
interrupted and resumed from its last checkpoint ends with the same weights as
one that never stopped.
"""

from __future__ import annotations

import copy
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from qcsa.descriptors.learned.threads import one_torch_thread, worker_pool
from qcsa.descriptors.learned.training_config import QuadrupletTraining, SmoothApTraining, TripletTraining
from qcsa.errors import QcsaError
from qcsa.progress import progress_bar

if TYPE_CHECKING:  # the descriptor module imports this one
    from qcsa.descriptors.learned.descriptor import LearnedDescriptor


class TrainingDataError(QcsaError, ValueError):
    """The training sequences cannot supply the batches the configuration asks for."""


@dataclass(frozen=True)
class Places:
    """Reference positions (N, 2) of the pooled training keyframes, metres, and the pairwise distances.

    With ``routes`` ((N,) route index of each keyframe; a route's keyframes contiguous and in time order) and
    ``min_gap`` > 0, two keyframes of one route are positives only when at least ``min_gap`` keyframes apart
    (revisits, as the evaluation counts them), so that a drive's next scan, which sees the same passing
    traffic, is no positive; keyframes of different routes are positives by distance alone.
    """

    positions: np.ndarray
    routes: np.ndarray | None = None
    min_gap: int = 0

    def __post_init__(self):
        difference = self.positions[:, None, :] - self.positions[None, :, :]
        object.__setattr__(self, "distance", np.hypot(difference[..., 0], difference[..., 1]))
        if self.min_gap > 0:
            if self.routes is None or len(self.routes) != len(self.positions):
                raise ValueError("min_gap needs the route of every keyframe")
            names, first, inverse = np.unique(self.routes, return_index=True, return_inverse=True)
            if np.count_nonzero(np.diff(self.routes)) != len(names) - 1:
                raise ValueError("the keyframes of each route must be contiguous")
            frames = np.arange(len(self.routes)) - first[inverse]
            near_in_time = np.abs(frames[:, None] - frames[None, :]) < self.min_gap
            object.__setattr__(self, "too_close", (inverse[:, None] == inverse[None, :]) & near_in_time)

    def positive(self, radius_m: float) -> np.ndarray:
        """(N, N) bool: other keyframes within ``radius_m`` (and, with ``min_gap``, not a route's near frames)."""
        mask = self.distance <= radius_m
        np.fill_diagonal(mask, False)
        if self.min_gap > 0:
            mask &= ~self.too_close
        return mask

    def negative(self, radius_m: float) -> np.ndarray:
        """(N, N) bool: keyframes farther than ``radius_m``."""
        return self.distance > radius_m


def _choose(rng: np.random.Generator, candidates: np.ndarray, count: int) -> np.ndarray:
    """``count`` of ``candidates``, without replacement when there are enough."""
    return rng.choice(candidates, size=count, replace=len(candidates) < count)


def triplet_batch(places: Places, cfg: TripletTraining, rng: np.random.Generator) -> np.ndarray:
    """Keyframe indices [query, positives..., negatives...] (and, for quadruplets, the other negative)."""
    positive, negative = places.positive(cfg.positive_m), places.negative(cfg.negative_m)
    queries = np.flatnonzero(positive.any(axis=1) & negative.any(axis=1))
    if len(queries) == 0:
        raise TrainingDataError(
            f"no training keyframe has both a positive (<= {cfg.positive_m} m) and a negative (> {cfg.negative_m} m)"
        )
    q = rng.choice(queries)
    chosen = [np.array([q]), _choose(rng, np.flatnonzero(positive[q]), cfg.positives)]
    negatives = _choose(rng, np.flatnonzero(negative[q]), cfg.negatives)
    chosen.append(negatives)
    if isinstance(cfg, QuadrupletTraining):
        others = np.flatnonzero(negative[q] & negative[negatives].all(axis=0))
        if len(others) == 0:
            others = np.flatnonzero(negative[q])
        chosen.append(np.array([rng.choice(others)]))
    return np.concatenate(chosen)


def place_batch(places: Places, cfg: SmoothApTraining, rng: np.random.Generator) -> np.ndarray:
    """``places`` anchors farther than ``negative_m`` apart, each with ``scans_per_place - 1`` positives."""
    positive = places.positive(cfg.positive_m)
    candidates = list(rng.permutation(np.flatnonzero(positive.any(axis=1))))
    anchors: list[int] = []
    for c in candidates:
        if all(places.distance[c, a] > cfg.negative_m for a in anchors):
            anchors.append(c)
        if len(anchors) == cfg.places:
            break
    if len(anchors) < cfg.places:
        raise TrainingDataError(
            f"the training sequences have only {len(anchors)} places more than {cfg.negative_m} m apart "
            f"(places: {cfg.places})"
        )
    chosen = [
        np.concatenate([[a], _choose(rng, np.flatnonzero(positive[a]), cfg.scans_per_place - 1)]) for a in anchors
    ]
    return np.concatenate(chosen)


def _squared_distances(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    return ((x[:, None, :] - y[None, :, :]) ** 2).sum(-1)


def triplet_loss(embeddings: torch.Tensor, cfg: TripletTraining) -> torch.Tensor:
    """Triplet (and, for :class:`QuadrupletTraining`, quadruplet) loss of one ``triplet_batch``."""
    query, positives = embeddings[:1], embeddings[1 : 1 + cfg.positives]
    negatives = embeddings[1 + cfg.positives : 1 + cfg.positives + cfg.negatives]
    hardest_positive = _squared_distances(query, positives).max()
    loss = (cfg.margin + hardest_positive - _squared_distances(query, negatives)).clamp(min=0).sum()
    if isinstance(cfg, QuadrupletTraining):
        other = embeddings[-1:]
        second = (cfg.second_margin + hardest_positive - _squared_distances(negatives, other)).clamp(min=0).sum()
        loss = loss + second
    return loss


def truncated_smooth_ap_loss(
    embeddings: torch.Tensor, positive: torch.Tensor, negative: torch.Tensor, cfg: SmoothApTraining
) -> torch.Tensor:
    """1 - mean truncated smooth AP of a ``place_batch`` given (B, B) positive / negative masks."""
    unit = torch.nn.functional.normalize(embeddings, dim=1)
    similarity = unit @ unit.T
    ranked = similarity.detach().masked_fill(~positive, float("-inf"))
    k = min(cfg.positives_per_query, len(embeddings) - 1)
    closest = torch.topk(ranked, k=k, dim=1).indices  # (B, k)
    difference = similarity[:, None, :] - similarity.gather(1, closest)[:, :, None]  # (B, k, B)
    step = torch.sigmoid((difference / cfg.tau).clamp(-50, 50))
    not_self = torch.ones_like(step).scatter(2, closest[:, :, None], 0.0)
    rank_positive = (step * positive[:, None, :] * not_self).sum(2) + 1.0
    rank_all = rank_positive + (step * negative[:, None, :]).sum(2)
    valid = positive.gather(1, closest).float()
    per_query = valid.sum(1)
    keep = per_query > 0
    ap = ((rank_positive / rank_all) * valid).sum(1)[keep] / per_query[keep]
    return 1.0 - ap.mean()


@dataclass(frozen=True)
class Validation:
    """Held-out evaluation of a long run: early stopping on recall@1, evaluated every ``every`` steps.

    ``recall_at_1()`` scores the descriptor's current network (called in eval
    mode, at step 0 and every ``every`` steps); the run stops after
    ``patience`` evaluations in a row without a new best, and the network ends
    with the weights of the best evaluation.
    """

    recall_at_1: Callable[[], float]
    every: int
    patience: int


@dataclass(frozen=True)
class ResumePoints:
    """A resume checkpoint written to ``path`` every ``every`` steps (and at the end) for ``identity``.

    The file holds the model, the optimiser, both random states, the step, the
    curves and the best weights so far, so a run restarted from it continues
    bit-identically; a file of another ``identity`` (a config hash) is refused.
    """

    path: Path
    every: int
    identity: str


@dataclass(frozen=True)
class TrainingResult:
    """Loss per step, wall-clock seconds (summed over resumed runs), and the validation curve if any.

    ``validation`` holds (step, held-out recall@1) pairs; ``best_step`` is the
    step whose weights the network ends with (None without validation).
    """

    losses: list[float]
    seconds: float
    validation: list[tuple[int, float]]
    best_step: int | None
    stopped_early: bool


class ResumeError(QcsaError, ValueError):
    """A resume checkpoint that belongs to another training setup."""


def _save_resume_point(points: ResumePoints, state: dict[str, Any]) -> None:
    """Write the resume state atomically (a killed write leaves the previous checkpoint)."""
    points.path.parent.mkdir(parents=True, exist_ok=True)
    partial = points.path.with_name(points.path.name + ".partial")
    torch.save({"identity": points.identity, **state}, partial)
    os.replace(partial, points.path)


def _load_resume_point(points: ResumePoints) -> dict[str, Any] | None:
    if not points.path.is_file():
        return None
    state = torch.load(points.path, map_location="cpu", weights_only=True)
    if state["identity"] != points.identity:
        raise ResumeError(
            f"{points.path}: a resume checkpoint of training setup {state['identity']}, not {points.identity}; "
            "delete it to start again"
        )
    return state


def train(
    descriptor: "LearnedDescriptor",
    scans: Sequence[Callable[[], np.ndarray]],
    positions: np.ndarray,
    *,
    threads: int,
    progress: bool = True,
    validation: Validation | None = None,
    resume: ResumePoints | None = None,
    routes: np.ndarray | None = None,
    positive_min_gap: int = 0,
) -> TrainingResult:
    """Train ``descriptor``'s network in place for at most its ``training.steps``.

    ``scans[i]`` loads keyframe i (sensor-frame points, metres), ``positions``
    (N, 2) are the reference positions of the same keyframes in one world
    frame; ``routes`` and ``positive_min_gap`` keep a route's near frames from
    being positives (:class:`Places`). Inputs are prepared once per keyframe as the batches reach them,
    ``threads`` keyframes at a time; the forward and backward passes run on one
    torch thread, so the trained weights are bit-identical for every ``threads``
    (:mod:`qcsa.descriptors.learned.threads`). With ``validation`` the run
    evaluates, stops early and keeps the best weights (:class:`Validation`);
    with ``resume`` it continues from the checkpoint file if there is one and
    writes new ones (:class:`ResumePoints`).
    """
    cfg = descriptor.training
    if len(scans) != len(positions):
        raise ValueError(f"{len(scans)} scans for {len(positions)} positions")
    places = Places(np.asarray(positions, dtype=np.float64), routes, positive_min_gap)
    rng = np.random.default_rng(cfg.seed)
    with one_torch_thread(), worker_pool(threads) as pool:
        network = descriptor.initialise(cfg.seed)
        network.train()
        optimiser = torch.optim.Adam(
            [p for p in network.parameters() if p.requires_grad], lr=cfg.learning_rate, weight_decay=cfg.weight_decay
        )
        losses: list[float] = []
        curve: list[tuple[int, float]] = []
        best: tuple[int, float, dict[str, torch.Tensor]] | None = None  # step, recall, weights
        done, seconds_before, stop = 0, 0.0, False
        saved = _load_resume_point(resume) if resume is not None else None
        if saved is not None:
            network.load_state_dict(saved["model"])
            optimiser.load_state_dict(saved["optimiser"])
            rng.bit_generator.state = saved["numpy_rng"]
            torch.set_rng_state(saved["torch_rng"])
            done, seconds_before, stop = saved["step"], saved["seconds"], saved["stopped_early"]
            losses = list(saved["losses"])
            curve = [(int(step), float(recall)) for step, recall in saved["validation"]]
            if saved["best_step"] is not None:
                best = (saved["best_step"], dict(curve)[saved["best_step"]], saved["best_model"])
        start = time.perf_counter()

        def evaluate() -> bool:
            """Validate the network at step ``done``; whether the patience is used up."""
            nonlocal best
            network.eval()
            recall = float(validation.recall_at_1())
            network.train()
            curve.append((done, recall))
            if best is None or recall > best[1]:
                best = (done, recall, copy.deepcopy(network.state_dict()))
            return sum(step > best[0] for step, _ in curve) >= validation.patience

        def save() -> None:
            _save_resume_point(
                resume,
                dict(
                    step=done, model=network.state_dict(), optimiser=optimiser.state_dict(),
                    numpy_rng=rng.bit_generator.state, torch_rng=torch.get_rng_state(),
                    seconds=seconds_before + time.perf_counter() - start, losses=losses, validation=curve,
                    best_step=None if best is None else best[0], best_model=None if best is None else best[2],
                    stopped_early=stop,
                ),
            )  # fmt: skip

        if validation is not None and not curve:
            stop = evaluate()
        inputs: dict[int, Any] = {}
        bar = progress_bar(
            total=cfg.steps, initial=done, desc=f"training {type(descriptor).__name__}", disable=not progress
        )
        while done < cfg.steps and not stop:
            if isinstance(cfg, SmoothApTraining):
                batch = place_batch(places, cfg, rng)
            else:
                batch = triplet_batch(places, cfg, rng)
            missing = [int(i) for i in np.unique(batch) if i not in inputs]
            inputs.update(zip(missing, pool.map(lambda i: descriptor.prepare(scans[i]()), missing)))
            embeddings = descriptor.embed([inputs[i] for i in batch])
            if isinstance(cfg, SmoothApTraining):
                sub = np.ix_(batch, batch)
                positive = torch.from_numpy(places.positive(cfg.positive_m)[sub])
                negative = torch.from_numpy(places.negative(cfg.negative_m)[sub])
                loss = truncated_smooth_ap_loss(embeddings, positive, negative, cfg)
            else:
                loss = triplet_loss(embeddings, cfg)
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            losses.append(float(loss.detach()))
            done += 1
            bar.update()
            if validation is not None and done % validation.every == 0:
                stop = evaluate()
                bar.set_postfix(loss=f"{losses[-1]:.4f}", recall_at_1=f"{curve[-1][1]:.3f}", best=best[0])
            if resume is not None and (done % resume.every == 0 or stop or done == cfg.steps):
                save()
        bar.close()
        network.eval()
        if best is not None:
            network.load_state_dict(best[2])
        return TrainingResult(
            losses,
            seconds_before + time.perf_counter() - start,
            curve,
            None if best is None else best[0],
            stop,
        )
