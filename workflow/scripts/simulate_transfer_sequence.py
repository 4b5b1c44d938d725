"""Simulate one sequence of a bridge world in the standard format (the fixed-transfer validation's, or an outdoor
weights-training world's)."""

from pathlib import Path

from qcsa.config import (
    AnchorConfig,
    BridgeDriveConfig,
    BridgeWorldConfig,
    LidarConfig,
    OdometryConfig,
    TransferRouteSpec,
    validate_subset,
)
from qcsa.sim.bridge import simulate_transfer_sequence
from qcsa.transfer.anchors import require_transfer_keyframes

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
params = snakemake.params
name = Path(snakemake.output.keyframes).parent.name
summary = simulate_transfer_sequence(
    BridgeWorldConfig.model_validate(params.world),
    BridgeDriveConfig.model_validate(params.drive),
    TransferRouteSpec.model_validate(params.route_spec),
    validate_subset(AnchorConfig, {"trajectory_spacing_m": params.trajectory_spacing_m}).trajectory_spacing_m,
    LidarConfig.model_validate(params.lidar),
    OdometryConfig.model_validate(params.odometry),
    Path(snakemake.output.keyframes).parent,
    name,
)
log.info("%s: %s", name, summary)
# The config check stops a route too short for a segment; this catches one the simulation cut short.
require_transfer_keyframes(name, summary["keyframes"], params.min_keyframes, params.trajectory_spacing_m)
