"""The five Table VI policies on every transfer evaluation of one family, with library thresholds only: counts."""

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
from qcsa.rule_inputs import keyed
from qcsa.scores.storage import ScoreFile
from qcsa.transfer.anchors import TransferAnchors
from qcsa.transfer.evaluation import TransferSettings, anchor_evaluation, evaluate_policies, write_outcome

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
inputs, params, wildcards = snakemake.input, snakemake.params, snakemake.wildcards
qcsa = validate_subset(QcsaConfig, params.qcsa)
settings = TransferSettings.from_config(
    qcsa, validate_subset(RetrievalConfig, params.retrieval), TransferEvaluationConfig.model_validate(params.evaluation)
)
calibration = FoldCalibration.load(inputs.calibration)
tests, gate_config = LlrTestConfig.model_validate(params.llr_tests), GateConfig.model_validate(params.gate)
pairs = [tuple(pair) for pair in params.pairs]
scores, anchors, gates, outputs = (keyed(paths, pairs) for paths in (inputs.scores, inputs.anchors, inputs.gate,
                                                                     snakemake.output))  # fmt: skip
for pair in pairs:
    query, database = pair
    evaluation = anchor_evaluation(ScoreFile.load(scores[pair]), TransferAnchors.load(anchors[pair]), settings)
    outcomes = evaluate_policies(
        evaluation, calibration, delta=qcsa.delta, settings=settings, tests=tests,
        gate_table=read_gate_table(gates[pair]), gate_config=gate_config,
    )  # fmt: skip
    for policy, outcome in outcomes.items():
        counts, hard_negatives = outcome.counts, outcome.hard_negatives
        log.info("%s__%s: %s: acc %d, TP %d, FP %d, HN %d/%d", query, database, policy, counts.accepted, counts.tp,
                 counts.fp, hard_negatives.n_accepted, hard_negatives.n_hard_negative)  # fmt: skip
    write_outcome(outcomes, outputs[pair], descriptor=wildcards.descriptor, query_seq=query, database_seq=database)
