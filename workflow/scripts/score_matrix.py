"""Score matrix and top-M retrieval of one descriptor: within a sequence, or queries of one sequence
against the keyframes of another (cross-sequence), and the time the matrix took."""

import json
import time
from pathlib import Path

import numpy as np
import torch

from qcsa.descriptors.registry import build_descriptor
from qcsa.scores import ScoreFile, cross_score_matrix, score_matrix

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
torch.set_num_threads(snakemake.threads)
params, wildcards = snakemake.params, snakemake.wildcards
descriptor = build_descriptor(params.entry["kind"], params.entry["params"])
queries = np.load(snakemake.input.queries)
start = time.perf_counter()
if "database" in snakemake.input.keys():
    query_seq, database_seq, exclusion = wildcards.query_seq, wildcards.database_seq, -1
    scores, yaw = cross_score_matrix(descriptor, queries, np.load(snakemake.input.database))
else:
    query_seq = database_seq = wildcards.seq
    exclusion = params.retrieval["exclusion_frames"]
    scores, yaw = score_matrix(descriptor, queries, exclusion)
seconds = time.perf_counter() - start
result = ScoreFile.from_matrix(
    wildcards.descriptor, query_seq, database_seq, exclusion, scores, yaw, params.retrieval["top_m"]
)
log.info("%s %s vs %s: %s scores in %.2f s", wildcards.descriptor, query_seq, database_seq, scores.shape, seconds)
result.save(snakemake.output.scores)
Path(snakemake.output.timing).write_text(json.dumps({"score_matrix_s": seconds}, indent=2) + "\n")
