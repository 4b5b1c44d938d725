"""Top1+G-ICP loop factors of one descriptor over all evaluation sequences, with the gate on or off."""

from qcsa.admission.factors import SequenceInputs
from qcsa.admission.proposals import read_proposals
from qcsa.admission.top1 import top1_factors
from qcsa.config import GateConfig

from script_logging import log_to_rule_log

log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
sequences = SequenceInputs.load_all(
    params.sequences, keyframes=inputs.keyframes, labels=inputs.labels, scores=inputs.scores, gate=inputs.gate
)
config = GateConfig.model_validate(params.gate)
top1_factors(read_proposals(inputs.proposals), sequences, config, gate=params.gate_on).save(snakemake.output[0])
