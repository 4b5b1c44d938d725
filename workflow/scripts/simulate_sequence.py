"""Simulate one sequence of the embedded library world in the standard format."""

from pathlib import Path

from qcsa.config import KeyframeConfig, SimulationConfig
from qcsa.sim.generate import simulate_sequence

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
params = snakemake.params
seq = snakemake.wildcards.seq
simulation = SimulationConfig.model_validate(
    {
        "world": params.world,
        "training_world_seed": params.world_seed,
        "lidar": params.lidar,
        "route": params.route,
        "routes": {seq: params.route_spec},
        "odometry": params.odometry,
    }
)
summary = simulate_sequence(
    simulation,
    KeyframeConfig.model_validate(params.keyframes),
    seq,
    params.world_seed,
    Path(snakemake.output.keyframes).parent,
    params.min_keyframes,
)
log.info("%s: %s", seq, summary)
