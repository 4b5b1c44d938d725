"""The odometry-only reference: every evaluation sequence's pose graph without loop factors, and its ATE."""

from qcsa.config import PgoConfig
from qcsa.io.sequence import read_keyframes
from qcsa.metrics.record import write_metrics
from qcsa.pgo.evaluation import EvaluationSequence, evaluate_odometry
from qcsa.pgo.trajectories import write_trajectories

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
params = snakemake.params
files = zip(params.sequences, snakemake.input.keyframes, strict=True)
sequences = [EvaluationSequence(seq, read_keyframes(path)) for seq, path in files]
table, record = evaluate_odometry(sequences, PgoConfig.model_validate(params.pgo))
log.info("odometry only: %s", record.pooled)
write_trajectories(table, snakemake.output.trajectories)
write_metrics(record, snakemake.output.metrics)
