"""The LOSO likelihoods and LLR maps of one descriptor at the main horizon."""

from qcsa.calibration import FoldCalibration
from qcsa.report.llr import plot_llr_maps

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
folds = [FoldCalibration.load(path) for path in snakemake.input]
plot_llr_maps(snakemake.wildcards.descriptor, folds, snakemake.output[0])
log.info("%d folds drawn", len(folds))
