"""QCSA proposals of one descriptor and horizon: representatives of the best segments that reach a_delta
at the loosest configured delta (any smaller delta selects a subset of them)."""

from types import SimpleNamespace

import pandas as pd
from script_logging import log_to_rule_log

from qcsa.admission.proposals import PROPOSAL_COLUMNS, write_proposals
from qcsa.admission.qcsa import representative_table
from qcsa.calibration import FoldCalibration
from qcsa.scores import ScoreFile

log = log_to_rule_log(snakemake)
params = snakemake.params
qcsa = SimpleNamespace(**params.qcsa)  # the keys this rule reads, validated with the config
tables = []
for seq, score_path, fold_path in zip(params.sequences, snakemake.input.scores, snakemake.input.folds, strict=True):
    fold = FoldCalibration.load(fold_path)
    if fold.test_seq != seq:
        raise ValueError(f"{fold_path}: fold of {fold.test_seq}, expected {seq}")
    reps = representative_table(
        ScoreFile.load(score_path),
        fold.hard_negative_llr,
        directions=qcsa.directions,
        horizon=tuple(params.horizon),
        roles=qcsa.representatives,
    )
    boundary = fold.query_boundary(params.loosest_delta)
    proposed = reps[reps["z"] >= boundary]
    tables.append(proposed[list(PROPOSAL_COLUMNS)])
    log.info(
        "%s: %d queries with a segment, %d reach a_delta %.3f of delta %g: %d representative pairs",
        seq, reps["segment_id"].nunique(), proposed["segment_id"].nunique(), boundary, params.loosest_delta,
        len(proposed),
    )  # fmt: skip
write_proposals(pd.concat(tables, ignore_index=True), snakemake.output[0])
