"""SeqSLAM proposals of one descriptor: per query of every evaluation sequence, its best sequence match."""

import pandas as pd

from qcsa.admission.proposals import write_proposals
from qcsa.admission.seqslam import seqslam_proposals
from qcsa.config import SeqSlamConfig
from qcsa.scores import ScoreFile

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
descriptor = snakemake.wildcards.descriptor
config = SeqSlamConfig.model_validate(snakemake.params.seqslam)
log.info(
    "d_s %d, contrast window R %d, velocities [%g, %g], uniqueness window %d",
    config.sequence_length, config.contrast_window, config.v_min, config.v_max, config.uniqueness_window,
)  # fmt: skip
tables = []
for seq, path in zip(snakemake.params.sequences, snakemake.input.scores, strict=True):
    score_file = ScoreFile.load(path)
    if (score_file.descriptor, score_file.query_seq) != (descriptor, seq):
        raise ValueError(f"{path}: holds {score_file.descriptor}/{score_file.query_seq}, expected {descriptor}/{seq}")
    tables.append(seqslam_proposals(score_file, config))
    log.info("%s: %d matches from %d keyframes", seq, len(tables[-1]), len(score_file.topm_idx))
write_proposals(pd.concat(tables, ignore_index=True), snakemake.output[0])
