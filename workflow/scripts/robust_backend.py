"""Every back end of the robust-back-end study on one policy's factors: a run file per back end, one row per
(descriptor, seq)."""

from qcsa.admission.factors import FactorSet
from qcsa.config import DiagnosticsConfig, PgoConfig, RobustBackendsConfig, validate_subset
from qcsa.io.sequence import read_keyframes
from qcsa.pgo.robust_backends import evaluate_backend, write_run
from qcsa.rule_inputs import keyed

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
keyframes = {seq: read_keyframes(path) for seq, path in keyed(inputs.keyframes, params.sequences).items()}
factor_sets = {d: FactorSet.load(path) for d, path in keyed(inputs.factors, params.descriptors).items()}
pgo, diagnostics = PgoConfig.model_validate(params.pgo), validate_subset(DiagnosticsConfig, params.diagnostics)
settings = validate_subset(RobustBackendsConfig, params.robust_backends)
for backend, path in keyed(snakemake.output, params.backends).items():
    log.info("%s on %s", backend, snakemake.wildcards.policy)
    write_run(evaluate_backend(backend, factor_sets, keyframes, pgo, settings, diagnostics), path)
