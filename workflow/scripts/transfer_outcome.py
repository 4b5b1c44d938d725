"""The five Table VI policies on every transfer evaluation of every family, with library thresholds only: counts."""

import itertools

from qcsa.calibration import FoldCalibration
from qcsa.config import (
    GateConfig,
    LlrTestConfig,
    QcsaConfig,
    RetrievalConfig,
    TransferEvaluationConfig,
    validate_subset,
)  # fmt: skip
from qcsa.gate.table import read_gate_table
from qcsa.rule_inputs import keyed
from qcsa.scores.storage import ScoreFile
from qcsa.transfer.anchors import TransferAnchors
from qcsa.transfer.evaluation import TransferSettings, anchor_evaluation, evaluate_policies, write_outcome

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
qcsa = validate_subset(QcsaConfig, params.qcsa)
settings = TransferSettings.from_config(
    qcsa, validate_subset(RetrievalConfig, params.retrieval), TransferEvaluationConfig.model_validate(params.evaluation)
)
tests, gate_config = LlrTestConfig.model_validate(params.llr_tests), GateConfig.model_validate(params.gate)
pairs, descriptors = [tuple(pair) for pair in params.pairs], params.descriptors
anchors = keyed(inputs.anchors, pairs)
calibrations = {d: FoldCalibration.load(path) for d, path in keyed(inputs.calibration, descriptors).items()}
scores, gates, outputs = (keyed(paths, descriptors, pairs) for paths in (inputs.scores, inputs.gate, snakemake.output))
for descriptor, (query, database) in itertools.product(descriptors, pairs):
    key = descriptor, (query, database)
    evaluation = anchor_evaluation(ScoreFile.load(scores[key]), TransferAnchors.load(anchors[key[1]]), settings)
    outcomes = evaluate_policies(
        evaluation, calibrations[descriptor], delta=qcsa.delta, settings=settings, tests=tests,
        gate_table=read_gate_table(gates[key]), gate_config=gate_config,
    )  # fmt: skip
    for policy, outcome in outcomes.items():
        counts, hard_negatives = outcome.counts, outcome.hard_negatives
        log.info("%s %s__%s: %s: acc %d, TP %d, FP %d, HN %d/%d", descriptor, query, database, policy, counts.accepted,
                 counts.tp, counts.fp, hard_negatives.n_accepted, hard_negatives.n_hard_negative)  # fmt: skip
    write_outcome(outcomes, outputs[key], descriptor=descriptor, query_seq=query, database_seq=database)
