"""Descriptors of every keyframe scan of one sequence, the extraction time per scan and the weights used.

The timing JSON has ``weights``: for a learned family where its network's
weights came from ("released <file> (sha256 ...)" or "trained on <sequences>
..."), with the checkpoint's full ``weights_sha256``; null for the others.
"""

import json
from pathlib import Path

import numpy as np

from qcsa.descriptors.base import require_finite
from qcsa.descriptors.learned.descriptor import LearnedDescriptor
from qcsa.descriptors.registry import build_descriptor
from qcsa.io.sequence import load_sequence
from qcsa.progress import progress_bar

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
entry = snakemake.params.entry
descriptor = build_descriptor(entry["kind"], entry["params"])
sequence = load_sequence(Path(snakemake.input.keyframes).parent)
scans = (sequence.scans.load(k) for k in progress_bar(range(len(sequence)), desc=snakemake.wildcards.descriptor))
origin = None
if isinstance(descriptor, LearnedDescriptor):
    # The in-pipeline trained checkpoint is an input; a configured file is named by the entry (common.smk).
    weights = snakemake.input.weights if "weights" in snakemake.input.keys() else entry["params"]["weights"]
    origin = descriptor.load_weights(weights)
    log.info("weights: %s", origin.text)
    descriptors, seconds = descriptor.extract(scans, snakemake.threads)
else:
    descriptors, seconds = descriptor.compute_all(scans)
require_finite(descriptors, snakemake.wildcards.descriptor, sequence.name)
timing = {
    "scans": len(sequence),
    "extract_s": seconds,
    "extract_ms_per_scan": 1000.0 * seconds / len(sequence),
    "threads": snakemake.threads,
    "weights": origin.text if origin else None,
    "weights_sha256": origin.sha256 if origin else None,
}
log.info("%s: %s descriptors %s, %s", sequence.name, descriptors.dtype, descriptors.shape, timing)
np.save(snakemake.output.descriptors, descriptors)
Path(snakemake.output.timing).write_text(json.dumps(timing, indent=2) + "\n")
