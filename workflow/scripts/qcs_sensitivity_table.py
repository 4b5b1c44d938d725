"""Table III (LaTeX + CSV) and the delta-sweep figure from the QCSA variants' metrics."""

import pandas as pd

from qcsa.metrics.record import read_metrics
from qcsa.report.sensitivity import plot_delta_sweep, sensitivity_caption, sensitivity_rows, write_sensitivity

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
params = snakemake.params
records = {(r.policy, r.descriptor): r for r in map(read_metrics, snakemake.input.metrics)}
variants = [
    (param, value, policy, [records[policy, d] for d in params.descriptors])
    for param, value, policy in params.rows
]
rows = sensitivity_rows(variants)
with pd.option_context("display.width", 200, "display.max_columns", None):
    log.info("\n%s", rows.to_string(index=False))
caption = sensitivity_caption(len(params.descriptors))
write_sensitivity(rows, snakemake.output.tex, snakemake.output.csv, caption=caption)
plot_delta_sweep(rows, read_metrics(snakemake.input.odometry).pooled.ate_max_m, snakemake.output.figure)
