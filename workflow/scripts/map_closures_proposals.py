"""MapClosures' closures above its inlier threshold on every evaluation sequence, as the proposal table the gate
registers for map_closures_gicp (qcsa.admission.map_closures_factors)."""

from qcsa.admission.map_closures import MapClosuresResult
from qcsa.admission.map_closures_factors import proposals_of
from qcsa.admission.proposals import write_proposals

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
results = [MapClosuresResult.load(path) for path in snakemake.input.closures]
proposals = proposals_of(results)
log.info("%d closures on %d sequences", len(proposals), len(results))
write_proposals(proposals, snakemake.output[0])
