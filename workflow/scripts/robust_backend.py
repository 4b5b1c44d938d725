"""One back end of the robust-back-end study on one policy's factors: a run file, one row per (descriptor, seq)."""

from qcsa.admission.factors import FactorSet
from qcsa.config import DiagnosticsConfig, PgoConfig, RobustBackendsConfig, validate_subset
from qcsa.io.sequence import read_keyframes
from qcsa.robust_backends import evaluate_backend, write_run
from qcsa.rule_inputs import keyed

from script_logging import log_to_rule_log

log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
keyframes = {seq: read_keyframes(path) for seq, path in keyed(inputs.keyframes, params.sequences).items()}
factor_sets = {d: FactorSet.load(path) for d, path in keyed(inputs.factors, params.descriptors).items()}
run = evaluate_backend(
    snakemake.wildcards.backend,
    factor_sets,
    keyframes,
    PgoConfig.model_validate(params.pgo),
    validate_subset(RobustBackendsConfig, params.robust_backends),
    validate_subset(DiagnosticsConfig, params.diagnostics),
)
write_run(run, snakemake.output[0])
