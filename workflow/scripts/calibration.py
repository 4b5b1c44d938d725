"""LOSO calibration of one descriptor at one horizon: a fold file per evaluation sequence."""

import numpy as np

from qcsa.calibration import calibrate_fold, calibration_sequence, fold_summary
from qcsa.config import LabelsConfig, LlrTestConfig, QcsaConfig, validate_subset
from qcsa.labels import ReferenceLabels
from qcsa.scores import ScoreFile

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
    sequence, samples[seq] = calibration_sequence(
        seq, ScoreFile.load(score_path), ReferenceLabels.load(labels_path), directions=qcsa.directions,
        horizon=horizon, labels_config=labels_config, generic_null_max_samples=llr_tests.generic_null_max_samples,
        rng=rng,
    )  # fmt: skip
    sequences.append(sequence)
    classes = [int((sequence.classes == c).sum()) for c in (0, 1, 2)]
    scores = [len(sample) for sample in samples[seq]]
    log.info("%s: f+/f_HN/generic scores %s, path classes HN/ambiguous/overlap %s", seq, scores, classes)
for seq, path in zip(params.sequences, snakemake.output, strict=True):
    fold = calibrate_fold(
        seq, [s for s in sequences if s.name != seq], samples, horizon=horizon, clip=tuple(qcsa.llr_clip),
        grid_points=qcsa.kde_grid_points, min_samples=qcsa.kde_min_samples,
        min_bandwidth_fraction=qcsa.kde_min_bandwidth_fraction,
    )  # fmt: skip
    for warning in fold.warnings:
        log.warning("fold %s: %s", seq, warning)
    log.info("%s", fold_summary(fold, llr_tests.pair_quantile_gamma))
    fold.save(path)
