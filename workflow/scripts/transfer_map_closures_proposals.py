"""MapClosures' accepted anchor pairs of one transfer evaluation as gate requests (qcsa.transfer.map_closures)."""

from qcsa.admission.proposals import write_proposals
from qcsa.io.sequence import read_keyframes
from qcsa.transfer.anchors import TransferAnchors
from qcsa.transfer.map_closures import CrossSessionClosures, evaluation_placements, gate_requests

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
inputs = snakemake.input
closures, anchors = CrossSessionClosures.load(inputs.closures), TransferAnchors.load(inputs.anchors)
query_keyframes = read_keyframes(inputs.query_keyframes)
placements = evaluation_placements(
    closures, query_keyframes, read_keyframes(inputs.database_keyframes), anchors, snakemake.params.top_m
)
requests = gate_requests(placements, anchors, closures.inlier_threshold, closures.query_seq, len(query_keyframes))
log.info("%d of %d query anchors retrieve a database anchor, %d gate requests", int(placements.retrieved[:, 0].sum()),
         len(anchors.query_anchors), len(requests))  # fmt: skip
write_proposals(requests, snakemake.output[0])
