"""The typed pipeline configuration, one module per section of ``config/config.yaml``.

``config/config.yaml`` is the single source of default values: the models here
declare types and admissible ranges only, so every field is required and a key
missing from the merged configuration is an error, never a silent fallback.

* :mod:`qcsa.config.base`: the strict model base ``Section``, the field types (``PositiveRange``, ``Horizon``,
  ...), :class:`ConfigError` and its messages, :func:`validate_subset`
* one module per section: ``source``, ``simulation`` (with ``world``, the library world of ``simulation.world``),
  ``keyframes``, ``labels``, ``retrieval``, ``scores``, ``aliasing``, ``descriptors``, ``weights_training``,
  ``qcsa``, ``llr_tests``, ``gate``, ``pgo``, ``robust_backends``, ``seqslam``, ``diagnostics``, ``runtime``,
  ``sweeps``, ``transfer`` (with ``bridge``, the bridge world, drive and routes), ``map_closures``
* :mod:`qcsa.config.root`: :class:`PipelineConfig`, the checks across sections, :func:`validate_config` and
  the JSON schema

This package re-exports every public name, so ``from qcsa.config import GateConfig`` works. A job's code hash
(:mod:`qcsa.provenance`) resolves such a name to the module that defines it: it covers
``qcsa/config/gate.py`` and ``base.py``, not this file or the other sections. Keep definitions out of this file.
"""

from qcsa.config.aliasing import AliasingConfig
from qcsa.config.base import (
    SOURCE_TEMPLATES,
    ConfigError,
    Horizon,
    Name,
    NonNegativeFloat,
    NonNegativeInt,
    PositiveFloat,
    PositiveInt,
    PositiveRange,
    Probability,
    Section,
    validate_subset,
)
from qcsa.config.bridge import BridgeDriveConfig, BridgeWorldConfig, TransferRouteSpec, check_route_on_bridge
from qcsa.config.descriptors import DescriptorEntry
from qcsa.config.diagnostics import DiagnosticsConfig
from qcsa.config.gate import GateConfig
from qcsa.config.keyframes import KeyframeConfig
from qcsa.config.labels import LabelsConfig
from qcsa.config.llr_tests import LlrTestConfig
from qcsa.config.map_closures import MapClosuresConfig
from qcsa.config.pgo import PgoConfig
from qcsa.config.qcsa import QcsaConfig
from qcsa.config.retrieval import RetrievalConfig
from qcsa.config.robust_backends import RobustBackendName, RobustBackendsConfig
from qcsa.config.root import PipelineConfig, config_json_schema, validate_config
from qcsa.config.runtime import RuntimeConfig
from qcsa.config.scores import ScoresConfig
from qcsa.config.seqslam import SeqSlamConfig
from qcsa.config.simulation import (
    DriftOdometryConfig,
    KissIcpOdometryConfig,
    LidarConfig,
    OdometryConfig,
    RouteConfig,
    RouteSpec,
    SimulationConfig,
)
from qcsa.config.source import (
    HeliprSourceConfig,
    KittiSourceConfig,
    MulranSourceConfig,
    PathTemplate,
    PoseFileConfig,
    RealSourceConfig,
    RosbagSourceConfig,
    SimulatedSourceConfig,
    SourceConfig,
    SourceKissIcpConfig,
    SourceOdometryConfig,
)
from qcsa.config.sweeps import SweepsConfig
from qcsa.config.transfer import (
    AnchorConfig,
    TransferConfig,
    TransferEvaluationConfig,
    TransferSourceBase,
    TransferSourceConfig,
)
from qcsa.config.weights_training import (
    WeightsBridgeRouteSpec,
    WeightsRouteSpec,
    WeightsTrainingConfig,
    WeightsWorldSpec,
)
from qcsa.config.world import DynamicObjectsConfig, PassChangesConfig, WorldConfig

__all__ = [
    "SOURCE_TEMPLATES",
    "AliasingConfig",
    "AnchorConfig",
    "BridgeDriveConfig",
    "BridgeWorldConfig",
    "ConfigError",
    "DescriptorEntry",
    "DiagnosticsConfig",
    "DriftOdometryConfig",
    "DynamicObjectsConfig",
    "GateConfig",
    "HeliprSourceConfig",
    "Horizon",
    "KeyframeConfig",
    "KissIcpOdometryConfig",
    "KittiSourceConfig",
    "LabelsConfig",
    "LidarConfig",
    "LlrTestConfig",
    "MapClosuresConfig",
    "MulranSourceConfig",
    "Name",
    "NonNegativeFloat",
    "NonNegativeInt",
    "OdometryConfig",
    "PassChangesConfig",
    "PathTemplate",
    "PgoConfig",
    "PipelineConfig",
    "PoseFileConfig",
    "PositiveFloat",
    "PositiveInt",
    "PositiveRange",
    "Probability",
    "QcsaConfig",
    "RealSourceConfig",
    "RetrievalConfig",
    "RobustBackendName",
    "RobustBackendsConfig",
    "RosbagSourceConfig",
    "RouteConfig",
    "RouteSpec",
    "RuntimeConfig",
    "ScoresConfig",
    "Section",
    "SeqSlamConfig",
    "SimulatedSourceConfig",
    "SimulationConfig",
    "SourceConfig",
    "SourceKissIcpConfig",
    "SourceOdometryConfig",
    "SweepsConfig",
    "TransferConfig",
    "TransferEvaluationConfig",
    "TransferRouteSpec",
    "TransferSourceBase",
    "TransferSourceConfig",
    "WeightsBridgeRouteSpec",
    "WeightsRouteSpec",
    "WeightsTrainingConfig",
    "WeightsWorldSpec",
    "WorldConfig",
    "check_route_on_bridge",
    "config_json_schema",
    "validate_config",
    "validate_subset",
]
