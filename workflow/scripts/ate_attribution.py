"""ATE attribution of one policy: per descriptor, one CSV row per evaluation sequence."""

from qcsa.admission.factors import FactorSet
from qcsa.config import DiagnosticsConfig, LabelsConfig, PgoConfig
from qcsa.diagnostics.ate_attribution import attribute_ate, write_attribution
from qcsa.io.sequence import planar_poses, read_keyframes
from qcsa.rule_inputs import keyed

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
configs = {
    "pgo": PgoConfig.model_validate(params.pgo),
    "diagnostics": DiagnosticsConfig.model_validate(params.diagnostics),
    "labels": LabelsConfig.model_validate(params.labels),
}
keyframes = {seq: read_keyframes(path) for seq, path in keyed(inputs.keyframes, params.sequences).items()}
poses = {seq: (planar_poses(table, "odo"), planar_poses(table, "ref")) for seq, table in keyframes.items()}
factors, outputs = (keyed(paths, params.descriptors) for paths in (inputs.factors, snakemake.output))
for descriptor in params.descriptors:
    factor_set = FactorSet.load(factors[descriptor])
    records = [attribute_ate(seq, factor_set.of(seq), *poses[seq], **configs) for seq in params.sequences]
    for r in records:
        log.info(
            "%s/%s: %d factors, %d harmful, ATE %.3f m, minus worst %s, harmful removed %.3f, converged %.3f%s",
            descriptor, r.seq, r.harm.n_factors, r.harm.n_harmful, r.ate_all_m,
            {k: round(ate, 3) for k, ate in r.ate_minus_m.items()}, r.ate_harmful_removed_m, r.ate_converged_m,
            " (cap hit)" if r.budget_exhausted else "",
        )  # fmt: skip
    write_attribution(records, outputs[descriptor])
