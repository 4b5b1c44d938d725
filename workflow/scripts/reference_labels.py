"""Reference labels of one sequence (paper Sec. IV-B)."""

from qcsa.config import LabelsConfig
from qcsa.io.sequence import read_keyframes
from qcsa.labels import labels_from_keyframes

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
labels = labels_from_keyframes(
    read_keyframes(snakemake.input.keyframes), LabelsConfig.model_validate(snakemake.params.labels)
)
log.info(
    "%d keyframes, %d clusters, %d reference loop pairs, %d positive cluster pairs, %d segments",
    labels.n_keyframes,
    labels.n_clusters,
    len(labels.loop_pairs),
    len(labels.positive_cluster_pairs),
    labels.n_segments,
)
labels.save(snakemake.output[0])
