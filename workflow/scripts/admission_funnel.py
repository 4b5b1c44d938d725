"""The admission funnel (table + figure) of QCSA, Top1+G-ICP and SeqSLAM per family, and of the MapClosures policies,
checked against their factor files."""

from qcsa.admission.factors import FactorSet, SequenceInputs
from qcsa.admission.proposals import read_proposals
from qcsa.admission.qcsa import SegmentSettings
from qcsa.calibration import FoldCalibration
from qcsa.config import DiagnosticsConfig, GateConfig, LabelsConfig, QcsaConfig, validate_subset
from qcsa.diagnostics.funnel import FunnelSettings, descriptor_funnels, funnel_table, map_closures_funnel_files
from qcsa.report.funnel import funnel_caption, plot_funnel, write_funnel
from qcsa.rule_inputs import keyed

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
qcsa, labels = validate_subset(QcsaConfig, params.qcsa), validate_subset(LabelsConfig, params.labels)
settings = FunnelSettings(
    SegmentSettings(qcsa.directions, tuple(qcsa.horizon), qcsa.representatives), qcsa.delta, qcsa.suppression_frames,
    GateConfig.model_validate(params.gate), labels.cluster_size_m, labels.overlap_min_pairs, labels.overlap_max_gap,
    labels.loop_max_distance_m, labels.loop_max_rotation_deg,
    validate_subset(DiagnosticsConfig, params.diagnostics).near_miss_m,
)  # fmt: skip
descriptors, sequences = params.descriptors, params.sequences
folds, scores, gate = (keyed(paths, descriptors, sequences) for paths in (inputs.folds, inputs.scores, inputs.gate))
factors = keyed(inputs.factors, params.policies, descriptors)
proposals = keyed(inputs.proposals, params.proposal_policies, descriptors)
rows = []
for d in descriptors:
    rows += descriptor_funnels(
        SequenceInputs.load_all(sequences, keyframes=inputs.keyframes, labels=inputs.labels,
                                scores=[scores[d, s] for s in sequences], gate=[gate[d, s] for s in sequences]),
        [FoldCalibration.load(folds[d, s]) for s in sequences],
        {p: read_proposals(proposals[p, d]) for p in params.proposal_policies},
        {p: FactorSet.load(factors[p, d]) for p in params.policies},
        settings,
        source=d,
    )
    log.info("%s: funnel recomputed and checked against the factor files of %s", d, params.policies)
rows += map_closures_funnel_files(  # the MapClosures policies, from their closures files
    params.map_closures_policies, sequences, closures=inputs.closures, keyframes=inputs.keyframes,
    labels=inputs.labels, gate=inputs.map_closures_gate, factors=inputs.map_closures_factors, settings=settings,
    exclusion=params.exclusion,
)  # fmt: skip
table = funnel_table(rows)
log.info("\n%s", table.to_string(index=False))
caption = funnel_caption(params.dataset, qcsa.delta, settings.near_miss_m, bool(params.map_closures_policies))
write_funnel(table, snakemake.output.tex, snakemake.output.csv, caption)
plot_funnel(table, snakemake.output.figure)
