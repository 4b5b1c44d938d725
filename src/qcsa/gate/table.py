"""The gate table: one row per registered pair, its contract, files, lookup and the precision decision.

Columns (:data:`GATE_COLUMNS`): ``q``, ``t`` (keyframe indices; the database
scan t is registered onto the query scan q), ``init_yaw`` (rad, NaN = identity
start), ``fitness`` and ``inlier_rmse`` (m, Open3D's definitions), ``T_00`` ..
``T_33`` (the 4x4 transform mapping database points into the query frame,
metres), ``runtime_ms`` and the registration settings the row was made with
(:data:`SETTING_COLUMNS`). The gate thresholds are not stored: the decision
(:func:`passes_gate`) is taken from fitness and RMSE when factors are built.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from qcsa.config import GateConfig
from qcsa.io.atomic import atomic_write
from qcsa.io.errors import QcsaFormatError
from qcsa.io.files import read_parquet

TRANSFORM_COLUMNS = tuple(f"T_{row}{col}" for row in range(4) for col in range(4))
SETTING_COLUMNS = ("backend", "voxel_m", "max_correspondence_m", "max_iterations")
GATE_COLUMNS = (
    "q", "t", "init_yaw", "fitness", "inlier_rmse", *TRANSFORM_COLUMNS, "runtime_ms", *SETTING_COLUMNS
)


class GateTableError(QcsaFormatError):
    """A gate table does not follow the contract; the message names the source."""


def registration_settings(config: GateConfig) -> dict[str, str | float | int]:
    """The settings a registration depends on (:data:`SETTING_COLUMNS` -> value): backend, voxel and
    correspondence distance (m), iteration cap. Not the gate thresholds."""
    return {name: getattr(config, name) for name in SETTING_COLUMNS}


def passes_gate(fitness: np.ndarray, inlier_rmse: np.ndarray, config: GateConfig) -> np.ndarray:
    """The precision gate: fitness >= ``fitness_min`` and inlier RMSE <= ``rmse_max_m`` (bool array)."""
    return (np.asarray(fitness) >= config.fitness_min) & (np.asarray(inlier_rmse) <= config.rmse_max_m)


def same_yaw(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Element-wise equality of initial yaws that treats two NaNs (no yaw estimate) as equal."""
    return (a == b) | (np.isnan(a) & np.isnan(b))


def unique_requests(pairs: np.ndarray, init_yaw: np.ndarray, n_scans: int) -> tuple[np.ndarray, np.ndarray]:
    """Validated (M, 2) int64 pairs and (M,) float64 yaws, one row per unique pair, sorted by (q, t)."""
    pairs = np.asarray(pairs)
    init_yaw = np.asarray(init_yaw, dtype=np.float64)
    if pairs.size == 0:
        pairs = pairs.reshape(0, 2).astype(np.int64)
        init_yaw = init_yaw.reshape(0)
    if pairs.ndim != 2 or pairs.shape[1] != 2 or pairs.dtype.kind not in "iu":
        raise ValueError(
            f"pairs must be an integer (M, 2) array of (q, t), got {pairs.dtype} {pairs.shape}"
        )
    if init_yaw.shape != (len(pairs),):
        raise ValueError(f"init_yaw must have shape ({len(pairs)},), got {init_yaw.shape}")
    pairs = pairs.astype(np.int64)
    if len(pairs) and (pairs.min() < 0 or pairs.max() >= n_scans):
        raise ValueError(f"pair indices must lie in [0, {n_scans})")
    if (pairs[:, 0] == pairs[:, 1]).any():
        raise ValueError("a pair (q, t) needs two different keyframes")
    order = np.lexsort((pairs[:, 1], pairs[:, 0]))
    pairs, init_yaw = pairs[order], init_yaw[order]
    first = np.ones(len(pairs), dtype=bool)
    first[1:] = (pairs[1:] != pairs[:-1]).any(axis=1)
    group = np.cumsum(first) - 1
    if not same_yaw(init_yaw, init_yaw[first][group]).all():
        raise ValueError("a pair is requested twice with different initial yaws")
    return pairs[first], init_yaw[first]


def validate_gate_table(table: pd.DataFrame, source: str | Path) -> pd.DataFrame:
    """Check columns, pair uniqueness and finiteness; return the table in GATE_COLUMNS order."""
    missing = [c for c in GATE_COLUMNS if c not in table.columns]
    if missing:
        raise GateTableError(f"{source}: missing columns {missing} (expected {list(GATE_COLUMNS)})")
    table = table[list(GATE_COLUMNS)].reset_index(drop=True)
    if table.duplicated(["q", "t"]).any():
        raise GateTableError(f"{source}: a pair (q, t) appears more than once")
    numeric = table[["fitness", "inlier_rmse", *TRANSFORM_COLUMNS, "runtime_ms"]].to_numpy(np.float64)
    if not np.isfinite(numeric).all():
        raise GateTableError(f"{source}: non-finite fitness, RMSE, transform or runtime")
    return table


def write_gate_table(table: pd.DataFrame, path: str | Path) -> None:
    """Validate and write a gate table to parquet atomically (no partial file on failure)."""
    path = Path(path)
    table = validate_gate_table(table, path)
    with atomic_write(path) as handle:
        table.to_parquet(handle, index=False)


def read_gate_table(path: str | Path) -> pd.DataFrame:
    """Read and validate ``gate/{descriptor}/{seq}.parquet`` (or a cache file)."""
    table, _ = read_parquet(path, "gate table", GateTableError)
    return validate_gate_table(table, path)


def lookup(table: pd.DataFrame, pairs: np.ndarray) -> pd.DataFrame:
    """The gate rows of the (M, 2) ``pairs`` (q, t), in that order; KeyError if one was never gated."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    indexed = table.set_index(["q", "t"])
    wanted = pd.MultiIndex.from_arrays([pairs[:, 0], pairs[:, 1]], names=["q", "t"])
    absent = ~wanted.isin(indexed.index)
    if absent.any():
        example = tuple(int(k) for k in pairs[absent][0])
        raise KeyError(f"{int(absent.sum())} pairs were never gated, e.g. (q, t) = {example}")
    return indexed.loc[wanted].reset_index()


def gate_transforms(table: pd.DataFrame) -> np.ndarray:
    """(M, 4, 4) registered transforms (database points into the query frame) of a gate table."""
    return table[list(TRANSFORM_COLUMNS)].to_numpy(dtype=np.float64).reshape(-1, 4, 4)
