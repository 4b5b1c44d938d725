"""Descriptors of every keyframe scan of one sequence, and the extraction time per scan."""

import json
from pathlib import Path

import numpy as np
from script_logging import log_to_rule_log
from tqdm import tqdm

from qcsa.descriptors.registry import build_descriptor
from qcsa.io import load_sequence

log = log_to_rule_log(snakemake)
entry = snakemake.params.entry
descriptor = build_descriptor(entry["kind"], entry["params"])
sequence = load_sequence(Path(snakemake.input.keyframes).parent)
scans = (sequence.scans.load(k) for k in tqdm(range(len(sequence)), desc=snakemake.wildcards.descriptor))
descriptors, seconds = descriptor.compute_all(scans)
timing = {"scans": len(sequence), "extract_s": seconds, "extract_ms_per_scan": 1000.0 * seconds / len(sequence)}
log.info("%s: %s descriptors %s, %s", sequence.name, descriptors.dtype, descriptors.shape, timing)
np.save(snakemake.output.descriptors, descriptors)
Path(snakemake.output.timing).write_text(json.dumps(timing, indent=2) + "\n")
