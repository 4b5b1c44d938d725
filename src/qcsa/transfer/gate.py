"""The shared G-ICP gate on cross-sequence pairs of the fixed-transfer evaluation (:mod:`qcsa.transfer.evaluation`).

A transfer pair registers database scan t of one sequence onto query scan q of another. The library's
gate (:func:`qcsa.gate.cache.run_gate`: registration, cache, gate table) works on one scan store, so the
two sequences are joined into :class:`PairedScans`: index k < n_query is query scan k, index n_query + t
database scan t. Proposals and gate tables of the transfer therefore carry ``t`` = n_query + the database
keyframe. The cache (``<gate.cache_dir>/transfer/<descriptor>/<query>__<database>/<key>.parquet``; none when
``gate.cache_dir`` is null) is keyed by the registration settings and both sequences' scan files.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from qcsa.config import GateConfig
from qcsa.gate.cache import GateRun, cache_key, gate_requests, run_gate, scans_digest
from qcsa.io.scans import ScanStore, open_scans


class PairedScans(ScanStore):
    """The scans of a query sequence followed by those of a database sequence."""

    def __init__(self, query: ScanStore, database: ScanStore):
        super().__init__(Path(f"{query.folder} + {database.folder}"))
        self.query, self.database = query, database

    def __len__(self) -> int:
        return len(self.query) + len(self.database)

    def load(self, k: int) -> np.ndarray:
        self._check_index(k)
        n_query = len(self.query)
        return self.query.load(k) if k < n_query else self.database.load(k - n_query)


def transfer_gate(
    proposals: pd.DataFrame,
    query_scans: str | Path,
    database_scans: str | Path,
    cache_dir: str | Path | None,
    config: GateConfig,
    *,
    num_threads: int = 1,
) -> GateRun:
    """Register the proposed (q, n_query + t) pairs of one evaluation not yet in its cache (every one when
    ``cache_dir`` is None); the gate run."""
    scans = PairedScans(open_scans(query_scans), open_scans(database_scans))
    seqs = proposals["seq"].unique()
    if len(seqs) > 1:
        raise ValueError(f"transfer proposals of one evaluation name one query sequence, got {list(seqs)}")
    pairs, init_yaw = gate_requests([proposals], seqs[0] if len(seqs) else "")
    cache = None
    if cache_dir is not None:
        digest = f"{scans_digest(query_scans)}|{scans_digest(database_scans)}"
        cache = Path(cache_dir) / f"{cache_key(digest, config)}.parquet"
    return run_gate(cache, scans, pairs, init_yaw, config, num_threads=num_threads)
