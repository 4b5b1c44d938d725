"""The dataset table (LaTeX + CSV) over the evaluation sequences."""

import json

import pandas as pd
from script_logging import log_to_rule_log

from qcsa.io import read_keyframes
from qcsa.labels import ReferenceLabels
from qcsa.report.dataset import DATASET_COLUMNS, dataset_summary, sequence_statistics
from qcsa.report.tables import write_table
from qcsa.scores import RetrievalQuality

log = log_to_rule_log(snakemake)
inputs = snakemake.input
rows = pd.DataFrame(
    [
        sequence_statistics(
            seq,
            read_keyframes(inputs.keyframes[i]),
            ReferenceLabels.load(inputs.labels[i]),
            RetrievalQuality(**json.loads(open(inputs.aliasing[i]).read())),
        )
        for i, seq in enumerate(snakemake.params.sequences)
    ]
)
summary = dataset_summary(rows)
log.info("\n%s", pd.concat([rows, summary]).to_string(index=False))
write_table(
    rows,
    DATASET_COLUMNS,
    snakemake.output.tex,
    snakemake.output.csv,
    caption=(
        f"Evaluation sequences of the {snakemake.params.dataset.replace('_', ' ')} dataset. "
        "Odom.\\ ATE is the odometry-only XY RMSE against the reference (All: mean over sequences; "
        "Odom.\\ max: worst error); SC far top-1 is the share of queries with a true revisit whose "
        "ScanContext top-1 lies on a wrong place more than 5\\,m away (All: pooled)."
    ),
    label="tab:dataset",
    footer_rows=summary,
)
