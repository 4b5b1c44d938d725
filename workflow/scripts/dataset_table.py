"""The dataset table (LaTeX + CSV) over the evaluation sequences."""

import pandas as pd

from qcsa.config import AliasingConfig
from qcsa.io.sequence import planar_poses, read_keyframes
from qcsa.labels import ReferenceLabels
from qcsa.report.dataset import (
    dataset_caption,
    dataset_columns,
    dataset_summary,
    dropped_scans,
    sequence_statistics,
    skipped_scans,
)
from qcsa.report.tables import write_table
from qcsa.scores.retrieval import retrieval_quality
from qcsa.scores.storage import ScoreFile

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
aliasing = AliasingConfig.model_validate(params.aliasing)
rows = []
for seq, keyframes_path, scores_path, labels_path in zip(
    params.sequences, inputs.keyframes, inputs.scores, inputs.labels, strict=True
):
    keyframes, score_file = read_keyframes(keyframes_path), ScoreFile.load(scores_path)
    quality = retrieval_quality(planar_poses(keyframes, "ref")[:, :2], score_file.topm_idx[:, 0], score_file.exclusion,
                                aliasing.revisit_radius_m, aliasing.wrong_far_m)  # fmt: skip
    labels = ReferenceLabels.load(labels_path)
    rows.append(sequence_statistics(seq, keyframes, labels, quality, skipped_scans(keyframes_path),
                                    dropped_scans(keyframes_path)))  # fmt: skip
rows = pd.DataFrame(rows)
summary = dataset_summary(rows)
log.info("\n%s", pd.concat([rows, summary]).to_string(index=False))
skipped, dropped = (bool((rows[f"{kind}_scans"] > 0).any()) for kind in ("skipped", "dropped"))  # LaTeX only then
caption = dataset_caption(params.dataset, aliasing, skipped, dropped)
write_table(rows, dataset_columns(rows), snakemake.output.tex, snakemake.output.csv, caption, "tab:dataset", summary)
