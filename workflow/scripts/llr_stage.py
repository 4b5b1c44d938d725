"""One LLR ablation stage (Table V) for every descriptor: pair-level admissions and counts per sequence."""

from qcsa.admission.llr_tests import llr_stage_record
from qcsa.calibration import FoldCalibration
from qcsa.config import LlrTestConfig, QcsaConfig, validate_subset
from qcsa.labels import ReferenceLabels
from qcsa.metrics.record import write_metrics
from qcsa.rule_inputs import keyed
from qcsa.scores.storage import ScoreFile

from script_logging import log_to_rule_log

log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
qcsa = validate_subset(QcsaConfig, params.qcsa)
tests = LlrTestConfig.model_validate(params.llr_tests)
descriptors, sequences = params.descriptors, params.sequences
labels = [ReferenceLabels.load(path) for path in inputs.labels]
scores, folds = keyed(inputs.scores, descriptors, sequences), keyed(inputs.folds, descriptors, sequences)
for d, output in keyed(snakemake.output, descriptors).items():
    per_sequence = [
        (ScoreFile.load(scores[d, s]), FoldCalibration.load(folds[d, s]), labels[i]) for i, s in enumerate(sequences)
    ]
    record = llr_stage_record(
        snakemake.wildcards.stage, d, per_sequence, tests, directions=qcsa.directions, horizon=tuple(qcsa.horizon)
    )
    write_metrics(record, output)
