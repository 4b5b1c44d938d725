"""SeqSLAM loop factors of one descriptor: gate-passing matches ranked by SeqSLAM score, cut to QCSA's budget."""

from qcsa.admission.factors import FactorSet, SequenceInputs
from qcsa.admission.proposals import read_proposals
from qcsa.admission.same_budget import factor_budget, seqslam_factors
from qcsa.config import GateConfig

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
sequences = SequenceInputs.load_all(
    params.sequences, keyframes=inputs.keyframes, labels=inputs.labels, scores=inputs.scores, gate=inputs.gate
)
budget = factor_budget(FactorSet.load(inputs.qcsa))
selection = seqslam_factors(read_proposals(inputs.proposals), sequences, GateConfig.model_validate(params.gate), budget)
log.info("budget %d (QCSA's factors): %s", budget, selection)
selection.factor_set.save(snakemake.output[0])
