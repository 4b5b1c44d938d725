"""Per sequence: reference, odometry-only and optimised trajectories of one policy, one panel per descriptor."""

from qcsa.admission.factors import FactorSet
from qcsa.config import LabelsConfig
from qcsa.descriptors.registry import descriptor_label
from qcsa.diagnostics.ate_attribution import worst_factor_order
from qcsa.io.sequence import planar_poses, read_keyframes
from qcsa.metrics.trajectory import ate_xy_rmse
from qcsa.pgo.trajectories import read_trajectories
from qcsa.report.trajectories import WORST_FACTORS_MARKED, TrajectoryPanel, plot_sequence_trajectories

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
labels_config = LabelsConfig.model_validate(params.labels)
odometry = read_trajectories(inputs.odometry)
estimates = [read_trajectories(path) for path in inputs.trajectories]
factor_sets = [FactorSet.load(path) for path in inputs.factors]
for seq, keyframes_path, figure in zip(params.sequences, inputs.keyframes, snakemake.output, strict=True):
    reference_xy = planar_poses(read_keyframes(keyframes_path), "ref")[:, :2]
    panels = []
    for descriptor, estimate, factor_set in zip(params.descriptors, estimates, factor_sets, strict=True):
        factors = factor_set.of(seq)
        panels.append(
            TrajectoryPanel(
                title=f"{snakemake.wildcards.policy}, {descriptor_label(descriptor)}",
                estimate_xy=estimate[seq][:, :2],
                factor_pairs=factors[["q", "t"]].to_numpy(),
                false_factor=~factors["reference_positive"].to_numpy(),
                factor_error_m=factors["error_m"].to_numpy(),
                worst_factors=worst_factor_order(factors, labels_config)[:WORST_FACTORS_MARKED],
                ate_m=ate_xy_rmse(reference_xy, estimate[seq][:, :2]),
            )
        )
    odometry_xy = odometry[seq][:, :2]
    plot_sequence_trajectories(seq, reference_xy, odometry_xy, ate_xy_rmse(reference_xy, odometry_xy), panels, figure)
    log.info("%s: %s", seq, figure)
