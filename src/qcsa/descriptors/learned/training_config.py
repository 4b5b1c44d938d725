"""Training settings: each learned family's loss (the config's ``params.training``) and a long run's setup.

Kept apart from the loop (:mod:`qcsa.descriptors.learned.training`) and the long runs
(:mod:`qcsa.descriptors.learned.train_weights`) and free of torch: checking a config builds the constructor
signatures of every configured family, and the Snakefile builds each run's :class:`TrainingSetup`, so that a
Snakemake start never imports torch.
"""

from __future__ import annotations

import hashlib
import json
from typing import TYPE_CHECKING, Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, model_validator

from qcsa.config.base import NonNegativeFloat, PositiveFloat, PositiveInt

if TYPE_CHECKING:
    from qcsa.config.root import PipelineConfig


class _Training(BaseModel):
    """Budget, seed, optimiser and place thresholds shared by every family."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    steps: PositiveInt
    seed: int
    learning_rate: PositiveFloat
    weight_decay: NonNegativeFloat
    positive_m: PositiveFloat
    negative_m: PositiveFloat

    @model_validator(mode="after")
    def _radii(self):
        if self.positive_m >= self.negative_m:
            raise ValueError("positive_m must be below negative_m")
        return self


class TripletTraining(_Training):
    """Per step: one query, ``positives`` positives, ``negatives`` negatives; triplet ``margin``."""

    positives: PositiveInt
    negatives: PositiveInt
    margin: PositiveFloat


class QuadrupletTraining(TripletTraining):
    """The triplet batch plus one other negative; ``second_margin`` for the negative-other pairs."""

    second_margin: PositiveFloat


class SmoothApTraining(_Training):
    """Per step: ``places`` places x ``scans_per_place`` keyframes; truncated smooth AP."""

    places: Annotated[int, Field(ge=2)]
    scans_per_place: Annotated[int, Field(ge=2)]
    positives_per_query: PositiveInt
    tau: PositiveFloat


class TrainingSetup(BaseModel):
    """Everything one family's run depends on: the entry trained, the schedule, the retrieval keys, the data."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    family: str
    entry: dict[str, Any]
    training_sequences: list[str]
    validation_sequences: list[str]
    positive_min_gap_frames: int
    eval_every: int
    patience: int
    checkpoint_every: int
    exclusion_frames: int
    revisit_radius_m: float
    wrong_far_m: float
    data: dict[str, Any]

    def config_hash(self) -> str:
        """16 hex digits of the SHA-256 of the setup as sorted JSON (``checkpoint_every`` left out: it changes
        no result)."""
        text = json.dumps(self.model_dump(exclude={"checkpoint_every"}), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def training_setup(config: PipelineConfig, family: str) -> TrainingSetup:
    """The :class:`TrainingSetup` of ``family`` under a validated pipeline config (the rule's params)."""
    spec = config.weights_training
    entry = spec.family_entry(family, config.descriptors[family].model_dump())
    # Left out: threads (the rule's) and weights (what the run makes; the default config points at the shipped file).
    entry["params"] = {key: value for key, value in entry["params"].items() if key not in ("threads", "weights")}
    library = config.simulation.world.model_dump()
    bridge = config.transfer.world.model_dump() if config.transfer and config.transfer.world else None
    data = {
        "sequences": {name: route.model_dump() for name, route in spec.sequences.items()},
        "worlds": {name: spec.world_section(name, library, bridge) for name in spec.worlds},
        "simulation": config.simulation.model_dump(include={"lidar", "route", "odometry"}),
        "keyframes": config.keyframes.model_dump(),
    }
    if spec.route_names("bridge"):  # outdoor worlds: driven, keyframed and validated as the transfer sequences are
        data["bridge"] = {
            "worlds": [name for name, world in spec.worlds.items() if world.kind == "bridge"],
            "drive": config.transfer.drive.model_dump(),
            "trajectory_spacing_m": config.transfer.anchors.trajectory_spacing_m,
            "positive_max_m": config.transfer.anchors.positive_max_m,
        }
    return TrainingSetup(
        family=family,
        entry=entry,
        training_sequences=spec.training_sequences,
        validation_sequences=spec.validation,
        positive_min_gap_frames=spec.positive_min_gap_frames,
        eval_every=spec.eval_every,
        patience=spec.patience,
        checkpoint_every=spec.checkpoint_every,
        exclusion_frames=config.retrieval.exclusion_frames,
        revisit_radius_m=config.aliasing.revisit_radius_m,
        wrong_far_m=config.aliasing.wrong_far_m,
        data=data,
    )
