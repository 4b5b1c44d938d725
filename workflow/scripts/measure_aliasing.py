"""ScanContext top-1 aliasing rate of one sequence."""

import json
from pathlib import Path

import numpy as np
from script_logging import log_to_rule_log
from tqdm import tqdm

from qcsa.descriptors import ScanContext
from qcsa.io import load_sequence, planar_poses
from qcsa.scores import retrieval_quality, score_matrix, top_m

log = log_to_rule_log(snakemake)
params = snakemake.params
sequence = load_sequence(Path(snakemake.input.keyframes).parent)
descriptor = ScanContext(
    params.aliasing["rings"], params.aliasing["sectors"], params.aliasing["max_radius_m"], params.height_offset_m
)
contexts = np.stack([descriptor.compute(sequence.scans.load(k)) for k in tqdm(range(len(sequence)), desc="contexts")])
scores, _ = score_matrix(descriptor, contexts, params.exclusion)
top1 = top_m(scores, 1)[0][:, 0]
quality = retrieval_quality(
    planar_poses(sequence.keyframes, "ref")[:, :2],
    top1,
    params.exclusion,
    params.aliasing["revisit_radius_m"],
    params.aliasing["wrong_far_m"],
)
log.info("%s: %s", sequence.name, quality)
Path(snakemake.output[0]).write_text(json.dumps(quality.__dict__, indent=2) + "\n")
