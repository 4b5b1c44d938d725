"""Top1 proposals of one descriptor: per query of every evaluation sequence, its rank-1 candidate."""

import pandas as pd

from qcsa.admission.proposals import write_proposals
from qcsa.admission.top1 import top1_proposals
from qcsa.scores.storage import ScoreFile

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
descriptor = snakemake.wildcards.descriptor
tables = []
for seq, path in zip(snakemake.params.sequences, snakemake.input.scores):
    score_file = ScoreFile.load(path)
    if (score_file.descriptor, score_file.query_seq) != (descriptor, seq):
        raise ValueError(f"{path}: holds {score_file.descriptor}/{score_file.query_seq}, expected {descriptor}/{seq}")
    tables.append(top1_proposals(score_file))
    log.info("%s: %d proposals from %d keyframes", seq, len(tables[-1]), len(score_file.topm_idx))
write_proposals(pd.concat(tables, ignore_index=True), snakemake.output[0])
