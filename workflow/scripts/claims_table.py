"""The claims table (LaTeX + CSV): the paper's Sec. V claims tested on this run's table CSVs."""

import pandas as pd

from qcsa.config import QcsaConfig
from qcsa.report.claims import (
    CLAIMS,
    FINDINGS,
    claim_rows,
    claims_caption,
    grouped_by_table,
    map_closures_findings,
    read_table_csvs,
    robust_backend_findings,
    write_claims,
)  # fmt: skip

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
params = snakemake.params
qcsa = QcsaConfig.model_validate(params.qcsa)
# Inputs are named after the tables (qcsa.report.claims.TABLE_SOURCES); tables not built are absent.
tables = read_table_csvs(snakemake.input)
log.info("tables: %s", ", ".join(tables))
rows = claim_rows(tables, grouped_by_table(CLAIMS + FINDINGS + robust_backend_findings() + map_closures_findings()))
with pd.option_context("display.width", 250, "display.max_columns", None, "display.max_colwidth", 60):
    log.info("\n%s", rows.to_string(index=False))
write_claims(
    rows,
    snakemake.output.tex,
    snakemake.output.csv,
    caption=claims_caption(params.dataset, qcsa.delta, qcsa.horizon, params.descriptors, params.sequences),
)
