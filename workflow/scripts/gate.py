"""The G-ICP gate of one (descriptor, sequence): register the union of all proposals through the cache."""

import signal
import sys
from pathlib import Path

from qcsa.admission.proposals import read_proposals
from qcsa.config import GateConfig
from qcsa.gate.cache import cache_key, gate_requests, run_gate, scans_digest
from qcsa.gate.table import write_gate_table
from qcsa.io.sequence import load_sequence

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)


def interrupted(signum, frame):
    raise KeyboardInterrupt  # Snakemake stops jobs with SIGTERM: run_gate keeps the registrations done so far


signal.signal(signal.SIGTERM, interrupted)
wildcards, params = snakemake.wildcards, snakemake.params
config = GateConfig.model_validate(params.gate)
sequence = load_sequence(Path(snakemake.input.keyframes).parent)
proposals = [read_proposals(path) for path in snakemake.input.proposals]
pairs, init_yaw = gate_requests(proposals, wildcards.seq)
cache = (
    None if params.cache_dir is None
    else Path(params.cache_dir) / f"{cache_key(scans_digest(snakemake.input.scans), config)}.parquet"
)  # fmt: skip
log.info(
    "%d unique pairs proposed by %d policies; %s voxel %g m, correspondence %g m, %d iterations; cache %s",
    len(pairs), len(proposals), config.backend, config.voxel_m, config.max_correspondence_m,
    config.max_iterations, cache,
)  # fmt: skip
run = run_gate(cache, sequence.scans, pairs, init_yaw, config, num_threads=snakemake.threads)
log.info(
    "gate counter: requested %d, newly registered %d, reused %d, stale dropped %d, cache size %d",
    run.n_requested, run.n_registered, run.n_reused, run.n_stale, run.cache_size,
)  # fmt: skip
if len(run.table):
    runtime = run.table["runtime_ms"]
    log.info("G-ICP per pair: median %.1f ms, p95 %.1f ms", runtime.median(), runtime.quantile(0.95))
if run.cache_problem:  # on the console too: the run works, but a later one registers every pair again
    print(f"WARNING {snakemake.rule}[{', '.join(snakemake.wildcards)}]: {run.cache_problem}", file=sys.__stderr__)
write_gate_table(run.table, snakemake.output[0])
