"""The robust-back-end table (LaTeX + CSV) and its figure: policy x back end, pooled over families and sequences."""

import pandas as pd

from qcsa.config import RobustBackendsConfig, validate_subset
from qcsa.metrics.record import read_metrics
from qcsa.pgo.robust_backends import read_run
from qcsa.report.robust_backends import (
    COLUMNS,
    plot_robust_backends_ate_max,
    robust_backend_rows,
    robust_backends_caption,
)
from qcsa.report.tables import write_table
from qcsa.rule_inputs import keyed

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
params, output = snakemake.params, snakemake.output
parameters = validate_subset(RobustBackendsConfig, params.robust_backends).model_dump()
runs = {key: read_run(path) for key, path in keyed(snakemake.input.runs, params.policies, params.backends).items()}
rows, footer = robust_backend_rows(runs, read_metrics(snakemake.input.odometry).pooled)
with pd.option_context("display.width", 250, "display.max_columns", None):
    log.info("\n%s", pd.concat([rows, footer]).drop(columns=["policy_label", "backend_label"]).to_string(index=False))
caption = robust_backends_caption(
    params.dataset, len(params.descriptors), len(params.sequences), parameters, bool(params.map_closures_policies)
)
write_table(rows, COLUMNS, output.tex, output.csv, caption=caption, label="tab:robust_backends", footer_rows=footer)
plot_robust_backends_ate_max(rows, footer, output.figure)
