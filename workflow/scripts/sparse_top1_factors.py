"""Sparse Top1+G-ICP factors of every descriptor and rule: the dense gated Top1 factors cut to QCSA's budget."""

from qcsa.admission.factors import FactorSet
from qcsa.admission.same_budget import factor_budget, sparse_top1
from qcsa.rule_inputs import keyed

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
top1_paths, qcsa_paths = keyed(inputs.top1, params.descriptors), keyed(inputs.qcsa, params.descriptors)
outputs = keyed(snakemake.output, params.policies, params.descriptors)
for descriptor in params.descriptors:
    top1 = FactorSet.load(top1_paths[descriptor])
    if top1.sequences != list(params.sequences):
        raise ValueError(f"{top1_paths[descriptor]}: sequences {top1.sequences}, expected {params.sequences}")
    budget = factor_budget(FactorSet.load(qcsa_paths[descriptor]))
    for policy in params.policies:
        selection = sparse_top1(top1, budget, policy)
        log.info("%s %s: budget %d (QCSA's factors): %s", descriptor, policy, budget, selection)
        selection.factor_set.save(outputs[policy, descriptor])
