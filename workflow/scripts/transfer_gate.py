"""The G-ICP gate of one transfer evaluation and family: QCSA's cross-sequence requests through the cache."""

import sys

from qcsa.admission.proposals import read_proposals
from qcsa.config import GateConfig
from qcsa.gate.table import write_gate_table
from qcsa.transfer.gate import transfer_gate

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
config = GateConfig.model_validate(params.gate)
run = transfer_gate(
    read_proposals(inputs.proposals), inputs.query_scans, inputs.database_scans, params.cache_dir, config,
    num_threads=snakemake.threads,
)  # fmt: skip
log.info(
    "gate counter: requested %d, newly registered %d, reused %d, stale dropped %d, cache size %d",
    run.n_requested, run.n_registered, run.n_reused, run.n_stale, run.cache_size,
)  # fmt: skip
if run.cache_problem:  # on the console too: the run works, but a later one registers every pair again
    print(f"WARNING {snakemake.rule}[{', '.join(snakemake.wildcards)}]: {run.cache_problem}", file=sys.__stderr__)
write_gate_table(run.table, snakemake.output[0])
