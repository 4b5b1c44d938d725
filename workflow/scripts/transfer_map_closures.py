"""MapClosures across one transfer evaluation: both sequences' local maps, the database's added first, and the
closures from a query map to a database map (qcsa.transfer.map_closures)."""

from qcsa.admission.map_closures import default_python
from qcsa.config import MapClosuresConfig
from qcsa.io.scans import open_scans
from qcsa.io.sequence import read_keyframes
from qcsa.transfer.map_closures import cross_session_closures

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
inputs, wildcards = snakemake.input, snakemake.wildcards
config = MapClosuresConfig.model_validate(snakemake.params.map_closures)
log.info("MapClosures in %s", default_python())
result = cross_session_closures(
    wildcards.query, wildcards.database,
    (read_keyframes(inputs.query_keyframes), open_scans(inputs.query_scans)),
    (read_keyframes(inputs.database_keyframes), open_scans(inputs.database_scans)), config,
)  # fmt: skip
log.info(
    "%d query maps, %d database maps, %d cross-session candidates (%d above %d inliers); %.0f ms maps, %.0f ms "
    "closures",
    len(result.query_start), len(result.database_start), len(result.inliers),
    int((result.inliers > config.inlier_threshold).sum()), config.inlier_threshold, result.integration_ms,
    result.closure_ms,
)  # fmt: skip
result.save(snakemake.output[0])
