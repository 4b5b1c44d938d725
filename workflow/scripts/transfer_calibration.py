"""The library calibration the fixed transfer carries over: one descriptor's LLR maps and hard-negative query
maxima fitted on every evaluation sequence of the library (``calibration/<descriptor>/h<a>-<b>/all.npz``)."""

import numpy as np

from qcsa.calibration import calibrate_all, calibration_sequence, fold_summary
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
rng = np.random.default_rng(llr_tests.seed)  # drawn in the LOSO job's order: the folds' generic-null samples
sequences, samples = [], {}
for seq, score_path, labels_path in zip(params.sequences, inputs.scores, inputs.labels, strict=True):
    sequence, samples[seq] = calibration_sequence(
        seq, ScoreFile.load(score_path), ReferenceLabels.load(labels_path), directions=qcsa.directions,
        horizon=horizon, labels_config=labels_config, generic_null_max_samples=llr_tests.generic_null_max_samples,
        rng=rng,
    )  # fmt: skip
    sequences.append(sequence)
calibration = calibrate_all(
    sequences, samples, horizon=horizon, clip=tuple(qcsa.llr_clip), grid_points=qcsa.kde_grid_points,
    min_samples=qcsa.kde_min_samples, min_bandwidth_fraction=qcsa.kde_min_bandwidth_fraction,
)  # fmt: skip
for warning in calibration.warnings:
    log.warning("%s", warning)
log.info("%s", fold_summary(calibration, llr_tests.pair_quantile_gamma))
calibration.save(snakemake.output[0])
