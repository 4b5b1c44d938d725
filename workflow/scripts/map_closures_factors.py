"""The loop factors of one MapClosures policy over every evaluation sequence: its own closures (map_closures) or
those the shared G-ICP gate passes, with the gate's measurement (map_closures_gicp)."""

from qcsa.admission.map_closures import MapClosuresResult
from qcsa.admission.map_closures_factors import map_closures_factor_set
from qcsa.config import GateConfig
from qcsa.gate.table import read_gate_table
from qcsa.io.sequence import read_keyframes
from qcsa.labels import ReferenceLabels

from script_logging import log_to_rule_log

log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
# Every list is in params.sequences order.
results = [MapClosuresResult.load(path) for path in inputs.closures]
if [result.seq for result in results] != list(params.sequences):
    raise ValueError(f"closures of {[result.seq for result in results]}, expected {params.sequences}")
gate = [read_gate_table(path) for path in inputs.gate] if params.gate_on else None
factors = map_closures_factor_set(
    results,
    [read_keyframes(path) for path in inputs.keyframes],
    [ReferenceLabels.load(path) for path in inputs.labels],
    params.exclusion,
    gate,
    GateConfig.model_validate(params.gate),
)
factors.save(snakemake.output[0])
