"""The dataset table (LaTeX + CSV) over the evaluation sequences."""

import pandas as pd
from script_logging import log_to_rule_log

from qcsa.io import planar_poses, read_keyframes
from qcsa.labels import ReferenceLabels
from qcsa.report.dataset import DATASET_COLUMNS, dataset_summary, sequence_statistics
from qcsa.report.tables import write_table
from qcsa.scores import ScoreFile, retrieval_quality

log = log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
rows = []
for i, seq in enumerate(params.sequences):
    keyframes = read_keyframes(inputs.keyframes[i])
    score_file = ScoreFile.load(inputs.scores[i])
    aliasing = retrieval_quality(
        planar_poses(keyframes, "ref")[:, :2],
        score_file.topm_idx[:, 0],
        score_file.exclusion,
        params.aliasing["revisit_radius_m"],
        params.aliasing["wrong_far_m"],
    )
    rows.append(sequence_statistics(seq, keyframes, ReferenceLabels.load(inputs.labels[i]), aliasing))
rows = pd.DataFrame(rows)
summary = dataset_summary(rows)
log.info("\n%s", pd.concat([rows, summary]).to_string(index=False))
write_table(
    rows,
    DATASET_COLUMNS,
    snakemake.output.tex,
    snakemake.output.csv,
    caption=(
        f"Evaluation sequences of the {params.dataset.replace('_', ' ')} dataset. "
        "Odom.\\ ATE is the odometry-only XY RMSE against the reference (All: mean over sequences; "
        "Odom.\\ max: worst error); far top-1 is the share of queries with a true revisit "
        f"(a keyframe within {params.aliasing['revisit_radius_m']:g}\\,m beyond the exclusion) whose "
        f"{params.aliasing['descriptor'].replace('_', ' ')} top-1 lies on a wrong place more than "
        f"{params.aliasing['wrong_far_m']:g}\\,m away (All: pooled)."
    ),
    label="tab:dataset",
    footer_rows=summary,
)
