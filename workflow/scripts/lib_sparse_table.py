"""Table I (LaTeX + CSV): loop-factor admission and PGO outcome per descriptor, aggregate and odometry only."""

import pandas as pd

from qcsa.config import DiagnosticsConfig, GateConfig, LabelsConfig, validate_subset
from qcsa.metrics.record import read_metrics
from qcsa.report.lib_sparse import lib_sparse_caption, lib_sparse_rows, policy_block, write_lib_sparse

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
params = snakemake.params
rows = lib_sparse_rows([read_metrics(path) for path in snakemake.input.metrics], read_metrics(snakemake.input.odometry))
with pd.option_context("display.width", 200, "display.max_columns", None):
    log.info("\n%s", rows.to_string(index=False))
write_lib_sparse(
    rows,
    [policy_block(policy) for policy in params.policies],
    params.descriptors,
    snakemake.output.tex,
    snakemake.output.csv,
    caption=lib_sparse_caption(
        GateConfig.model_validate(params.gate),
        LabelsConfig.model_validate(params.labels),
        validate_subset(DiagnosticsConfig, params.diagnostics),
    ),
)
