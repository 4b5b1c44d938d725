"""Table IV (LaTeX + CSV) and the ATE-max bar figure: sparse policies at QCSA's factor budget."""

import pandas as pd

from qcsa.config import DiagnosticsConfig, validate_subset
from qcsa.metrics.record import read_metrics
from qcsa.report.lib_sparse import lib_sparse_rows
from qcsa.report.same_budget import (
    SAME_BUDGET_COLUMNS,
    budget_shortfalls,
    descriptor_budgets,
    plot_same_budget_ate_max,
    same_budget_caption,
    same_budget_rows,
)
from qcsa.report.tables import write_table

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
params = snakemake.params
records = [read_metrics(path) for path in snakemake.input.metrics]
descriptor_rows = lib_sparse_rows(records, read_metrics(snakemake.input.odometry))
budgets = descriptor_budgets(descriptor_rows)
shortfalls = budget_shortfalls(descriptor_rows, params.policies)
for shortfall in shortfalls:
    log.warning("%s", shortfall)
rows = same_budget_rows(descriptor_rows, params.policies)
with pd.option_context("display.width", 200, "display.max_columns", None):
    log.info("budgets %s\n%s", budgets, rows.to_string(index=False))
write_table(
    rows.iloc[:1],
    SAME_BUDGET_COLUMNS,
    snakemake.output.tex,
    snakemake.output.csv,
    caption=same_budget_caption(
        budgets, shortfalls, params.delta, validate_subset(DiagnosticsConfig, params.diagnostics)
    ),
    label="tab:same_budget",
    footer_rows=rows.iloc[1:],
)
plot_same_budget_ate_max(rows, descriptor_rows, snakemake.output.figure)
