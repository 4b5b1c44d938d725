"""The retrieval table (LaTeX + CSV): top-1 quality and cost per descriptor and sequence."""

import json
from pathlib import Path

import pandas as pd

from qcsa.config import AliasingConfig, RetrievalConfig, validate_subset
from qcsa.io.sequence import planar_poses, read_keyframes
from qcsa.report.retrieval import RETRIEVAL_COLUMNS, retrieval_caption, retrieval_row, retrieval_summary
from qcsa.report.tables import write_table
from qcsa.rule_inputs import keyed
from qcsa.scores.storage import ScoreFile

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
retrieval, aliasing = RetrievalConfig.model_validate(params.retrieval), validate_subset(AliasingConfig, params.aliasing)
keyframes = keyed(inputs.keyframes, params.sequences)
positions = {seq: planar_poses(read_keyframes(path), "ref")[:, :2] for seq, path in keyframes.items()}
scores, score_timing, extract_timing = (
    keyed(paths, params.descriptors, params.sequences)
    for paths in (inputs.scores, inputs.score_timing, inputs.extract_timing)
)
rows, weights = [], {}
for (descriptor, seq), path in scores.items():
    extract = json.loads(Path(extract_timing[descriptor, seq]).read_text())
    if extract.get("weights"):
        weights.setdefault(descriptor, extract["weights"])
    score_file = ScoreFile.load(path)
    if (score_file.descriptor, score_file.query_seq) != (descriptor, seq):
        raise ValueError(f"{path}: holds {score_file.descriptor}/{score_file.query_seq}, expected {descriptor}/{seq}")
    score_s = json.loads(Path(score_timing[descriptor, seq]).read_text())["score_matrix_s"]
    rows.append(retrieval_row(score_file, positions[seq], extract["extract_ms_per_scan"], score_s,
                              aliasing.revisit_radius_m, aliasing.wrong_far_m))  # fmt: skip
rows = pd.DataFrame(rows)
summary = retrieval_summary(rows)
for table in (rows, summary):  # the CSV names the checkpoint of every learned row (empty for handcrafted ones)
    table["weights"] = table["descriptor"].map(weights).fillna("")
log.info("\n%s", pd.concat([rows, summary]).to_string(index=False))
caption = retrieval_caption(retrieval.exclusion_frames, aliasing.revisit_radius_m, aliasing.wrong_far_m, weights)
write_table(rows, RETRIEVAL_COLUMNS, snakemake.output.tex, snakemake.output.csv, caption, "tab:retrieval", summary)
