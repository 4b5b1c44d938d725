"""SeqSLAM proposals of one descriptor: the matches score_matrix found on every evaluation sequence, in one table."""

import pandas as pd

from qcsa.admission.proposals import read_proposals, write_proposals

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
tables = []
for seq, path in zip(snakemake.params.sequences, snakemake.input.matches, strict=True):
    table = read_proposals(path)
    if set(table["seq"]) - {seq}:
        raise ValueError(f"{path}: holds proposals of {sorted(set(table['seq']))}, expected {seq}")
    tables.append(table)
    log.info("%s: %d matches", seq, len(table))
write_proposals(pd.concat(tables, ignore_index=True), snakemake.output[0])
