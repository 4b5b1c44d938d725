"""Pose graphs of one policy for every descriptor and evaluation sequence, and the metrics of its factors."""

from qcsa.admission.factors import FactorSet
from qcsa.config import DiagnosticsConfig, LabelsConfig, PgoConfig, validate_subset
from qcsa.io.sequence import read_keyframes
from qcsa.labels import ReferenceLabels
from qcsa.metrics.record import write_metrics
from qcsa.pgo.evaluation import EvaluationSequence, evaluate_policy
from qcsa.pgo.trajectories import write_trajectories
from qcsa.rule_inputs import keyed

from script_logging import log_to_rule_log

log_to_rule_log(snakemake)
inputs, params, output = snakemake.input, snakemake.params, snakemake.output
labels_config = LabelsConfig.model_validate(params.labels)
pgo_config = PgoConfig.model_validate(params.pgo)
diagnostics_config = validate_subset(DiagnosticsConfig, params.diagnostics)
files = zip(params.sequences, inputs.keyframes, inputs.labels, strict=True)
sequences = [EvaluationSequence(seq, read_keyframes(kf), ReferenceLabels.load(lab)) for seq, kf, lab in files]
factors, trajectories, metrics = (
    keyed(paths, params.descriptors) for paths in (inputs.factors, output.trajectories, output.metrics)
)
for d in params.descriptors:
    table, record = evaluate_policy(
        snakemake.wildcards.policy, d, FactorSet.load(factors[d]), sequences, pgo_config, labels_config,
        diagnostics_config,
    )  # fmt: skip
    write_trajectories(table, trajectories[d])
    write_metrics(record, metrics[d])
