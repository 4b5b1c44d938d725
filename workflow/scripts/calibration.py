"""LOSO calibration of one descriptor at one horizon: a fold file per evaluation sequence."""

import numpy as np

from qcsa.calibration import (
    CalibrationSequence,
    calibrate_fold,
    generic_null_samples,
    likelihood_samples,
    path_classes,
)
from qcsa.config import LabelsConfig, LlrTestConfig, QcsaConfig, validate_subset
from qcsa.labels import ReferenceLabels
from qcsa.scores import ScoreFile
from qcsa.segments import segment_paths

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
qcsa = validate_subset(QcsaConfig, params.qcsa)
llr_tests = LlrTestConfig.model_validate(params.llr_tests)
labels_config = LabelsConfig.model_validate(params.labels)
horizon = tuple(qcsa.horizon)
rng = np.random.default_rng(llr_tests.seed)
sequences, samples = [], {}
for seq, score_path, labels_path in zip(params.sequences, inputs.scores, inputs.labels, strict=True):
    score_file, labels = ScoreFile.load(score_path), ReferenceLabels.load(labels_path)
    positive, hard_negative = likelihood_samples(score_file, labels, labels_config.hard_negative_min_cluster_gap)
    generic = generic_null_samples(score_file, labels, llr_tests.generic_null_max_samples, rng)
    samples[seq] = (positive, hard_negative, generic)
    paths = segment_paths(score_file.topm_idx, qcsa.directions, horizon, score_file.exclusion)
    classes = path_classes(
        paths, labels, min_pairs=labels_config.overlap_min_pairs, max_gap=labels_config.overlap_max_gap
    )
    sequences.append(CalibrationSequence(seq, score_file, labels, paths, classes))
    log.info(
        "%s: %d f+ scores, %d f_HN scores, %d generic null scores, path classes HN/ambiguous/overlap %s",
        seq, len(positive), len(hard_negative), len(generic),
        [int((classes == c).sum()) for c in (0, 1, 2)],
    )  # fmt: skip
for seq, path in zip(params.sequences, snakemake.output, strict=True):
    fold = calibrate_fold(
        seq,
        [s for s in sequences if s.name != seq],
        samples,
        horizon=horizon,
        clip=tuple(qcsa.llr_clip),
        grid_points=qcsa.kde_grid_points,
        min_samples=qcsa.kde_min_samples,
        min_bandwidth_fraction=qcsa.kde_min_bandwidth_fraction,
    )
    for warning in fold.warnings:
        log.warning("fold %s: %s", seq, warning)
    maxima = fold.query_maxima
    log.info(
        "fold %s: n_cal %d hard-negative query maxima (median %.3f, 70th percentile %.3f), "
        "%d pair statistics, pair boundary(gamma %.2f) = %.3f",
        seq, len(maxima), np.median(maxima) if len(maxima) else np.nan,
        np.quantile(maxima, 0.7) if len(maxima) else np.nan, len(fold.pair_statistics),
        llr_tests.pair_quantile_gamma, fold.pair_boundary(llr_tests.pair_quantile_gamma),
    )  # fmt: skip
    fold.save(path)
