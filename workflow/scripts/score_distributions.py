"""Score distributions of one descriptor: reference loops vs hard negatives, pooled over the sequences."""

from qcsa.labels import ReferenceLabels
from qcsa.report.retrieval import plot_score_distributions, score_samples
from qcsa.scores.storage import ScoreFile

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
samples = [
    score_samples(ScoreFile.load(scores), ReferenceLabels.load(labels), params.min_cluster_gap)
    for scores, labels in zip(inputs.scores, inputs.labels)
]
for seq, sample in zip(params.sequences, samples):
    log.info("%s: %s", seq, {key: len(values) for key, values in sample.items()})
plot_score_distributions(snakemake.wildcards.descriptor, samples, snakemake.output[0])
