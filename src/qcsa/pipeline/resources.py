"""Memory the heavy jobs need, for cluster executors (docs/cluster.md): ``mem_mb`` from the sizes of a job's inputs.

The model is 1000 MB of start-up (Python, NumPy, pyarrow) plus the terms below, fitted to the peak RSS Snakemake's
benchmark files measured on the default run (``results/<dataset>/benchmarks/``; the measured peaks are
``tests/data/resource_peaks.tsv``, which ``tests/test_pipeline_resources.py`` checks the model against).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from math import ceil
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from qcsa.io.errors import QcsaFormatError
from qcsa.io.files import REBUILD_HINT
from qcsa.scores.compute import QUERY_BLOCK
from qcsa.scores.storage import resolve_storage

#: Start-up memory of every job, MB.
BASE_MB = 1000
#: A score and a yaw matrix (float32) and their float64 working copies, per (query, database) pair.
MATRIX_BYTES_PER_PAIR = 40
#: Block-wise distances of a score-matrix job, per byte of its descriptor stacks.
BLOCK_MEMORY_PER_DESCRIPTOR_BYTE = 40
#: SeqSLAM's working rows of one query block, per (query, database) pair of the block (126 B measured,
#: benchmarks/bench_score_scale.py).
SEQSLAM_BYTES_PER_BLOCK_PAIR = 130


def keyframe_count(path: str | Path) -> int:
    """Keyframes of a keyframes table (its row count), a score file (rows of its top-M table) or a descriptor
    stack (its first axis), read without loading the data. A missing file raises FileNotFoundError naming it
    (Snakemake shows <TBD> in a dry run before the file exists); an unreadable one raises QcsaFormatError naming it."""
    os.stat(path)
    try:
        if str(path).endswith(".parquet"):
            return pq.read_metadata(path).num_rows
        if str(path).endswith(".npz"):
            with np.load(path, allow_pickle=False) as arrays:
                return arrays["topm_idx"].shape[0]
        return np.load(path, mmap_mode="r", allow_pickle=False).shape[0]
    except Exception as error:  # pyarrow, zipfile and numpy raise several types for unreadable files
        reason = "not an array file" if "pickle" in str(error) else f"{type(error).__name__}: {error}"
        raise QcsaFormatError(f"{path}: not a readable file ({reason}); {REBUILD_HINT}") from None


@dataclass(frozen=True)
class ScoreLayout:
    """What a within-sequence score file stores (qcsa.scores.storage): the config values that decide it."""

    #: scores.storage ("dense", "paths" or "auto") and scores.dense_max_keyframes (the "auto" switch).
    storage: str
    dense_max_keyframes: int
    #: retrieval.top_m, len(qcsa.directions), the largest n_max of qcsa.horizon and sweeps.horizon, scores.null_pairs.
    top_m: int
    n_directions: int
    h_max: int
    null_pairs: int

    def resolved_storage(self, n: int) -> str:
        """"dense" or "paths" for a sequence of n keyframes."""
        return resolve_storage(self.storage, n, self.dense_max_keyframes)

    def stored_pairs(self, n: int) -> int:
        """Pairs the file holds: n^2 when dense; the candidate-path positions (n top_m directions h_max) and the
        null sample with "paths" storage."""
        if self.resolved_storage(n) == "dense":
            return n * n
        return n * self.top_m * self.n_directions * self.h_max + self.null_pairs


def score_matrix_mem_mb(layout: ScoreLayout, n_queries: int, n_database: int | None, descriptor_bytes: int) -> int:
    """mem_mb of a score-matrix job: the block distances over its descriptor stacks (``descriptor_bytes``, both
    stacks once), MATRIX_BYTES_PER_PAIR per pair it holds and, within a sequence (``n_database`` None), SeqSLAM's
    rows of one block (QUERY_BLOCK queries); a "paths" file holds its stored pairs and one block of queries."""
    if n_database is not None:
        pairs, seqslam_bytes = n_queries * n_database, 0
    else:
        paths = layout.resolved_storage(n_queries) == "paths"
        pairs = layout.stored_pairs(n_queries) + (QUERY_BLOCK * n_queries if paths else 0)
        seqslam_bytes = SEQSLAM_BYTES_PER_BLOCK_PAIR * QUERY_BLOCK * n_queries
    block_bytes = BLOCK_MEMORY_PER_DESCRIPTOR_BYTE * descriptor_bytes + seqslam_bytes
    return BASE_MB + ceil((block_bytes + MATRIX_BYTES_PER_PAIR * pairs) / 1e6)


def score_files_mem_mb(layout: ScoreLayout, keyframes: list[int]) -> int:
    """mem_mb of a job holding every within-sequence score file at once (sequences of ``keyframes`` each)."""
    pairs = sum(layout.stored_pairs(n) for n in keyframes)
    return BASE_MB + ceil(MATRIX_BYTES_PER_PAIR * pairs / 1e6)


def gate_mem_mb(n_keyframes: int) -> int:
    """mem_mb of a gate job: 1 MB per keyframe of its sequence (scans and registrations held)."""
    return BASE_MB + n_keyframes


def score_layout(config: dict) -> ScoreLayout:
    """The score-file layout of validated config ``config``."""
    horizons = [config["qcsa"]["horizon"], *config["sweeps"]["horizon"]]
    return ScoreLayout(
        storage=config["scores"]["storage"],
        dense_max_keyframes=config["scores"]["dense_max_keyframes"],
        top_m=config["retrieval"]["top_m"],
        n_directions=len(config["qcsa"]["directions"]),
        h_max=max(int(h[1]) for h in horizons),
        null_pairs=config["scores"]["null_pairs"],
    )
