"""The gate job of one (descriptor, sequence): every policy's proposals registered once, through a cache.

Snakemake deletes a job's declared outputs before it re-runs the job, so the
registrations live in a cache file that is not a declared output:
``<gate.cache_dir>/{descriptor}/{seq}/{key}.parquet`` (``results/<dataset>/gate_cache`` by default; no cache when
``gate.cache_dir`` is null, and then every requested pair is registered). The key is a short hash of
the registration settings (:func:`qcsa.gate.table.registration_settings`) and
of the sequence's scan files, so a cache is never reused for other scans or
settings, and switching a setting back finds its old cache again. The gate
thresholds are not part of the key: the decision is taken from the stored
fitness and RMSE when factors are built.

A job requests the union of the proposals of all policies for its sequence,
merges it into the cache with :func:`update_gate_table` (only pairs not yet in
the cache are registered), writes the cache back atomically and returns the
rows of the requested pairs, which become the declared
``gate/{descriptor}/{seq}.parquet``. A cached pair requested with another
initial yaw (the descriptor changed) is dropped from the cache and registered
again.

Runs sharing a cache folder write it one at a time (a lock file beside the cache) and each write keeps the
pairs another run added since this one read it (:func:`store_cache`). An interrupted job (Ctrl-C, SIGTERM)
writes the registrations it finished before stopping, so the rerun registers only the rest. A cache file whose
rows carry other registration settings than its key's stops the job naming the file.
"""

from __future__ import annotations

import fcntl
import hashlib
import logging
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from qcsa.admission.proposals import validate_proposals
from qcsa.config import GateConfig
from qcsa.gate.registration import GateInterrupted, gate_pairs
from qcsa.gate.table import (
    SETTING_COLUMNS,
    GateTableError,
    lookup,
    read_gate_table,
    registration_settings,
    same_yaw,
    unique_requests,
    validate_gate_table,
    write_gate_table,
)
from qcsa.io.scans import ScanStore

log = logging.getLogger(__name__)

#: Bytes read at a time when hashing scan files.
_HASH_CHUNK = 1 << 24


def gate_requests(proposals: list[pd.DataFrame], seq: str) -> tuple[np.ndarray, np.ndarray]:
    """The unique (M, 2) pairs (q, t) of one sequence over all proposal tables and their (M,) initial yaws."""
    tables = [validate_proposals(p, "proposals") for p in proposals]
    union = pd.concat([p[p["seq"] == seq] for p in tables], ignore_index=True)
    union = union.drop_duplicates(["q", "t", "yaw"]).sort_values(["q", "t"], ignore_index=True)
    if union.duplicated(["q", "t"]).any():
        raise ValueError(f"{seq}: a pair is proposed with two different initial yaws")
    return union[["q", "t"]].to_numpy(dtype=np.int64), union["yaw"].to_numpy(dtype=np.float64)


def scans_digest(folder: str | Path) -> str:
    """SHA-256 over the names and bytes of the visible files of a scan folder."""
    digest = hashlib.sha256()
    for path in sorted(p for p in Path(folder).iterdir() if p.is_file() and not p.name.startswith(".")):
        digest.update(path.name.encode())
        with path.open("rb") as handle:
            while chunk := handle.read(_HASH_CHUNK):
                digest.update(chunk)
    return digest.hexdigest()


def cache_key(scan_digest: str, config: GateConfig) -> str:
    """16 hex digits identifying the registration settings and the scans a cache belongs to."""
    settings = "|".join(str(value) for value in registration_settings(config).values())
    return hashlib.sha256(f"{settings}|{scan_digest}".encode()).hexdigest()[:16]


def update_gate_table(
    existing: pd.DataFrame | None,
    scans: ScanStore,
    pairs: np.ndarray,
    init_yaw: np.ndarray,
    config: GateConfig,
    *,
    num_threads: int = 1,
    progress: bool = True,
) -> tuple[pd.DataFrame, int]:
    """Merge the requested pairs into ``existing`` (None = empty); registers only pairs not yet in it.

    Returns the merged table sorted by (q, t) and the number of newly registered
    pairs. The existing rows must come from the same registration settings, and
    a pair already present must be requested with the same initial yaw;
    otherwise the cache is stale and a ValueError says so.
    """
    pairs, init_yaw = unique_requests(pairs, init_yaw, len(scans))
    if existing is None or len(existing) == 0:
        table = gate_pairs(scans, pairs, init_yaw, config, num_threads=num_threads, progress=progress)
        return table, len(table)
    existing = validate_gate_table(existing, "existing gate table")
    settings = registration_settings(config)
    stale = existing[list(SETTING_COLUMNS)].drop_duplicates()
    if len(stale) != 1 or tuple(stale.iloc[0]) != tuple(settings.values()):
        raise ValueError(
            f"the existing gate table was registered with {stale.to_dict('records')}, "
            f"the configuration asks for {settings}"
        )
    n_keyframes = max(len(scans), int(existing[["q", "t"]].to_numpy().max()) + 1)
    key = pairs[:, 0] * n_keyframes + pairs[:, 1]
    known_key = existing["q"].to_numpy() * n_keyframes + existing["t"].to_numpy()
    known = np.isin(key, known_key)
    known_yaw = existing.set_index(known_key)["init_yaw"].reindex(key[known]).to_numpy()
    if not same_yaw(init_yaw[known], known_yaw).all():
        raise ValueError("a pair already in the gate table is requested with a different initial yaw")
    new = gate_pairs(
        scans, pairs[~known], init_yaw[~known], config, num_threads=num_threads, progress=progress
    )
    merged = pd.concat([existing, new], ignore_index=True) if len(new) else existing
    return merged.sort_values(["q", "t"], ignore_index=True), len(new)


def read_cache(path: Path) -> pd.DataFrame | None:
    """The cached gate rows at ``path``; None if there is none or it is unreadable (a warning names it).

    An unreadable entry (truncated by a full disk, written by a broken copy) is
    discarded rather than stopping the run: its pairs are registered again.
    """
    if not path.is_file():
        return None
    try:
        return read_gate_table(path)
    except GateTableError as exc:
        log.warning("discarding the unreadable gate cache %s, its pairs are registered again (%s)", path, exc)
        return None


def _same_settings(table: pd.DataFrame, config: GateConfig) -> pd.DataFrame:
    """The rows of a gate table registered with ``config``'s registration settings."""
    settings = registration_settings(config)
    same = np.ones(len(table), dtype=bool)
    for column in SETTING_COLUMNS:
        same &= (table[column] == settings[column]).to_numpy()
    return table[same]


@contextmanager
def _locked(path: Path) -> Iterator[None]:
    """An exclusive lock on ``.<name>.lock`` beside ``path`` (runs sharing a cache folder write one at a time)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.parent / f".{path.name}.lock", "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def store_cache(path: Path, table: pd.DataFrame, config: GateConfig) -> pd.DataFrame:
    """Write ``table`` to the cache at ``path`` with the pairs another run wrote there since it was read (same
    settings, pairs ``table`` lacks); returns what was written. Under a lock, so concurrent runs sharing
    ``gate.cache_dir`` keep each other's registrations instead of the last writer's alone."""
    with _locked(path):
        current = read_cache(path)
        if current is not None and len(current):
            current = _same_settings(current, config)
            known = pd.MultiIndex.from_frame(table[["q", "t"]])
            others = current[~pd.MultiIndex.from_frame(current[["q", "t"]]).isin(known)]
            if len(others):
                table = pd.concat([table, others], ignore_index=True).sort_values(["q", "t"], ignore_index=True)
        write_gate_table(table, path)
    return table


@dataclass(frozen=True)
class GateRun:
    """What one gate job did: the requested rows and how many pairs it registered or reused."""

    table: pd.DataFrame  # the gate rows of the requested pairs, sorted by (q, t)
    n_requested: int  # unique pairs requested
    n_registered: int  # pairs registered by this job
    n_reused: int  # requested pairs found in the cache
    n_stale: int  # cached pairs dropped because their initial yaw changed
    cache_size: int  # pairs in the cache after the job
    cache_problem: str | None = None  # why the cache folder could not be used (the pairs were registered without it)


def cache_problem(path: Path) -> str | None:
    """Why registrations cannot be kept at cache file ``path`` (its folder cannot be made, or a lock file cannot be
    written there: a file in its place, a read-only mount), or None."""
    try:
        with _locked(path):
            pass
    except OSError as error:
        reason = error.strerror or str(error)
        return (f"gate.cache_dir: cannot keep registrations in {path.parent} ({reason}); every requested pair is "
                "registered without the cache (same results, nothing kept for later runs)")  # fmt: skip
    return None


def run_gate(
    cache_path: str | Path | None,
    scans: ScanStore,
    pairs: np.ndarray,
    init_yaw: np.ndarray,
    config: GateConfig,
    *,
    num_threads: int = 1,
    progress: bool = True,
) -> GateRun:
    """Register the requested pairs not yet in the cache at ``cache_path``, update it, return the requested rows.

    ``pairs`` (M, 2) must be unique, as :func:`gate_requests` returns them, with (M,) initial yaws. With
    ``cache_path`` None there is no cache: every requested pair is registered and nothing is kept; so too, with a
    warning (``GateRun.cache_problem``), when the cache's folder cannot be written (:func:`cache_problem`).
    """
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    if len(np.unique(pairs, axis=0)) != len(pairs):
        raise ValueError("the requested pairs must be unique")
    problem = None if cache_path is None else cache_problem(Path(cache_path))
    if problem is not None:
        log.warning("%s", problem)
        cache_path = None
    existing = None if cache_path is None else read_cache(Path(cache_path))
    if existing is not None and len(_same_settings(existing, config)) != len(existing):
        found = existing[list(SETTING_COLUMNS)].drop_duplicates().to_dict("records")
        raise GateTableError(f"{cache_path}: registered with {found}, not the configured "
                             f"{registration_settings(config)}: not this key's cache, delete it")  # fmt: skip
    n_stale = 0
    if existing is not None and len(pairs):
        requested = pd.DataFrame({"q": pairs[:, 0], "t": pairs[:, 1], "yaw": init_yaw})
        both = existing[["q", "t", "init_yaw"]].reset_index().merge(requested, on=["q", "t"])
        changed = ~same_yaw(both["yaw"].to_numpy(), both["init_yaw"].to_numpy())
        n_stale = int(changed.sum())
        existing = existing.drop(index=both.loc[changed, "index"]).reset_index(drop=True)
    try:
        table, n_registered = update_gate_table(
            existing, scans, pairs, init_yaw, config, num_threads=num_threads, progress=progress
        )
    except GateInterrupted as interrupted:  # keep what was registered: a rerun registers only the rest
        if cache_path is not None:
            kept = interrupted.table if existing is None else pd.concat([existing, interrupted.table])
            store_cache(Path(cache_path), kept.sort_values(["q", "t"], ignore_index=True), config)
            log.warning("interrupted: %d new registrations kept in %s", len(interrupted.table), cache_path)
        raise
    if cache_path is not None:
        table = store_cache(Path(cache_path), table, config)
    requested_rows = lookup(table, pairs).sort_values(["q", "t"], ignore_index=True)
    return GateRun(requested_rows, len(pairs), n_registered, len(pairs) - n_registered, n_stale, len(table), problem)
