"""Table I (LaTeX + CSV): loop-factor admission and PGO outcome per descriptor, aggregate and odometry only."""

import itertools

import pandas as pd
from script_logging import log_to_rule_log

from qcsa.admission.evaluation import read_metrics
from qcsa.report.lib_sparse import POLICY_BLOCKS, lib_sparse_rows, write_lib_sparse

log = log_to_rule_log(snakemake)
params = snakemake.params
# Inputs are expanded with the policy outermost, then the descriptor.
metrics = {
    key: read_metrics(path)
    for key, path in zip(itertools.product(params.policies, params.descriptors), snakemake.input.metrics, strict=True)
}
rows = lib_sparse_rows(metrics, read_metrics(snakemake.input.odometry))
with pd.option_context("display.width", 200, "display.max_columns", None):
    log.info("\n%s", rows.to_string(index=False))
gate, labels = params.gate, params.labels
tolerance = f"{labels['loop_max_distance_m']:g}\\,m or {labels['loop_max_rotation_deg']:g}$^\\circ$"
blocks = [POLICY_BLOCKS[policy] for policy in params.policies]
write_lib_sparse(
    rows,
    blocks,
    params.descriptors,
    snakemake.output.tex,
    snakemake.output.csv,
    caption=(
        "Loop-factor admission and downstream SE(2) PGO outcome on the evaluation sequences. "
        "Edges: inserted loop factors; P, R, FA/1k over 0.25\\,m motion-cluster pairs (repeated factors on one "
        "cluster pair count once); ATE: XY RMSE, mean/worst over sequences, metres. "
        "W.meas.: share of the reference-positive factors whose G-ICP measurement is off the reference "
        f"relative pose by the reference-loop tolerance ({tolerance}) or more. "
        f"Gate: fitness $\\geq$ {gate['fitness_min']:g}, inlier RMSE $\\leq$ {gate['rmse_max_m']:g}\\,m "
        f"(voxel {gate['voxel_m']:g}\\,m, correspondences within {gate['max_correspondence_m']:g}\\,m)."
    ),
)
