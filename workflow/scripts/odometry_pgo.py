"""The odometry-only reference: every evaluation sequence's pose graph without loop factors, and its ATE."""

import pandas as pd
from script_logging import log_to_rule_log

from qcsa.admission.evaluation import (
    odometry_metrics,
    optimise_sequence,
    trajectory_rows,
    write_metrics,
    write_trajectories,
)
from qcsa.config import PgoConfig
from qcsa.io import planar_poses, read_keyframes

log = log_to_rule_log(snakemake)
params = snakemake.params
config = PgoConfig.model_validate(params.pgo)
references, estimates = {}, {}
for seq, path in zip(params.sequences, snakemake.input.keyframes):
    keyframes = read_keyframes(path)
    references[seq] = planar_poses(keyframes, "ref")
    estimates[seq] = optimise_sequence(None, planar_poses(keyframes, "odo"), references[seq], config).poses
metrics = odometry_metrics(references, estimates)
log.info("odometry only: %s", metrics)
write_trajectories(
    pd.concat([trajectory_rows(seq, poses) for seq, poses in estimates.items()], ignore_index=True),
    snakemake.output.trajectories,
)
write_metrics(metrics, snakemake.output.metrics)
