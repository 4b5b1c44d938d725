"""``transfer``: the fixed-transfer validation of Table VI, its sequences (the simulated bridge of
:mod:`qcsa.config.bridge`, or recordings read from ``transfer.source``), the evaluations and the anchors."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field, create_model, model_validator

from qcsa.config.base import Name, PositiveFloat, Section
from qcsa.config.bridge import BridgeDriveConfig, BridgeWorldConfig, TransferRouteSpec, check_route_on_bridge
from qcsa.config.source import HeliprSourceConfig, KittiSourceConfig, MulranSourceConfig, RealSourceConfig


class AnchorConfig(Section):
    """The HeLiPR protocol of paper Sec. IV-B: trajectory and anchor spacings and the pair distance thresholds."""

    trajectory_spacing_m: PositiveFloat
    query_spacing_m: PositiveFloat
    database_spacing_m: PositiveFloat
    positive_max_m: PositiveFloat
    hard_negative_min_m: PositiveFloat

    @model_validator(mode="after")
    def _spacings(self) -> "AnchorConfig":
        if min(self.query_spacing_m, self.database_spacing_m) < self.trajectory_spacing_m:
            raise ValueError("query_spacing_m and database_spacing_m must be >= trajectory_spacing_m")
        if self.positive_max_m > self.hard_negative_min_m:
            raise ValueError("positive_max_m must be <= hard_negative_min_m")
        return self


class TransferEvaluationConfig(Section):
    """How the transfer evaluation builds QCSA's segments on anchors (qcsa.transfer_evaluation); no threshold:
    every threshold is the library's."""

    segment_steps: Literal["keyframes", "anchors"]


class TransferSourceBase(Section):
    """A real-data source of the transfer sequences: the keys of the top-level ``source`` section of its kind
    except ``odometry``. Table VI builds no pose graph, so the import takes the reference trajectory as the
    odometry (``qcsa.io.sources.reference_odometry``)."""

    @model_validator(mode="before")
    @classmethod
    def _no_odometry(cls, data: Any) -> Any:
        if isinstance(data, dict) and "odometry" in data:
            raise ValueError("odometry: not a transfer.source key (the reference trajectory is the odometry)")
        return data

    def path_templates(self) -> dict[str, str]:
        """Config key -> per-sequence path template: none (the reader lists its reference and scan files itself)."""
        return {}


def _transfer_source(source: type[RealSourceConfig]) -> type[TransferSourceBase]:
    """The section of ``source`` without ``odometry``: the same field types, ranges and checks (the root exists)."""
    fields = {name: (info.annotation, info) for name, info in source.model_fields.items() if name != "odometry"}
    return create_model(f"Transfer{source.__name__}", __base__=TransferSourceBase, **fields)


#: ``transfer.source``: the readers with one folder per sequence under ``root`` (a ROS bag source has per-sequence
#: path templates, which only the top-level source checks).
TransferSourceConfig = Annotated[
    _transfer_source(KittiSourceConfig) | _transfer_source(MulranSourceConfig) | _transfer_source(HeliprSourceConfig),
    Field(discriminator="kind"),
]


class TransferConfig(Section):
    """The fixed-transfer validation (Table VI): its sequences (the simulated bridge world, or recordings read
    from ``source``), the evaluations and the anchors."""

    # None: the simulated bridge world (world, drive, routes; sequences are the keys of routes). A reader section:
    # the recorded sequences named in ``sequences`` (folders under source.root); world, drive and routes are unused.
    source: TransferSourceConfig | None = None
    sequences: Annotated[list[Name], Field(min_length=2)] | None = None
    world: BridgeWorldConfig | None = None
    drive: BridgeDriveConfig | None = None
    routes: Annotated[dict[Name, TransferRouteSpec], Field(min_length=2)] | None = None
    pairs: Annotated[list[Annotated[list[Name], Field(min_length=2, max_length=2)]], Field(min_length=1)]
    anchors: AnchorConfig
    evaluation: TransferEvaluationConfig

    @property
    def sequence_names(self) -> list[str]:
        """The transfer sequences: the keys of ``routes`` (simulated) or ``sequences`` (read from ``source``)."""
        return list(self.routes) if self.source is None else list(self.sequences)

    @model_validator(mode="after")
    def _sequences(self) -> "TransferConfig":
        if self.source is None:
            missing = [key for key in ("world", "drive", "routes") if getattr(self, key) is None]
            if missing:
                raise ValueError(f"{', '.join(missing)}: missing (the simulated bridge world, source null, needs them)")
            if self.sequences is not None:
                raise ValueError("sequences: only with a source (the simulated sequences are the keys of routes)")
            self._routes_on_the_bridge()
        elif self.sequences is None:
            raise ValueError("sequences: missing (source needs the names of its sequence folders under source.root)")
        elif len(set(self.sequences)) != len(self.sequences):
            raise ValueError(f"sequences: {self.sequences} names a sequence twice")
        what = "routes" if self.source is None else "sequences"
        for query, database in self.pairs:
            unknown = [n for n in (query, database) if n not in self.sequence_names]
            if unknown:
                raise ValueError(f"pairs: {unknown} are not transfer {what} ({sorted(self.sequence_names)})")
            if query == database:
                raise ValueError(f"pairs: [{query}, {database}] pairs a sequence with itself")
        if len({tuple(pair) for pair in self.pairs}) != len(self.pairs):
            twice = next(pair for i, pair in enumerate(self.pairs) if pair in self.pairs[:i])
            raise ValueError(f"pairs: [{', '.join(twice)}] is listed twice (one evaluation each)")
        return self

    def _routes_on_the_bridge(self) -> None:
        """ValueError unless every simulated route stays on the bridge and on the +x carriageway."""
        for name, spec in self.routes.items():
            check_route_on_bridge(self.world, spec, f"routes.{name}")
