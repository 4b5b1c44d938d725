"""Score files (``scores/<descriptor>/<seq>.npz``, cross-sequence files): their two storages and one reader.

Scores are "lower is better", NaN outside the valid past of a within-sequence
file (``t <= q - exclusion``, :mod:`qcsa.scores.compute`); a cross-sequence
file is valid everywhere and always dense.

A within-sequence file has one of two storages (``scores.storage`` in the
config): "dense" keeps both (N, N) matrices; "paths" keeps only the pairs the
later stages read: the top-M of every query, every position of every candidate
path up to ``h_max`` pairs in the stored directions (:mod:`qcsa.segments`) and a
uniform sample of valid pairs for the generic null of LLR Stage 1, as sorted
flat keys ``q * Nd + t`` with their scores and yaw. Readers use one interface
for both: :meth:`ScoreFile.values`, :meth:`ScoreFile.yaws` and
:meth:`ScoreFile.null_pairs`; a reader that needs the whole matrix calls
:meth:`ScoreFile.dense_matrices`, which names what to set for a "paths" file
(SeqSLAM, which reads every pair, runs inside the score job instead,
:mod:`qcsa.admission.seqslam`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from qcsa.errors import QcsaError
from qcsa.io.atomic import atomic_write
from qcsa.io.errors import QcsaFormatError
from qcsa.io.files import read_npz
from qcsa.scores.retrieval import take_pairs, top_m

#: The storages of a score file; ``scores.storage: auto`` picks one with :func:`resolve_storage`.
STORAGES = ("dense", "paths")

_HEADER_KEYS = ("descriptor", "query_seq", "database_seq", "exclusion")
_TOPM_ARRAYS = ("topm_idx", "topm_score", "topm_yaw")
_DENSE_KEYS = (*_HEADER_KEYS, "scores", "yaw", *_TOPM_ARRAYS)
_PATHS_ARRAYS = ("pair_keys", "pair_scores", "pair_yaw", "pair_null")
_PATHS_KEYS = (*_HEADER_KEYS, "storage", "n_database", "h_max", "directions", *_PATHS_ARRAYS, *_TOPM_ARRAYS)


class ScoreFormatError(QcsaFormatError):
    """A score file does not follow its format; the message names the file."""


class ScoreStorageError(QcsaError, ValueError):
    """A reader asked a score file for something its storage does not keep; the message names the file and what
    to set instead."""


def resolve_storage(storage: str, n_keyframes: int, dense_max_keyframes: int) -> str:
    """The storage, "dense" or "paths", that ``scores.storage`` means for n keyframes ("auto": dense up to
    ``dense_max_keyframes``)."""
    if storage == "auto":
        return "dense" if n_keyframes <= dense_max_keyframes else "paths"
    if storage not in STORAGES:
        raise ValueError(f"unknown score storage {storage!r}; expected one of {[*STORAGES, 'auto']}")
    return storage


@dataclass(frozen=True, eq=False)
class StoredPairs:
    """The pairs a "paths" score file keeps (module docstring).

    ``keys`` (P,) int64 strictly increasing flat keys ``q * n_database + t``;
    ``scores``, ``yaw`` (P,) float32; ``null`` (P,) bool marks the uniform
    sample of valid pairs the generic null draws from. The candidate paths are
    covered up to ``h_max`` pairs in ``directions``.
    """

    n_database: int
    keys: np.ndarray
    scores: np.ndarray
    yaw: np.ndarray
    null: np.ndarray
    h_max: int
    directions: tuple[int, ...]


@dataclass(frozen=True, eq=False)
class ScoreFile:
    """One ``scores/{descriptor}/{seq}.npz`` (or a cross-sequence file).

    ``topm_idx`` int64 (Nq, M) database indices (-1 = none), ``topm_score``
    and ``topm_yaw`` float32 (Nq, M). Dense storage: ``dense_scores``,
    ``dense_yaw`` float32 (Nq, Nd) and ``pairs`` None; "paths" storage: the
    matrices are None and ``pairs`` holds the kept pairs. ``exclusion`` is the
    recent-frame exclusion of a within-sequence file (``query_seq ==
    database_seq``) and -1 for a cross-sequence one. ``path`` is the file it
    was read from (for messages).
    """

    descriptor: str
    query_seq: str
    database_seq: str
    exclusion: int
    dense_scores: np.ndarray | None
    dense_yaw: np.ndarray | None
    topm_idx: np.ndarray
    topm_score: np.ndarray
    topm_yaw: np.ndarray
    pairs: StoredPairs | None = None
    path: str | None = None

    @classmethod
    def from_matrix(
        cls,
        descriptor: str,
        query_seq: str,
        database_seq: str,
        exclusion: int,
        scores: np.ndarray,
        yaw: np.ndarray,
        m: int,
    ) -> "ScoreFile":
        """Attach the top-m retrieval (indices, scores, yaw) to a score matrix."""
        idx, best = top_m(scores, m)
        return cls(descriptor, query_seq, database_seq, exclusion, scores, yaw, idx, best, take_pairs(yaw, idx))

    @property
    def is_cross_sequence(self) -> bool:
        return self.exclusion < 0

    @property
    def storage(self) -> str:
        return "dense" if self.pairs is None else "paths"

    @property
    def n_queries(self) -> int:
        return len(self.topm_idx)

    @property
    def n_database(self) -> int:
        return self.dense_scores.shape[1] if self.pairs is None else self.pairs.n_database

    @property
    def name(self) -> str:
        """The file path, or descriptor/sequence for a file not read from disk."""
        return self.path or f"{self.descriptor}/{self.query_seq}"

    @property
    def scores(self) -> np.ndarray:
        """The (Nq, Nd) score matrix of a dense file (:meth:`dense_matrices`)."""
        return self.dense_matrices("reading the score matrix")[0]

    @property
    def yaw(self) -> np.ndarray:
        """The (Nq, Nd) yaw matrix of a dense file (:meth:`dense_matrices`)."""
        return self.dense_matrices("reading the yaw matrix")[1]

    def dense_matrices(self, needed_by: str) -> tuple[np.ndarray, np.ndarray]:
        """The (Nq, Nd) score and yaw matrices; ScoreStorageError naming ``needed_by`` for a "paths" file."""
        if self.pairs is not None:
            raise ScoreStorageError(
                f"{self.name}: {needed_by} needs the whole score matrix, but this file keeps only the top-M, "
                "candidate-path and null-sample pairs (scores.storage: paths); set scores.storage: dense, or keep "
                f"auto with scores.dense_max_keyframes >= {self.n_queries}, and rerun score_matrix"
            )
        return self.dense_scores, self.dense_yaw

    def values(self, q: np.ndarray, t: np.ndarray) -> np.ndarray:
        """float32 scores of the pairs (q[i], t[i]) (index arrays of one shape), NaN outside the valid past."""
        return self._lookup(q, t, yaw=False)

    def yaws(self, q: np.ndarray, t: np.ndarray) -> np.ndarray:
        """float32 yaw estimates (radians) of the pairs (q[i], t[i]), NaN outside the valid past."""
        return self._lookup(q, t, yaw=True)

    def null_pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, t) int64, in key order, of the pairs the generic null draws from: every pair with a finite score
        (dense), or the stored uniform sample of valid pairs ("paths")."""
        if self.pairs is None:
            q, t = np.nonzero(np.isfinite(self.dense_scores))
            return q.astype(np.int64), t.astype(np.int64)
        keys = self.pairs.keys[self.pairs.null & np.isfinite(self.pairs.scores)]
        return keys // self.pairs.n_database, keys % self.pairs.n_database

    def _lookup(self, q: np.ndarray, t: np.ndarray, *, yaw: bool) -> np.ndarray:
        if self.pairs is None:
            return (self.dense_yaw if yaw else self.dense_scores)[q, t]
        q, t = np.broadcast_arrays(np.asarray(q, dtype=np.int64), np.asarray(t, dtype=np.int64))
        outside = (q < 0) | (q >= self.n_queries) | (t < 0) | (t >= self.n_database)
        if outside.any():
            i = np.flatnonzero(outside.ravel())[0]
            raise IndexError(
                f"{self.name}: pair (q, t) = ({q.ravel()[i]}, {t.ravel()[i]}) outside the "
                f"{self.n_queries} x {self.n_database} score matrix"
            )
        result = np.full(q.shape, np.nan, dtype=np.float32)
        valid = t <= q - self.exclusion
        keys = q[valid] * self.pairs.n_database + t[valid]
        pos = np.minimum(np.searchsorted(self.pairs.keys, keys), max(len(self.pairs.keys) - 1, 0))
        found = self.pairs.keys[pos] == keys if len(self.pairs.keys) else np.zeros(len(keys), dtype=bool)
        if not found.all():
            missing = keys[~found]
            raise ScoreStorageError(
                f"{self.name}: {len(missing)} requested pairs are not stored, first (q, t) = "
                f"({missing[0] // self.pairs.n_database}, {missing[0] % self.pairs.n_database}). The file keeps the "
                f"top-M, the candidate paths up to h_max = {self.pairs.h_max} pairs in directions "
                f"{list(self.pairs.directions)} and the null sample: rerun score_matrix with the horizons and "
                "directions used (qcsa, sweeps), or set scores.storage: dense"
            )
        result[valid] = (self.pairs.yaw if yaw else self.pairs.scores)[pos]
        return result

    def save(self, path: str | Path) -> None:
        """Write the file atomically: no partial file on failure."""
        header = {
            "descriptor": np.array(self.descriptor),
            "query_seq": np.array(self.query_seq),
            "database_seq": np.array(self.database_seq),
            "exclusion": np.array(self.exclusion, dtype=np.int64),
        }
        if self.pairs is None:
            arrays = {**header, "scores": self.dense_scores, "yaw": self.dense_yaw}
        else:
            arrays = {
                **header,
                "storage": np.array("paths"),
                "n_database": np.array(self.pairs.n_database, dtype=np.int64),
                "h_max": np.array(self.pairs.h_max, dtype=np.int64),
                "directions": np.array(self.pairs.directions, dtype=np.int64),
                "pair_keys": self.pairs.keys,
                "pair_scores": self.pairs.scores,
                "pair_yaw": self.pairs.yaw,
                "pair_null": self.pairs.null,
            }
        with atomic_write(path) as handle:
            np.savez_compressed(handle, **arrays, **{key: getattr(self, key) for key in _TOPM_ARRAYS})

    @classmethod
    def load(cls, path: str | Path) -> "ScoreFile":
        """Read and check a score file of either storage; errors name the file and the key."""
        arrays = read_npz(path, "score file", _HEADER_KEYS + _TOPM_ARRAYS, ScoreFormatError)
        paths_storage = "storage" in arrays  # a dense file has no 'storage' key
        expected = _PATHS_KEYS if paths_storage else _DENSE_KEYS
        missing = [key for key in expected if key not in arrays]
        if missing:
            raise ScoreFormatError(f"{path}: missing keys {missing} (expected {list(expected)})")
        if paths_storage and str(arrays["storage"]) != "paths":
            raise ScoreFormatError(f"{path}: 'storage' must be 'paths', got {str(arrays['storage'])!r}")
        top_shape = arrays["topm_idx"].shape
        if len(top_shape) != 2 or any(arrays[key].shape != top_shape for key in ("topm_score", "topm_yaw")):
            raise ScoreFormatError(f"{path}: 'topm_idx', 'topm_score', 'topm_yaw' must be (Nq, M) of one shape")
        pairs, dense_scores, dense_yaw = None, None, None
        if paths_storage:
            pairs = _stored_pairs(arrays, top_shape[0], path)
        else:
            dense_scores, dense_yaw = arrays["scores"].astype(np.float32), arrays["yaw"].astype(np.float32)
            matrix_shape = dense_scores.shape
            if len(matrix_shape) != 2 or dense_yaw.shape != matrix_shape:
                raise ScoreFormatError(
                    f"{path}: 'scores' and 'yaw' must be (Nq, Nd) matrices of one shape, "
                    f"got {matrix_shape} and {dense_yaw.shape}"
                )
            if top_shape[0] != matrix_shape[0]:
                raise ScoreFormatError(f"{path}: 'topm_idx', 'topm_score', 'topm_yaw' must be ({matrix_shape[0]}, M)")
        return cls(
            descriptor=str(arrays["descriptor"]),
            query_seq=str(arrays["query_seq"]),
            database_seq=str(arrays["database_seq"]),
            exclusion=int(arrays["exclusion"]),
            dense_scores=dense_scores,
            dense_yaw=dense_yaw,
            topm_idx=arrays["topm_idx"].astype(np.int64),
            topm_score=arrays["topm_score"].astype(np.float32),
            topm_yaw=arrays["topm_yaw"].astype(np.float32),
            pairs=pairs,
            path=str(path),
        )


def _stored_pairs(arrays: dict[str, np.ndarray], n_queries: int, path: str | Path) -> StoredPairs:
    """The checked :class:`StoredPairs` of a "paths" file's arrays."""
    keys = arrays["pair_keys"]
    n_database = int(arrays["n_database"])
    if keys.ndim != 1 or any(arrays[key].shape != keys.shape for key in _PATHS_ARRAYS):
        raise ScoreFormatError(f"{path}: {list(_PATHS_ARRAYS)} must be 1-D arrays of one length")
    if keys.dtype.kind != "i" or arrays["pair_null"].dtype != bool:
        raise ScoreFormatError(f"{path}: 'pair_keys' must be integers and 'pair_null' booleans")
    if len(keys) and ((np.diff(keys) <= 0).any() or keys[0] < 0 or keys[-1] >= n_queries * n_database):
        raise ScoreFormatError(
            f"{path}: 'pair_keys' must be strictly increasing keys q * {n_database} + t of the "
            f"{n_queries} x {n_database} matrix"
        )
    return StoredPairs(
        n_database=n_database,
        keys=keys.astype(np.int64),
        scores=arrays["pair_scores"].astype(np.float32),
        yaw=arrays["pair_yaw"].astype(np.float32),
        null=arrays["pair_null"],
        h_max=int(arrays["h_max"]),
        directions=tuple(int(d) for d in np.atleast_1d(arrays["directions"])),
    )
