"""Calibration validity (table + figure): held-out hard-negative trigger rates of every LOSO fold at every delta."""

import pandas as pd

from qcsa.calibration import FoldCalibration
from qcsa.config import LabelsConfig, QcsaConfig, SweepsConfig, validate_subset
from qcsa.diagnostics.calibration_validity import BAND_LEVEL, held_out_rows, validity_table
from qcsa.labels import ReferenceLabels
from qcsa.report.calibration_validity import plot_calibration_validity, write_calibration_validity
from qcsa.report.tables import escape_latex
from qcsa.rule_inputs import keyed
from qcsa.scores.storage import ScoreFile

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
qcsa, labels_config = validate_subset(QcsaConfig, params.qcsa), validate_subset(LabelsConfig, params.labels)
deltas = sorted({qcsa.delta, *validate_subset(SweepsConfig, params.sweeps).delta})
descriptors, sequences = params.descriptors, params.sequences
scores, folds = keyed(inputs.scores, descriptors, sequences), keyed(inputs.folds, descriptors, sequences)
labels = dict(zip(sequences, map(ReferenceLabels.load, inputs.labels), strict=True))
fold_rows = []
for d in descriptors:
    for s in sequences:
        fold_rows += held_out_rows(
            ScoreFile.load(scores[d, s]), labels[s], FoldCalibration.load(folds[d, s]), deltas,
            directions=qcsa.directions, min_pairs=labels_config.overlap_min_pairs,
            max_gap=labels_config.overlap_max_gap,
        )  # fmt: skip
table = validity_table(pd.DataFrame(fold_rows))
with pd.option_context("display.width", 250, "display.max_columns", None, "display.max_rows", None):
    log.info("\n%s", table.to_string(index=False))
caption = (
    f"Calibration validity on {escape_latex(params.dataset)} (LOSO, horizon [{qcsa.horizon[0]}, {qcsa.horizon[1]}]): "
    "share of held-out queries whose candidate paths are all clear hard negatives that trigger ($Z_q \\ge a_\\delta$), "
    f"pooled over the folds, against the nominal $\\delta$, with the central {100 * BAND_LEVEL:.0f}\\% band of the "
    "Beta-Binomial trigger count under exchangeability (folds convolved as independent); $n_{\\mathrm{HN}}$ such "
    "queries per family. Pos. trig.: share of queries with a reference-positive candidate path that trigger."
)
write_calibration_validity(table, qcsa.delta, snakemake.output.tex, snakemake.output.csv, caption)
plot_calibration_validity(table, snakemake.output.figure)
