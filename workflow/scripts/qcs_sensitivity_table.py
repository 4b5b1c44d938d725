"""Table III (LaTeX + CSV) and the delta-sweep figure from the QCSA variants' metrics."""

import pandas as pd
from script_logging import log_to_rule_log

from qcsa.admission.evaluation import read_metrics
from qcsa.report.sensitivity import plot_delta_sweep, sensitivity_rows, write_sensitivity

log = log_to_rule_log(snakemake)
params = snakemake.params
descriptors = params.descriptors
paths = iter(snakemake.input.metrics)
variants = [
    (param, value, policy, [(d, read_metrics(next(paths))) for d in descriptors]) for param, value, policy in params.rows
]
rows = sensitivity_rows(variants)
with pd.option_context("display.width", 200, "display.max_columns", None):
    log.info("\n%s", rows.to_string(index=False))
write_sensitivity(
    rows,
    snakemake.output.tex,
    snakemake.output.csv,
    caption=(
        "Operating-point sensitivity of QCSA: rows vary one parameter at a time around the main setting "
        f"and aggregate the {len(descriptors)} descriptor families as Table~\\ref{{tab:lib_sparse}}'s aggregate row; "
        "ATE is mean/worst-sequence XY RMSE, metres."
    ),
)
plot_delta_sweep(rows, read_metrics(snakemake.input.odometry)["pooled"]["ate_max_m"], snakemake.output.figure)
