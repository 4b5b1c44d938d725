"""Import one real-data sequence into the standard format: keyframes on its odometry, one scan each."""

from pathlib import Path

from qcsa.config import KeyframeConfig
from qcsa.io.registry import open_reader
from qcsa.io.sources import import_real_sequence, parse_source
from qcsa.io.trajectory import read_trajectory

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
params = snakemake.params
odometry = read_trajectory(snakemake.input.odometry, params.odometry_format)
reader = open_reader(parse_source(params.source), snakemake.wildcards.seq, odometry)
keyframe_config = KeyframeConfig.model_validate(params.keyframes)
summary = import_real_sequence(reader, Path(snakemake.output.keyframes).parent, keyframe_config, params.min_keyframes)
log.info(
    "%s: %d scans, %d dropped outside the reference/odometry time range, %d keyframes",
    reader.source, summary["scans"], summary["dropped"], summary["keyframes"],
)
