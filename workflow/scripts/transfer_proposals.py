"""QCSA's gate requests on one transfer evaluation and family: the representatives of the query anchors whose
best segment reaches the library's a_delta at params.qcsa.delta, the loosest configured delta (database indices
after the query scans, qcsa.transfer.gate)."""

from qcsa.admission.proposals import write_proposals
from qcsa.calibration import FoldCalibration
from qcsa.config import QcsaConfig, RetrievalConfig, TransferEvaluationConfig, validate_subset
from qcsa.scores.storage import ScoreFile
from qcsa.transfer.anchors import TransferAnchors
from qcsa.transfer.evaluation import TransferSettings, anchor_evaluation, qcsa_proposals

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
qcsa = validate_subset(QcsaConfig, params.qcsa)
settings = TransferSettings.from_config(
    qcsa, validate_subset(RetrievalConfig, params.retrieval), TransferEvaluationConfig.model_validate(params.evaluation)
)
calibration = FoldCalibration.load(inputs.calibration)
evaluation = anchor_evaluation(ScoreFile.load(inputs.scores), TransferAnchors.load(inputs.anchors), settings)
proposals = qcsa_proposals(evaluation, calibration, qcsa.delta, settings)
log.info(
    "%d query anchors, a_delta %.3f (delta %g): %d trigger, %d representative pairs",
    len(evaluation.candidate), calibration.query_boundary(qcsa.delta), qcsa.delta,
    proposals["segment_id"].nunique(), len(proposals),
)  # fmt: skip
write_proposals(proposals, snakemake.output[0])
