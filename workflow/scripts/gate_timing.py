"""The gate cost sample of the runtime table: the pairs Top1 or QCSA proposes on the timed sequence (all, or a
uniform sample of runtime.gate_sample_pairs), registered afresh in one thread, per descriptor
(qcsa.diagnostics.runtime.time_gate_requests), and so are MapClosures' closures' pairs (descriptor
params.map_closures_family)."""
# ruff: noqa: E402 (the thread variables are set before numpy is imported)

import os

for variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[variable] = "1"

from pathlib import Path

from qcsa.admission.proposals import read_proposals
from qcsa.config import GateConfig, RuntimeConfig, validate_subset
from qcsa.diagnostics.runtime import aliasing_heavy_sequence, time_gate_requests, write_gate_timing
from qcsa.io.files import read_csv
from qcsa.io.sequence import load_sequence
from qcsa.rule_inputs import keyed

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
runtime, gate = validate_subset(RuntimeConfig, params.runtime), GateConfig.model_validate(params.gate)
timed = aliasing_heavy_sequence(read_csv(inputs.dataset, "dataset table CSV"), params.sequences, runtime.sequence)
scans = load_sequence(Path(keyed(inputs.keyframes, params.sequences)[timed.name]).parent).scans
top1, qcsa = keyed(inputs.top1_proposals, params.descriptors), keyed(inputs.qcsa_proposals, params.descriptors)
tables = {}
for descriptor in params.descriptors:
    proposals = [read_proposals(top1[descriptor]), read_proposals(qcsa[descriptor])]
    tables[descriptor] = time_gate_requests(scans, proposals, timed.name, gate, runtime.gate_sample_pairs)
    log.info("%s/%s: %d pairs, mean %.1f ms", descriptor, timed.name, len(tables[descriptor]),
             tables[descriptor]["gate_ms"].mean())  # fmt: skip
family, closures = params.map_closures_family, [read_proposals(inputs.map_closures_proposals)]
tables[family] = time_gate_requests(scans, closures, timed.name, gate, runtime.gate_sample_pairs)
log.info("%s/%s: %d pairs", family, timed.name, len(tables[family]))
write_gate_timing(tables, timed.name, snakemake.output[0])
