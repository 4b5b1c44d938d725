"""SeqSLAM loop factors of every descriptor: gate-passing matches ranked by SeqSLAM score, cut to QCSA's budget."""

from qcsa.admission.factors import FactorSet, SequenceInputs
from qcsa.admission.proposals import read_proposals
from qcsa.admission.same_budget import factor_budget, seqslam_factors
from qcsa.config import GateConfig
from qcsa.rule_inputs import keyed

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
descriptors, seqs, gate = params.descriptors, params.sequences, GateConfig.model_validate(params.gate)
per_sequence = {key: keyed(inputs[key], descriptors, seqs) for key in ("gate", "scores")}
per_family = {key: keyed(paths, descriptors) for key, paths in (("proposals", inputs.proposals), ("qcsa", inputs.qcsa),
                                                                ("output", snakemake.output))}  # fmt: skip
for descriptor in descriptors:
    files = {key: [paths[descriptor, seq] for seq in seqs] for key, paths in per_sequence.items()}
    sequences = SequenceInputs.load_all(seqs, keyframes=inputs.keyframes, labels=inputs.labels, **files)
    budget = factor_budget(FactorSet.load(per_family["qcsa"][descriptor]))
    selection = seqslam_factors(read_proposals(per_family["proposals"][descriptor]), sequences, gate, budget)
    log.info("%s: budget %d (QCSA's factors): %s", descriptor, budget, selection)
    selection.factor_set.save(per_family["output"][descriptor])
