"""Top1+G-ICP loop factors of one descriptor over all evaluation sequences, with the gate on or off."""

import pandas as pd
from script_logging import log_to_rule_log

from qcsa.admission.factors import FactorSet, factor_rows, join_gate_results, query_groups
from qcsa.admission.proposals import read_proposals
from qcsa.admission.top1 import top1_selection
from qcsa.config import GateConfig
from qcsa.gate import read_gate_table
from qcsa.io import planar_poses, read_keyframes
from qcsa.labels import ReferenceLabels
from qcsa.scores import ScoreFile

log = log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
config = GateConfig.model_validate(params.gate)
proposals = read_proposals(inputs.proposals)
factors, counters = [], []
for i, seq in enumerate(params.sequences):
    reference = planar_poses(read_keyframes(inputs.keyframes[i]), "ref")
    labels = ReferenceLabels.load(inputs.labels[i])
    gated = join_gate_results(proposals[proposals["seq"] == seq], read_gate_table(inputs.gate[i]), config)
    inserted, n_gate_evaluations = top1_selection(gated, gate=params.gate_on)
    factors.append(factor_rows(inserted, reference, labels))
    n_query_groups = query_groups(ScoreFile.load(inputs.scores[i]))
    counters.append({"seq": seq, "n_query_groups": n_query_groups, "n_gate_evaluations": n_gate_evaluations})
    log.info(
        "%s: %d query groups, %d gate evaluations, %d passed, %d factors (%d reference-positive)",
        seq, n_query_groups, n_gate_evaluations, int(gated["passed"].sum()), len(inserted),
        int(factors[-1]["reference_positive"].sum()),
    )  # fmt: skip
FactorSet(pd.concat(factors, ignore_index=True), pd.DataFrame(counters)).save(snakemake.output[0])
