"""Proposal tables: the pairs a policy wants verified (``proposals/{policy}/{descriptor}.parquet``).

One row per proposed pair: ``seq``; ``q`` (query keyframe) and ``t`` (database
keyframe), int64 indices into the sequence; ``rank`` (1 = the descriptor's
best candidate of the query); ``score`` (the descriptor's score, lower is
better); ``yaw`` (radians, the descriptor's estimate of the rotation taking
the database scan onto the query, NaN when the family gives none; the gate's
initial guess); ``segment_id`` (the policy's candidate segment, -1 when it
proposes single pairs); ``role`` (why the pair is proposed: ``top1``,
``first``, ``middle``, ``last``, ...).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from pandas.api.types import pandas_dtype

from qcsa.admission.storage import TableFormatError, read_parquet, require_columns, write_parquet

PROPOSAL_COLUMNS = ("seq", "q", "t", "rank", "score", "yaw", "segment_id", "role")
_INTEGER_COLUMNS = ("q", "t", "rank", "segment_id")
#: The dtype of each column of a validated table (``str``: pandas' string dtype).
_DTYPES = {c: np.int64 for c in _INTEGER_COLUMNS} | {"score": np.float64, "yaw": np.float64, "seq": str, "role": str}


def as_dtypes(table: pd.DataFrame, dtypes: dict[str, object]) -> pd.DataFrame:
    """``table.astype(dtypes)`` without the columns already of their dtype (pandas would copy those too, the
    bulk of a validation's time)."""
    current = table.dtypes
    converted = {c: pandas_dtype(d) for c, d in dtypes.items() if current[c] != pandas_dtype(d)}
    return table.astype(converted) if converted else table


def validate_proposals(table: pd.DataFrame, source: str | Path) -> pd.DataFrame:
    """Check columns, types and index ranges; return the table in PROPOSAL_COLUMNS order with fixed dtypes."""
    table = require_columns(table, PROPOSAL_COLUMNS, source)
    for column in _INTEGER_COLUMNS:
        if table[column].dtype.kind not in "iu":
            raise TableFormatError(f"{source}: column '{column}' must be integer, got {table[column].dtype}")
    table = as_dtypes(table, _DTYPES)
    q, t = table["q"].to_numpy(), table["t"].to_numpy()
    if len(table) and (min(q.min(), t.min()) < 0 or (q == t).any()):
        raise TableFormatError(f"{source}: pairs (q, t) need two different non-negative keyframe indices")
    if (table["rank"].to_numpy() < 1).any():
        raise TableFormatError(f"{source}: 'rank' starts at 1 (the best candidate)")
    if not np.isfinite(table["score"].to_numpy()).all():
        raise TableFormatError(f"{source}: non-finite score")
    return table


def write_proposals(table: pd.DataFrame, path: str | Path) -> None:
    """Validate and write a proposal table atomically."""
    write_parquet(validate_proposals(table, path), path)


def read_proposals(path: str | Path) -> pd.DataFrame:
    """Read and validate ``proposals/{policy}/{descriptor}.parquet``."""
    table, _ = read_parquet(path, "proposal table")
    return validate_proposals(table, path)
