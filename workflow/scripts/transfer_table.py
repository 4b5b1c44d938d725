"""Table VI (LaTeX + CSV): fixed-transfer overlap admission, per family and aggregated, and MapClosures' rows."""

import pandas as pd

from qcsa.config import (
    GateConfig,
    LlrTestConfig,
    MapClosuresConfig,
    QcsaConfig,
    TransferEvaluationConfig,
    validate_subset,
)  # fmt: skip
from qcsa.report.helipr_fixed import helipr_caption, helipr_rows, write_helipr
from qcsa.transfer.evaluation import read_outcome

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
params = snakemake.params
family, total = helipr_rows([read_outcome(path) for path in snakemake.input])
with pd.option_context("display.width", 200, "display.max_columns", None):
    log.info("\n%s", total.to_string(index=False))
qcsa = validate_subset(QcsaConfig, params.qcsa)
caption = helipr_caption(
    dataset=params.dataset, pairs=params.pairs, n_descriptors=len(params.descriptors), delta=qcsa.delta,
    horizon=qcsa.horizon, segment_steps=TransferEvaluationConfig.model_validate(params.evaluation).segment_steps,
    tests=LlrTestConfig.model_validate(params.llr_tests), gate=GateConfig.model_validate(params.gate),
    map_closures=MapClosuresConfig.model_validate(params.map_closures),
)  # fmt: skip
write_helipr(family, total, snakemake.output.tex, snakemake.output.csv, caption)
