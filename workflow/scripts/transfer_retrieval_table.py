"""Retrieval on the transfer anchors (LaTeX + CSV): R@1, R@M, true-place rank and rank-1 offset per family."""

import pandas as pd

from qcsa.report.transfer_retrieval import (
    anchor_retrieval,
    transfer_retrieval_caption,
    transfer_retrieval_rows,
    write_transfer_retrieval,
)
from qcsa.scores.storage import ScoreFile
from qcsa.transfer.anchors import TransferAnchors

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
params = snakemake.params
anchors = {path: TransferAnchors.load(path) for path in snakemake.input.anchors}
parts = [
    anchor_retrieval(ScoreFile.load(scores), anchors[anchor_path])
    for scores, anchor_path in zip(snakemake.input.scores, params.anchor_of_scores, strict=True)
]
rows = transfer_retrieval_rows(parts, params.top_m)
with pd.option_context("display.width", 200, "display.max_columns", None):
    log.info("\n%s", rows.to_string(index=False))
caption = transfer_retrieval_caption(params.dataset, len(params.pairs), params.top_m, params.positive_max_m)
write_transfer_retrieval(rows, snakemake.output.tex, snakemake.output.csv, caption)
