"""The whole pipeline configuration: every section, the checks across sections, and its validation.

Snakemake turns nested ``--config`` values into strings (``qcsa='{delta: 0.2}'``
arrives as ``{'delta': '0.2'}``); validating in pydantic's lax mode converts them
back, and :func:`validate_config` returns plain Python values to write back into
Snakemake's ``config``.

The one module that imports every section: a script that validates the whole
configuration depends on all of them (:mod:`qcsa.provenance`).
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import Field, ValidationError, model_validator

from qcsa.config.aliasing import AliasingConfig
from qcsa.config.base import ConfigError, Name, Section, format_error
from qcsa.config.bridge import BridgeWorldConfig, check_route_on_bridge
from qcsa.config.descriptors import DescriptorEntry, descriptor_registry
from qcsa.config.diagnostics import DiagnosticsConfig
from qcsa.config.gate import GateConfig
from qcsa.config.keyframes import KeyframeConfig
from qcsa.config.labels import LabelsConfig
from qcsa.config.llr_tests import LlrTestConfig
from qcsa.config.map_closures import MapClosuresConfig
from qcsa.config.pgo import PgoConfig
from qcsa.config.qcsa import QcsaConfig
from qcsa.config.retrieval import RetrievalConfig
from qcsa.config.robust_backends import RobustBackendsConfig
from qcsa.config.runtime import RuntimeConfig
from qcsa.config.scores import ScoresConfig
from qcsa.config.seqslam import SeqSlamConfig
from qcsa.config.simulation import SimulationConfig
from qcsa.config.source import SourceConfig
from qcsa.config.sweeps import SweepsConfig
from qcsa.config.transfer import TransferConfig
from qcsa.config.weights_training import WeightsTrainingConfig
from qcsa.config.world import WorldConfig


class PipelineConfig(Section):
    dataset: Name
    paper_tables_dir: str
    source: SourceConfig
    sequences: Annotated[list[Name], Field(min_length=1)]
    training_sequences: list[Name]
    simulation: SimulationConfig
    keyframes: KeyframeConfig
    labels: LabelsConfig
    retrieval: RetrievalConfig
    scores: ScoresConfig
    aliasing: AliasingConfig
    descriptors: Annotated[dict[Name, DescriptorEntry], Field(min_length=1)]
    # The entries of descriptors the DAG runs, in this order; None: every entry.
    run_descriptors: Annotated[list[Name], Field(min_length=1)] | None = None
    qcsa: QcsaConfig
    llr_tests: LlrTestConfig
    gate: GateConfig
    pgo: PgoConfig
    robust_backends: RobustBackendsConfig
    seqslam: SeqSlamConfig
    diagnostics: DiagnosticsConfig
    runtime: RuntimeConfig
    sweeps: SweepsConfig
    # null: no fixed-transfer study (Table VI's claims read "table not built").
    transfer: TransferConfig | None = None
    weights_training: WeightsTrainingConfig
    map_closures: MapClosuresConfig

    @model_validator(mode="after")
    def _weights_training(self) -> "PipelineConfig":
        spec = self.weights_training
        evaluation_seeds = {"library": self.simulation.world.seed}
        if self.transfer is not None and self.transfer.world is not None:
            evaluation_seeds["bridge"] = self.transfer.world.seed
        evaluation_world = [name for name, w in spec.worlds.items() if w.seed == evaluation_seeds.get(w.kind)]
        if evaluation_world:
            raise ValueError(f"weights_training.worlds {evaluation_world} use the seed of an evaluation world")
        evaluated = self.sequences + self.training_sequences + (self.transfer.sequence_names if self.transfer else [])
        clash = sorted(set(spec.sequences) & set(evaluated))
        if clash:
            raise ValueError(f"weights_training.sequences {clash} reuse names of evaluation or training sequences")
        bridge = self.transfer.world.model_dump() if self.transfer and self.transfer.world else None
        if spec.route_names("bridge") and (self.transfer is None or self.transfer.drive is None):
            raise ValueError("weights_training: bridge worlds are driven as transfer.drive says, which is not set")
        library, worlds = self.simulation.world.model_dump(), {}
        for name, world in spec.worlds.items():
            model = WorldConfig if world.kind == "library" else BridgeWorldConfig
            try:
                worlds[name] = model.model_validate(spec.world_section(name, library, bridge))
            except ValidationError as error:
                problems = "; ".join(format_error(e) for e in error.errors())
                raise ValueError(f"weights_training.worlds.{name}.world: {problems}") from None
        for name in spec.route_names("bridge"):
            route = spec.sequences[name]
            check_route_on_bridge(worlds[route.world], route, f"weights_training.sequences.{name}")
        for family in spec.training:
            entry = self.descriptors.get(family)
            if entry is None or not getattr(descriptor_registry().resolve_kind(entry.kind), "learned", False):
                raise ValueError(f"weights_training.training.{family}: not a learned family of descriptors")
            DescriptorEntry.model_validate(spec.family_entry(family, entry.model_dump()))
        return self

    @model_validator(mode="after")
    def _score_storage(self) -> "PipelineConfig":
        # SeqSLAM and the score-distribution figure (both in `all`) need dense files; qcsa.scores names the
        # setting in its error when they meet a "paths" file, since "auto" decides by the keyframe count.
        if self.scores.null_pairs < self.llr_tests.generic_null_max_samples:
            raise ValueError(
                f"scores.null_pairs ({self.scores.null_pairs}) must be at least llr_tests.generic_null_max_samples "
                f"({self.llr_tests.generic_null_max_samples}): the generic null draws from that sample"
            )
        return self

    def run_descriptor_names(self) -> list[str]:
        """The descriptor entries the DAG runs: ``run_descriptors``, or every entry of ``descriptors``."""
        return list(self.descriptors) if self.run_descriptors is None else list(self.run_descriptors)

    @model_validator(mode="after")
    def _sequences(self) -> "PipelineConfig":
        if self.run_descriptors is not None:
            unknown = [name for name in self.run_descriptors if name not in self.descriptors]
            if unknown or len(set(self.run_descriptors)) != len(self.run_descriptors):
                raise ValueError(
                    f"run_descriptors {self.run_descriptors} must name distinct entries of descriptors "
                    f"({sorted(self.descriptors)}); unknown: {unknown}"
                )
        if self.aliasing.descriptor not in self.run_descriptor_names():
            raise ValueError(
                f"aliasing.descriptor {self.aliasing.descriptor!r} is not one of the descriptors run: "
                f"{self.run_descriptor_names()}"
            )
        untrained = [
            name
            for name, entry in self.descriptors.items()
            if name in self.run_descriptor_names()
            and getattr(descriptor_registry().resolve_kind(entry.kind), "learned", False)
            and entry.params["weights"] is None
        ]
        if untrained and not self.training_sequences:
            raise ValueError(
                f"descriptors {untrained} have weights: null, so the pipeline trains them on training_sequences, "
                "which is empty: list training sequences or give each a checkpoint file in params.weights"
            )
        names = self.sequences + self.training_sequences
        if len(set(names)) != len(names):
            raise ValueError("sequences and training_sequences must be unique and disjoint")
        if self.runtime.sequence is not None and self.runtime.sequence not in self.sequences:
            raise ValueError(
                f"runtime.sequence {self.runtime.sequence!r} is not an evaluation sequence ({self.sequences}); "
                "null picks the one with the highest wrong-far top-1 rate"
            )
        if self.source.kind == "simulated":
            missing = [n for n in names if n not in self.simulation.routes]
            if missing:
                raise ValueError(
                    f"simulated sequences {missing} have no entry in simulation.routes "
                    "(expected simulation.routes.<name>: {seed: <int>, length_m: <float>})"
                )
        else:
            shared = [key for key, template in self.source.path_templates().items() if "{seq}" not in template]
            if shared and len(names) > 1:
                raise ValueError(
                    f"source.{shared[0]} has no {{seq}} placeholder, so every sequence would read the same file"
                )
        return self


def validate_config(raw: dict[str, Any]) -> PipelineConfig:
    """Validate a merged Snakemake config; raise :class:`ConfigError` naming each bad key."""
    try:
        return PipelineConfig.model_validate(raw)
    except ValidationError as exc:
        lines = [format_error(e) for e in exc.errors(include_url=False)]
        raise ConfigError("invalid configuration:\n  " + "\n  ".join(lines)) from None


def config_json_schema() -> dict[str, Any]:
    """JSON schema (draft 2020-12) of the pipeline configuration, for documentation and editors."""
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", **PipelineConfig.model_json_schema()}
