"""Query and database anchors of one fixed-transfer evaluation and the labels of every anchor pair."""

from qcsa.config import AnchorConfig
from qcsa.transfer.anchors import sequence_anchors

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
anchors = sequence_anchors(
    snakemake.input.query, snakemake.input.database, AnchorConfig.model_validate(snakemake.params.anchors)
)
log.info(
    "%d query anchors, %d database anchors, %d positive and %d hard-negative anchor pairs",
    len(anchors.query_anchors),
    len(anchors.database_anchors),
    anchors.positive.sum(),
    anchors.hard_negative.sum(),
)
anchors.save(snakemake.output[0])
