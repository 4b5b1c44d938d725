"""Simulate one sequence of the bridge world of the fixed-transfer validation in the standard format."""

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

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
params = snakemake.params
tseq = snakemake.wildcards.tseq
summary = simulate_transfer_sequence(
    BridgeWorldConfig.model_validate(params.world),
    BridgeDriveConfig.model_validate(params.drive),
    TransferRouteSpec.model_validate(params.route_spec),
    validate_subset(AnchorConfig, {"trajectory_spacing_m": params.trajectory_spacing_m}).trajectory_spacing_m,
    LidarConfig.model_validate(params.lidar),
    OdometryConfig.model_validate(params.odometry),
    Path(snakemake.output.keyframes).parent,
    tseq,
)
log.info("%s: %s", tseq, summary)
