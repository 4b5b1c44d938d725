"""The ATE-attribution table (LaTeX + CSV): per policy and family the worst sequence and what decides it."""

import pandas as pd

from qcsa.config import DiagnosticsConfig, PgoConfig
from qcsa.diagnostics.ate_attribution import read_attribution
from qcsa.metrics.record import read_metrics
from qcsa.report.ate_attribution import ate_attribution_caption, ate_attribution_columns, ate_attribution_rows
from qcsa.report.tables import write_table
from qcsa.rule_inputs import keyed

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
params = snakemake.params
diagnostics = DiagnosticsConfig.model_validate(params.diagnostics)
pgo = PgoConfig.model_validate(params.pgo)
paths = keyed(snakemake.input.runs, params.policies, params.descriptors)
runs = {key: read_attribution(path, diagnostics.removal_counts) for key, path in paths.items()}
rows, pooled = ate_attribution_rows(runs, diagnostics.removal_counts)
with pd.option_context("display.width", 200, "display.max_columns", None):
    log.info("\n%s", pd.concat([rows, pooled]).drop(columns="worst_factors").to_string(index=False))
caption = ate_attribution_caption(
    rows,
    dataset=params.dataset,
    odometry_ate_max_m=read_metrics(snakemake.input.odometry).pooled.ate_max_m,
    max_evaluations=pgo.max_evaluations,
    converged_max_evaluations=diagnostics.converged_max_evaluations,
    harmful_error_m=diagnostics.harmful_error_m,
    harmful_error_deg=diagnostics.harmful_error_deg,
)
columns = ate_attribution_columns(diagnostics.removal_counts)
out = snakemake.output
write_table(rows, columns, out.tex, out.csv, caption=caption, label="tab:ate_attribution", footer_rows=pooled)
