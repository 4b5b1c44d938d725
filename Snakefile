# QCSA experiment pipeline: `snakemake -j2 all` regenerates every table of the paper.
#
# Outputs (all under results/<dataset>/ unless noted):
#   sequences/<seq>/{keyframes.parquet,scans/}   standard sequence format
#   labels/<seq>.npz                             reference loops, clusters, segments
#   descriptors/<descriptor>/<seq>.npy           one descriptor per keyframe
#   scores/<descriptor>/<seq>.npz                score matrix, top-M candidates, yaw estimates
#   calibration/<descriptor>/h<a>-<b>/fold-<seq>.npz  LOSO LLR maps and hard-negative maxima per horizon
#   proposals/<policy>/<descriptor>.parquet      pairs a policy wants verified by the gate
#   gate/<descriptor>/<seq>.parquet              G-ICP result of every proposed pair (registered once:
#                                                gate_cache/ keeps registrations across runs)
#   factors/<policy>/<descriptor>.parquet        inserted loop factors with measurements
#   pgo/<policy>/<descriptor>.parquet            optimised SE(2) poses; metrics/<policy>/<descriptor>.json
#   llr_stages/<stage>/<descriptor>.json         pair-level LLR ablation stages (Table V)
#   map_closures/closures/<seq>.npz              MapClosures' local maps and closures; its policies' files carry
#                                                the pseudo-family map_closures (factors/map_closures/map_closures...)
#   tables/*.csv, figures/*                      tidy tables and figures
#   <paper_tables_dir>/*.tex                     the paper's tables (tracked)
# Logs: logs/<dataset>/<rule>/<wildcards>.log; timings: results/<dataset>/benchmarks/.

from snakemake.utils import min_version

min_version("9.0")


configfile: os.path.join(workflow.basedir, "config", "config.yaml")


# `snakemake --report results/<dataset>/report.html` after `all` (make report): the figures and table CSVs
# marked with report() in the rule files, grouped by paper table and descriptor.
report: "report/workflow.rst"


# Shared paths, helpers and policy lists first, then one file per stage in pipeline order.
include: "workflow/rules/common.smk"
include: "workflow/rules/inputs.smk"
include: "workflow/rules/data.smk"
include: "workflow/rules/labels.smk"
include: "workflow/rules/descriptors.smk"
include: "workflow/rules/calibration.smk"
include: "workflow/rules/admission.smk"
include: "workflow/rules/map_closures.smk"
include: "workflow/rules/gate.smk"
include: "workflow/rules/pgo.smk"
include: "workflow/rules/tables.smk"
include: "workflow/rules/runtime.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/ate_attribution.smk"
include: "workflow/rules/admission_diagnostics.smk"
include: "workflow/rules/robust_backends.smk"


# Table VI, the fixed transfer to the bridge world (`transfer: null` skips it).
if TRANSFER_STUDY:

    include: "workflow/rules/transfer_data.smk"
    include: "workflow/rules/transfer.smk"


include: "workflow/rules/claims.smk"
# Outside `all`: the worlds study (snakemake -j2 worlds) and the shipped checkpoints weights/<family>.pt
# (snakemake -j2 train_weights).
include: "workflow/rules/worlds.smk"
include: "workflow/rules/train_weights.smk"


rule all:
    default_target: True
    input:
        rules.dataset_table.output,
        rules.dataset_figures.output,
        rules.retrieval_table.output,
        expand(rules.score_distributions.output[0], descriptor=DESCRIPTORS),
        rules.lib_sparse_table.output,
        rules.icp_dependence_table.output,
        expand(rules.trajectory_figures.output, policy=PLAN.lib_sparse_policies),
        expand(rules.llr_figure.output[0], descriptor=DESCRIPTORS),
        rules.qcs_sensitivity_table.output,
        rules.qcs_ablation_table.output,
        rules.same_budget.output,
        rules.runtime_table.output,
        rules.claims_table.output,
        rules.ate_attribution_table.output,
        rules.calibration_validity.output,
        rules.admission_funnel.output,
        rules.robust_backends_table.output,
        rules.map_closures_table.output,
        *([rules.helipr_fixed_table.output, rules.transfer_retrieval_table.output] if TRANSFER_STUDY else []),


localrules:
    all,
