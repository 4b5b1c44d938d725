"""Sparse Top1+G-ICP factors of one descriptor: the dense gated Top1 factors cut to QCSA's factor budget."""

from script_logging import log_to_rule_log

from qcsa.admission.factors import FactorSet
from qcsa.admission.same_budget import factor_budget, sparse_top1

log = log_to_rule_log(snakemake)
policy, descriptor = snakemake.wildcards.policy, snakemake.wildcards.descriptor
top1 = FactorSet.load(snakemake.input.top1)
if top1.sequences != list(snakemake.params.sequences):
    raise ValueError(f"{snakemake.input.top1}: sequences {top1.sequences}, expected {snakemake.params.sequences}")
budget = factor_budget(FactorSet.load(snakemake.input.qcsa))
selection = sparse_top1(top1, budget, policy)
kept = selection.factor_set.factors
log.info(
    "%s/%s: budget %d (QCSA's factors), %d gated Top1 candidates, %d kept (%d reference-positive); "
    "per sequence %s",
    policy, descriptor, budget, selection.n_candidates, len(kept), int(kept["reference_positive"].sum()),
    kept["seq"].value_counts().reindex(top1.sequences, fill_value=0).to_dict(),
)  # fmt: skip
if selection.short:
    log.warning("only %d candidates for a budget of %d: all of them are kept", selection.n_candidates, budget)
selection.factor_set.save(snakemake.output[0])
