"""MapClosures' two Table VI policies on every transfer evaluation: counts (qcsa.transfer.map_closures)."""

from qcsa.admission.proposals import read_proposals
from qcsa.config import GateConfig
from qcsa.gate.table import read_gate_table
from qcsa.io.sequence import read_keyframes
from qcsa.rule_inputs import keyed
from qcsa.transfer.anchors import TransferAnchors
from qcsa.transfer.evaluation import write_outcome
from qcsa.transfer.map_closures import CrossSessionClosures, evaluation_placements, map_closures_outcomes

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
gate_config, pairs = GateConfig.model_validate(params.gate), [tuple(pair) for pair in params.pairs]
files = {name: keyed(getattr(inputs, name), pairs) for name in ("closures", "anchors", "proposals", "gate")}
sequences = keyed(inputs.keyframes, params.sequences)
for (query, database), output in keyed(snakemake.output, pairs).items():
    key = query, database
    closures, anchors = CrossSessionClosures.load(files["closures"][key]), TransferAnchors.load(files["anchors"][key])
    placements = evaluation_placements(
        closures, read_keyframes(sequences[query]), read_keyframes(sequences[database]), anchors, params.top_m
    )
    outcomes = map_closures_outcomes(
        placements, anchors, closures.inlier_threshold, read_proposals(files["proposals"][key]),
        read_gate_table(files["gate"][key]), gate_config,
    )  # fmt: skip
    for name, outcome in outcomes.items():
        counts, hard = outcome.counts, outcome.hard_negatives
        log.info("%s__%s: %s: acc %d, TP %d, FP %d, HN %d/%d", query, database, name, counts.accepted, counts.tp,
                 counts.fp, hard.n_accepted, hard.n_hard_negative)  # fmt: skip
    write_outcome(outcomes, output, descriptor=params.family, query_seq=query, database_seq=database)
