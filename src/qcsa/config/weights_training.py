"""``weights_training``: training the shipped checkpoints (``snakemake train_weights``, not in ``all``) in
library worlds (:mod:`qcsa.config.world`) or outdoor bridge worlds (:mod:`qcsa.config.bridge`)."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field, field_validator, model_validator

from qcsa.config.base import Name, NonNegativeInt, PositiveInt, Section
from qcsa.config.bridge import TransferRouteSpec
from qcsa.config.simulation import RouteSpec


class WeightsWorldSpec(Section):
    """A world of the weights training: its family, its seed and the keys it replaces (another layout).

    ``kind: library`` (the default) replaces keys of ``simulation.world``; ``kind: bridge``, an outdoor world,
    keys of ``transfer.world`` (the bridge of :mod:`qcsa.sim.bridge`, driven as ``transfer.drive`` says).
    """

    kind: Literal["library", "bridge"] = "library"
    seed: int
    world: dict[str, Any]


class WeightsRouteSpec(RouteSpec):
    """A route of the weights training in a library world of ``weights_training.worlds``: seed and length."""

    world: Name


class WeightsBridgeRouteSpec(TransferRouteSpec):
    """A drive of the weights training in a bridge world of ``weights_training.worlds``: the keys of a
    ``transfer.routes`` entry (lane, start, length, speed, traffic)."""

    world: Name


class WeightsTrainingConfig(Section):
    """Training the shipped checkpoints ``<weights_dir>/<family>.pt`` (``snakemake train_weights``, not in ``all``).

    ``validation`` names the held-out routes (recall@1 every ``eval_every``
    steps; the run stops after ``patience`` evaluations without a new best);
    the other routes are trained on, two keyframes of one route being
    positives only when ``positive_min_gap_frames`` or more keyframes apart.
    ``training.<family>`` replaces keys of ``descriptors.<family>.params.training``
    for this run (``steps``: the most steps). A resume checkpoint is written
    every ``checkpoint_every`` steps.
    """

    weights_dir: str
    worlds: Annotated[dict[Name, WeightsWorldSpec], Field(min_length=1)]
    sequences: Annotated[dict[Name, WeightsRouteSpec | WeightsBridgeRouteSpec], Field(min_length=2)]
    validation: Annotated[list[Name], Field(min_length=1)]
    positive_min_gap_frames: NonNegativeInt
    eval_every: PositiveInt
    patience: PositiveInt
    checkpoint_every: PositiveInt
    training: dict[Name, dict[str, Any]]

    @field_validator("worlds", "sequences", mode="before")
    @classmethod
    def _drop_removed(cls, entries: Any) -> Any:
        # An overlay removes a world or route with null (Snakemake merges --configfile mappings key by key).
        return {k: v for k, v in entries.items() if v is not None} if isinstance(entries, dict) else entries

    @model_validator(mode="after")
    def _routes(self) -> "WeightsTrainingConfig":
        unknown = sorted({spec.world for spec in self.sequences.values()} - set(self.worlds))
        if unknown:
            raise ValueError(f"sequences drive in worlds {unknown} that are not in worlds ({sorted(self.worlds)})")
        for name, spec in self.sequences.items():
            kind = self.worlds[spec.world].kind
            if isinstance(spec, WeightsBridgeRouteSpec) != (kind == "bridge"):
                keys = "those of a transfer.routes entry" if kind == "bridge" else "seed and length_m"
                raise ValueError(f"sequences.{name}: world {spec.world} is a {kind} world; its routes take {keys}")
        held_out = set(self.validation)
        if not held_out <= set(self.sequences) or held_out == set(self.sequences):
            raise ValueError("validation must name some, not all, of sequences")
        return self

    @property
    def training_sequences(self) -> list[str]:
        """The routes trained on (every route not in ``validation``), in config order."""
        return [name for name in self.sequences if name not in self.validation]

    def route_names(self, kind: str) -> list[str]:
        """The routes (``sequences`` keys) driven in worlds of ``kind`` (library or bridge), in config order."""
        return [name for name, spec in self.sequences.items() if self.worlds[spec.world].kind == kind]

    def world_section(self, name: str, library: dict[str, Any], bridge: dict[str, Any] | None) -> dict[str, Any]:
        """World ``name``'s section: its base (the ``simulation.world`` section ``library`` or the
        ``transfer.world`` section ``bridge``, by its kind) with its keys and seed in place."""
        spec = self.worlds[name]
        base = library if spec.kind == "library" else bridge
        if base is None:
            raise ValueError(f"worlds.{name}: a bridge world replaces keys of transfer.world, which is not set")
        return {**base, **spec.world, "seed": spec.seed}

    def family_entry(self, family: str, entry: dict[str, Any]) -> dict[str, Any]:
        """``descriptors.<family>`` with this run's training keys (``training.<family>``) and ``weights: null``."""
        params = entry["params"]
        training = {**params["training"], **self.training.get(family, {})}
        return {**entry, "params": {**params, "weights": None, "training": training}}
