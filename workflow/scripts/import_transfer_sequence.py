"""Import one recorded transfer sequence (Table VI) into the standard format: a keyframe every
anchors.trajectory_spacing_m of travel, one scan each. The reference trajectory serves as the odometry (Table VI
builds no pose graph), so odo_* equals ref_* and the keyframes follow the reference path."""

import sys
from pathlib import Path

from qcsa.config import AnchorConfig, KeyframeConfig, validate_subset
from qcsa.io.keyframes import select_keyframes
from qcsa.io.registry import open_reader
from qcsa.io.sources import import_real_sequence, parse_transfer_source, reference_odometry, skipped_summary
from qcsa.transfer.anchors import require_transfer_keyframes

from script_logging import log_to_rule_log

# An SO(3) rotation is at most 180 degrees, so this threshold never fires: keyframes by distance alone.
NO_ROTATION_KEYFRAMES_DEG = 360.0

log = log_to_rule_log(snakemake)
params = snakemake.params
tseq = snakemake.wildcards.tseq
source = parse_transfer_source(params.source)
spacing_m = validate_subset(AnchorConfig, {"trajectory_spacing_m": params.trajectory_spacing_m}).trajectory_spacing_m
reader = open_reader(source, tseq, reference_odometry(open_reader(source, tseq, None)))
for note in reader.layout_notes():
    log.info("%s", note)
keyframes = KeyframeConfig(min_translation_m=spacing_m, min_rotation_deg=NO_ROTATION_KEYFRAMES_DEG)
odometry = reader.poses()[3]
dropped = f" ({reader.dropped} scans outside the reference time range dropped)" if reader.dropped else ""
selected = len(select_keyframes(odometry[:, :3], odometry[:, 3:], spacing_m, NO_ROTATION_KEYFRAMES_DEG))
require_transfer_keyframes(f"{reader.source}{dropped}", selected, params.min_keyframes, spacing_m)  # before writing
if reader.dropped:  # in the log and on the console (stderr is the log here; sys.__stderr__ is Snakemake's)
    warning = f"{reader.source}: {reader.dropped} scans outside the reference time range dropped"
    log.warning("%s", warning)
    print(f"WARNING import_transfer_sequence[{tseq}]: {warning}", file=sys.__stderr__, flush=True)
out_dir = Path(snakemake.output.keyframes).parent
summary = import_real_sequence(reader, out_dir, keyframes, 1, source.max_skipped_fraction)  # min_keyframes=1
log.info(
    "%s: %d scans, %d dropped outside the reference time range, %d skipped, %d keyframes every %.2f m",
    reader.source, summary["scans"], summary["dropped"], summary["skipped"], summary["keyframes"], spacing_m,
)
if summary["skipped"]:  # in the log and on the console (stderr is the log here; sys.__stderr__ is Snakemake's)
    warning = skipped_summary(reader, summary["scans"])
    log.warning("%s", warning)
    print(f"WARNING import_transfer_sequence[{tseq}]: {warning}", file=sys.__stderr__, flush=True)
