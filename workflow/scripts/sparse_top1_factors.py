"""Sparse Top1+G-ICP factors of one descriptor: the dense gated Top1 factors cut to QCSA's factor budget."""

from qcsa.admission.factors import FactorSet
from qcsa.admission.same_budget import factor_budget, sparse_top1

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
top1 = FactorSet.load(snakemake.input.top1)
if top1.sequences != list(snakemake.params.sequences):
    raise ValueError(f"{snakemake.input.top1}: sequences {top1.sequences}, expected {snakemake.params.sequences}")
budget = factor_budget(FactorSet.load(snakemake.input.qcsa))
selection = sparse_top1(top1, budget, snakemake.wildcards.policy)
log.info("budget %d (QCSA's factors): %s", budget, selection)
selection.factor_set.save(snakemake.output[0])
