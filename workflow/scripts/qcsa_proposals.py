"""QCSA proposals of one descriptor and horizon: representatives of the best segments that reach a_delta
at the loosest configured delta (any smaller delta selects a subset of them)."""

from qcsa.admission.proposals import write_proposals
from qcsa.admission.qcsa import SegmentSettings, qcsa_proposals
from qcsa.calibration import FoldCalibration
from qcsa.config import QcsaConfig, validate_subset
from qcsa.scores.storage import ScoreFile

from script_logging import log_to_rule_log

log_to_rule_log(snakemake)
params = snakemake.params
qcsa = validate_subset(QcsaConfig, params.qcsa)
proposals = qcsa_proposals(
    [ScoreFile.load(path) for path in snakemake.input.scores],
    [FoldCalibration.load(path) for path in snakemake.input.folds],
    params.loosest_delta,
    SegmentSettings(qcsa.directions, tuple(qcsa.horizon), qcsa.representatives),
)
write_proposals(proposals, snakemake.output[0])
