"""The five Table VI policies on one transfer evaluation and family, with library thresholds only: counts."""

from qcsa.calibration import FoldCalibration
from qcsa.config import (
    GateConfig,
    LlrTestConfig,
    QcsaConfig,
    RetrievalConfig,
    TransferEvaluationConfig,
    validate_subset,
)  # fmt: skip
from qcsa.gate import read_gate_table
from qcsa.scores import ScoreFile
from qcsa.transfer_anchors import TransferAnchors
from qcsa.transfer_evaluation import TransferSettings, anchor_evaluation, evaluate_policies, write_outcome

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
inputs, params, wildcards = snakemake.input, snakemake.params, snakemake.wildcards
qcsa = validate_subset(QcsaConfig, params.qcsa)
settings = TransferSettings.from_config(
    qcsa, validate_subset(RetrievalConfig, params.retrieval), TransferEvaluationConfig.model_validate(params.evaluation)
)
evaluation = anchor_evaluation(ScoreFile.load(inputs.scores), TransferAnchors.load(inputs.anchors), settings)
outcomes = evaluate_policies(
    evaluation, FoldCalibration.load(inputs.calibration), delta=qcsa.delta, settings=settings,
    tests=LlrTestConfig.model_validate(params.llr_tests), gate_table=read_gate_table(inputs.gate),
    gate_config=GateConfig.model_validate(params.gate),
)  # fmt: skip
for policy, outcome in outcomes.items():
    counts = outcome.counts
    log.info("%s: acc %d, TP %d, FP %d, HN %d/%d", policy, counts.accepted, counts.tp, counts.fp,
             outcome.hard_negatives.n_accepted, outcome.hard_negatives.n_hard_negative)  # fmt: skip
write_outcome(outcomes, snakemake.output[0], descriptor=wildcards.descriptor, query_seq=wildcards.query,
              database_seq=wildcards.database)  # fmt: skip
