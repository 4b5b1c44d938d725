"""The MapClosures table (LaTeX + CSV): QCSA and Top1+G-ICP aggregated over the families beside MapClosures'
policies, and odometry only (qcsa.report.map_closures)."""

import pandas as pd

from qcsa.config import DiagnosticsConfig, GateConfig, validate_subset
from qcsa.diagnostics.ate_attribution import read_attribution
from qcsa.metrics.record import read_metrics
from qcsa.report.map_closures import map_closures_caption, map_closures_rows, write_map_closures_table

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
params = snakemake.params
diagnostics = validate_subset(DiagnosticsConfig, params.diagnostics)
# input.metrics and input.ate_attribution: one file per (policy, family) in the same order (params.runs).
records, attributions = {policy: [] for policy in params.policies}, {policy: [] for policy in params.policies}
for (policy, _), metrics, attribution in zip(
    params.runs, snakemake.input.metrics, snakemake.input.ate_attribution, strict=True
):
    records[policy].append(read_metrics(metrics))
    attributions[policy].append(read_attribution(attribution, diagnostics.removal_counts))
rows, footer = map_closures_rows(records, attributions, read_metrics(snakemake.input.odometry))
with pd.option_context("display.width", 250, "display.max_columns", None):
    log.info("\n%s", pd.concat([rows, footer]).to_string(index=False))
caption = map_closures_caption(
    params.dataset,
    len(params.descriptors),
    len(params.sequences),
    params.map_closures,
    GateConfig.model_validate(params.gate),
    diagnostics,
)
write_map_closures_table(rows, footer, snakemake.output.tex, snakemake.output.csv, caption)
