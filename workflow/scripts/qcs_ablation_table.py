"""Table V (LaTeX + CSV): the LLR ablation stages and QCSA, pooled over descriptors."""

import pandas as pd

from qcsa.config import LlrTestConfig, QcsaConfig, validate_subset
from qcsa.metrics.record import by_policy, read_metrics
from qcsa.report.ablation import ablation_caption, ablation_rows, write_ablation

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
params = snakemake.params
rows = ablation_rows(by_policy([read_metrics(path) for path in [*snakemake.input.stages, *snakemake.input.qcsa]]))
with pd.option_context("display.width", 200, "display.max_columns", None):
    log.info("\n%s", rows.to_string(index=False))
tests, qcsa = LlrTestConfig.model_validate(params.llr_tests), validate_subset(QcsaConfig, params.qcsa)
caption = ablation_caption(len(params.descriptors), tests, qcsa.delta)
write_ablation(rows, snakemake.output.tex, snakemake.output.csv, caption=caption)
