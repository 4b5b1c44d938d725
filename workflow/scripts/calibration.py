"""LOSO calibration of one descriptor: a fold file per evaluation sequence at every horizon, and the
calibration fitted on all of them at the main horizon (the one Table VI carries over)."""

import sys
from itertools import product

import numpy as np

from qcsa.calibration import calibrate_loso, fold_summary, no_evidence_summary
from qcsa.config import LabelsConfig, LlrTestConfig, QcsaConfig, validate_subset
from qcsa.labels import ReferenceLabels
from qcsa.scores.storage import ScoreFile

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
qcsa = validate_subset(QcsaConfig, params.qcsa)
llr_tests = LlrTestConfig.model_validate(params.llr_tests)
data = {
    seq: (ScoreFile.load(score_path), ReferenceLabels.load(labels_path))
    for seq, score_path, labels_path in zip(params.sequences, inputs.scores, inputs.labels, strict=True)
}
folds, library = calibrate_loso(
    data, {name: tuple(horizon) for name, horizon in params.horizons.items()}, directions=qcsa.directions,
    labels_config=LabelsConfig.model_validate(params.labels),
    generic_null_max_samples=llr_tests.generic_null_max_samples, rng=np.random.default_rng(llr_tests.seed),
    clip=tuple(qcsa.llr_clip), grid_points=qcsa.kde_grid_points, min_samples=qcsa.kde_min_samples,
    min_bandwidth_fraction=qcsa.kde_min_bandwidth_fraction,
)  # fmt: skip
outputs = dict(zip(product(params.horizons, params.sequences), snakemake.output.folds, strict=True))
for key, path in outputs.items():
    for warning in folds[key].warnings:
        log.warning("%s fold %s: %s", key[0], key[1], warning)
    log.info("%s %s", key[0], fold_summary(folds[key], llr_tests.pair_quantile_gamma))
    folds[key].save(path)
main = library[params.main_horizon]
for warning in main.warnings:
    log.warning("%s all sequences: %s", params.main_horizon, warning)
log.info("%s %s", params.main_horizon, fold_summary(main, llr_tests.pair_quantile_gamma))
main.save(snakemake.output.library)
summary = no_evidence_summary({f"{h} fold {seq}": folds[h, seq].warnings for h, seq in outputs})
if summary:  # on the console too: the tables of such a run hold no QCSA factor
    print(f"WARNING calibration[{snakemake.wildcards.descriptor}]: {summary}", file=sys.__stderr__, flush=True)
