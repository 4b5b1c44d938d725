"""QCSA loop factors of one operating point for every descriptor over all evaluation sequences."""

from qcsa.admission.factors import SequenceInputs
from qcsa.admission.proposals import read_proposals
from qcsa.admission.qcsa import SegmentSettings, qcsa_factors
from qcsa.calibration import FoldCalibration
from qcsa.config import GateConfig, LabelsConfig, QcsaConfig, validate_subset
from qcsa.rule_inputs import keyed

from script_logging import log_to_rule_log

log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
qcsa = validate_subset(QcsaConfig, params.qcsa)
descriptors, sequences = params.descriptors, params.sequences
proposals, outputs = keyed(inputs.proposals, descriptors), keyed(snakemake.output, descriptors)
folds, scores, gate = (keyed(paths, descriptors, sequences) for paths in (inputs.folds, inputs.scores, inputs.gate))
for d in descriptors:
    factor_set = qcsa_factors(
        read_proposals(proposals[d]),
        SequenceInputs.load_all(sequences, keyframes=inputs.keyframes, labels=inputs.labels,
                                scores=[scores[d, s] for s in sequences], gate=[gate[d, s] for s in sequences]),
        [FoldCalibration.load(folds[d, s]) for s in sequences],
        delta=params.variant["delta"],
        gate_on=params.variant["gate_on"],
        settings=SegmentSettings(qcsa.directions, tuple(qcsa.horizon), qcsa.representatives),
        suppression_frames=qcsa.suppression_frames,
        gate_config=GateConfig.model_validate(params.gate),
        cluster_size_m=LabelsConfig.model_validate(params.labels).cluster_size_m,
    )
    factor_set.save(outputs[d])
