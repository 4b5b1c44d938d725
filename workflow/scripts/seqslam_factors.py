"""SeqSLAM loop factors of one descriptor: gate-passing matches ranked by SeqSLAM score, cut to QCSA's budget."""

import pandas as pd
from script_logging import log_to_rule_log

from qcsa.admission.factors import FactorSet, factor_rows, join_gate_results, query_groups
from qcsa.admission.proposals import read_proposals
from qcsa.admission.same_budget import factor_budget, seqslam_cut
from qcsa.config import GateConfig
from qcsa.gate import read_gate_table
from qcsa.io import planar_poses, read_keyframes
from qcsa.labels import ReferenceLabels
from qcsa.scores import ScoreFile

log = log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
config = GateConfig.model_validate(params.gate)
proposals = read_proposals(inputs.proposals)
passed, counters = [], []
for i, seq in enumerate(params.sequences):
    reference = planar_poses(read_keyframes(inputs.keyframes[i]), "ref")
    labels = ReferenceLabels.load(inputs.labels[i])
    gated = join_gate_results(proposals[proposals["seq"] == seq], read_gate_table(inputs.gate[i]), config)
    passed.append(factor_rows(gated[gated["passed"]].reset_index(drop=True), reference, labels))
    n_query_groups = query_groups(ScoreFile.load(inputs.scores[i]))
    counters.append({"seq": seq, "n_query_groups": n_query_groups, "n_gate_evaluations": len(gated)})
    log.info(
        "%s: %d query groups, %d matches gated, %d passed (%d reference-positive)",
        seq, n_query_groups, len(gated), len(passed[-1]), int(passed[-1]["reference_positive"].sum()),
    )  # fmt: skip
budget = factor_budget(FactorSet.load(inputs.qcsa))
selection = seqslam_cut(FactorSet(pd.concat(passed, ignore_index=True), pd.DataFrame(counters)), budget)
kept = selection.factor_set.factors
log.info(
    "budget %d (QCSA's factors): %d of %d passing matches kept (%d reference-positive)",
    budget, len(kept), selection.n_candidates, int(kept["reference_positive"].sum()),
)  # fmt: skip
if selection.short:
    log.warning("only %d passing matches for a budget of %d: all of them are kept", selection.n_candidates, budget)
selection.factor_set.save(snakemake.output[0])
