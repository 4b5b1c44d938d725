"""Score file and top-M retrieval of one descriptor: within a sequence (dense matrices, or with "paths" storage
only the pairs later stages read) with SeqSLAM's matches on the same scores, or queries of one sequence against
the keyframes of another (cross-sequence, always dense), and the time the scoring took.

Families that score with torch (the FFT correlations of the handcrafted ones) import it themselves; torch then
takes its thread count from OMP_NUM_THREADS, which Snakemake sets to the rule's threads. The learned families
score with numpy, so their jobs do not import torch at all (about 2 s of each job's start).
"""

import json
import time
from pathlib import Path

import numpy as np

from qcsa.admission.proposals import write_proposals
from qcsa.admission.seqslam import SeqSlamSearch, seqslam_proposals
from qcsa.config import ScoresConfig, SeqSlamConfig
from qcsa.descriptors.registry import build_descriptor
from qcsa.scores.compute import cross_score_matrix, sequence_score_file
from qcsa.scores.storage import ScoreFile, resolve_storage

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
params, wildcards, inputs = snakemake.params, snakemake.wildcards, snakemake.input
descriptor = build_descriptor(params.entry["kind"], params.entry["params"])
m = params.retrieval["top_m"]
queries = np.load(inputs.queries)
start, search = time.perf_counter(), None
if "database" in inputs.keys():
    query_seq, database_seq, storage = wildcards.query_seq, wildcards.database_seq, "dense"
    scores, yaw = cross_score_matrix(descriptor, queries, np.load(inputs.database))
    result = ScoreFile.from_matrix(wildcards.descriptor, query_seq, database_seq, -1, scores, yaw, m)
else:
    query_seq = database_seq = wildcards.seq
    settings, seqslam = ScoresConfig.model_validate(params.scores), SeqSlamConfig.model_validate(params.seqslam)
    storage = resolve_storage(settings.storage, len(queries), settings.dense_max_keyframes)
    search = SeqSlamSearch(len(queries), seqslam)  # fed every scored block, in either storage
    result = sequence_score_file(
        wildcards.descriptor, query_seq, descriptor, queries, params.retrieval["exclusion_frames"], m=m,
        storage=storage, directions=params.paths["directions"], h_max=params.paths["h_max"],
        null_pairs=settings.null_pairs, rng=np.random.default_rng(settings.seed), on_block=search.add_rows,
    )  # fmt: skip
seconds = time.perf_counter() - start - (search.seconds if search is not None else 0.0)
log.info("%s %s vs %s: %s storage, %d queries x %d database keyframes in %.2f s", wildcards.descriptor, query_seq,
         database_seq, storage, result.n_queries, result.n_database, seconds)  # fmt: skip
result.save(snakemake.output.scores)
if search is not None:
    matches = search.matches()
    write_proposals(seqslam_proposals(matches, query_seq, result.exclusion, f"{wildcards.descriptor}/{query_seq}"),
                    snakemake.output.seqslam)  # fmt: skip
    log.info("SeqSLAM: %d matches in %.2f s (d_s %d, R %d, velocities [%g, %g], uniqueness window %d)",
             len(matches.q), search.seconds, seqslam.sequence_length, seqslam.contrast_window, seqslam.v_min,
             seqslam.v_max, seqslam.uniqueness_window)  # fmt: skip
Path(snakemake.output.timing).write_text(json.dumps({"score_matrix_s": seconds}, indent=2) + "\n")
