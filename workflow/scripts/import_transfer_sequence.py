"""Import one recorded transfer sequence (Table VI) into the standard format: a keyframe every
anchors.trajectory_spacing_m of travel, one scan each. The reference trajectory serves as the odometry (Table VI
builds no pose graph), so odo_* equals ref_* and the keyframes follow the reference path."""

from pathlib import Path

from qcsa.config import AnchorConfig, KeyframeConfig, validate_subset
from qcsa.io.registry import open_reader
from qcsa.io.sources import import_real_sequence, parse_transfer_source, reference_odometry

from script_logging import log_to_rule_log

# An SO(3) rotation is at most 180 degrees, so this threshold never fires: keyframes by distance alone.
NO_ROTATION_KEYFRAMES_DEG = 360.0

log = log_to_rule_log(snakemake)
params = snakemake.params
tseq = snakemake.wildcards.tseq
source = parse_transfer_source(params.source)
spacing_m = validate_subset(AnchorConfig, {"trajectory_spacing_m": params.trajectory_spacing_m}).trajectory_spacing_m
reader = open_reader(source, tseq, reference_odometry(open_reader(source, tseq, None)))
keyframes = KeyframeConfig(min_translation_m=spacing_m, min_rotation_deg=NO_ROTATION_KEYFRAMES_DEG)
summary = import_real_sequence(reader, Path(snakemake.output.keyframes).parent, keyframes, min_keyframes=1)
log.info(
    "%s: %d scans, %d dropped outside the reference time range, %d keyframes every %.2f m",
    reader.source, summary["scans"], summary["dropped"], summary["keyframes"], spacing_m,
)
