"""The retrieval table (LaTeX + CSV): top-1 quality and cost per descriptor and sequence."""

import itertools
import json
from pathlib import Path

import pandas as pd
from script_logging import log_to_rule_log

from qcsa.io import planar_poses, read_keyframes
from qcsa.report.retrieval import RETRIEVAL_COLUMNS, retrieval_row, retrieval_summary
from qcsa.report.tables import escape_latex, write_table
from qcsa.scores import ScoreFile

log = log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
positions = {
    seq: planar_poses(read_keyframes(path), "ref")[:, :2] for seq, path in zip(params.sequences, inputs.keyframes)
}
rows, weights = [], {}
# Inputs are expanded with the descriptor outermost, then the sequence.
for i, (descriptor, seq) in enumerate(itertools.product(params.descriptors, params.sequences)):
    extract = json.loads(Path(inputs.extract_timing[i]).read_text())
    if extract.get("weights"):
        weights.setdefault(descriptor, extract["weights"])
    score = json.loads(Path(inputs.score_timing[i]).read_text())
    score_file = ScoreFile.load(inputs.scores[i])
    if (score_file.descriptor, score_file.query_seq) != (descriptor, seq):
        held = f"{score_file.descriptor}/{score_file.query_seq}"
        raise ValueError(f"{inputs.scores[i]}: holds {held}, expected {descriptor}/{seq}")
    rows.append(
        retrieval_row(
            score_file,
            positions[seq],
            extract["extract_ms_per_scan"],
            score["score_matrix_s"],
            params.revisit_radius_m,
            params.wrong_far_m,
        )
    )
rows = pd.DataFrame(rows)
summary = retrieval_summary(rows)
log.info("\n%s", pd.concat([rows, summary]).to_string(index=False))
write_table(
    rows,
    RETRIEVAL_COLUMNS,
    snakemake.output.tex,
    snakemake.output.csv,
    caption=(
        "Top-1 retrieval per descriptor and sequence over the queries with a true revisit (an older "
        f"keyframe beyond the {params.exclusion}-frame exclusion within {params.revisit_radius_m:g}\\,m). "
        f"Far top-1: share of those queries whose top-1 lies more than {params.wrong_far_m:g}\\,m away. "
        "Extract: descriptor time per scan; Scores: time of the full score matrix "
        "(All: rates pooled over queries, mean extraction time, total score time)."
        + "".join(f" Weights of {escape_latex(d)}: {escape_latex(w)}." for d, w in weights.items())
    ),
    label="tab:retrieval",
    footer_rows=summary,
)
