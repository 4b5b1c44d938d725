"""Pose graphs of one policy for every descriptor and evaluation sequence, and the metrics of its factors."""

import pandas as pd
from script_logging import log_to_rule_log

from qcsa.admission.evaluation import (
    optimise_sequence,
    pooled_metrics,
    sequence_metrics,
    trajectory_rows,
    write_metrics,
    write_trajectories,
)
from qcsa.admission.factors import FactorSet
from qcsa.config import LabelsConfig, PgoConfig
from qcsa.io import planar_poses, read_keyframes
from qcsa.labels import ReferenceLabels

log = log_to_rule_log(snakemake)
inputs, params, output = snakemake.input, snakemake.params, snakemake.output
policy = snakemake.wildcards.policy
labels_config = LabelsConfig.model_validate(params.labels)
pgo_config = PgoConfig.model_validate(params.pgo)
keyframes = [read_keyframes(path) for path in inputs.keyframes]
labels = [ReferenceLabels.load(path) for path in inputs.labels]
for d, descriptor in enumerate(params.descriptors):
    factor_set = FactorSet.load(inputs.factors[d])
    trajectories, entries, counts, checks = [], {}, [], []
    for i, seq in enumerate(params.sequences):
        reference, odometry = planar_poses(keyframes[i], "ref"), planar_poses(keyframes[i], "odo")
        factors = factor_set.of(seq)
        result = optimise_sequence(factors, odometry, reference, pgo_config)
        seq_counts, seq_check, entries[seq] = sequence_metrics(
            factors,
            factor_set.counter(seq),
            labels[i],
            reference,
            result,
            max_error_m=labels_config.loop_max_distance_m,
            max_error_deg=labels_config.loop_max_rotation_deg,
        )
        counts.append(seq_counts)
        checks.append(seq_check)
        trajectories.append(trajectory_rows(seq, result.poses))
        log.info(
            "%s/%s: %d factors, TP %d, FP %d, ATE %.3f m, %d evaluations%s",
            descriptor, seq, seq_counts.n_factors, seq_counts.tp, seq_counts.fp, entries[seq]["ate_m"],
            result.evaluations, " (budget exhausted)" if result.budget_exhausted else "",
        )  # fmt: skip
    pooled = pooled_metrics(counts, checks, [entry["ate_m"] for entry in entries.values()])
    log.info("%s pooled: %s", descriptor, pooled)
    write_trajectories(pd.concat(trajectories, ignore_index=True), output.trajectories[d])
    metrics = {"policy": policy, "descriptor": descriptor, "sequences": entries, "pooled": pooled}
    write_metrics(metrics, output.metrics[d])
