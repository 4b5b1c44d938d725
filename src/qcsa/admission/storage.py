"""Parquet files of the admission stages: atomic writes, readable errors, key-value metadata."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from qcsa.io.atomic import atomic_write


class TableFormatError(ValueError):
    """A proposals, factors or trajectory table does not follow its contract; the message names the file."""


def write_parquet(table: pd.DataFrame, path: str | Path, metadata: dict[str, Any] | None = None) -> None:
    """Write ``table`` (without its index) atomically; ``metadata`` is stored as JSON in the schema."""
    arrow = pa.Table.from_pandas(table, preserve_index=False)
    if metadata is not None:
        extra = {b"qcsa": json.dumps(metadata, sort_keys=True).encode()}
        arrow = arrow.replace_schema_metadata({**(arrow.schema.metadata or {}), **extra})
    with atomic_write(path) as handle:
        pq.write_table(arrow, handle)


def read_parquet(path: str | Path, what: str) -> tuple[pd.DataFrame, dict[str, Any] | None]:
    """The table of a parquet file and its JSON metadata (None if absent); ``what`` names it in errors."""
    path = Path(path)
    if not path.is_file():
        raise TableFormatError(f"{path}: {what} not found")
    try:
        arrow = pq.read_table(path)
    except Exception as exc:  # pyarrow raises several types for unreadable files
        raise TableFormatError(f"{path}: not a readable parquet file ({exc})") from None
    raw = (arrow.schema.metadata or {}).get(b"qcsa")
    return arrow.to_pandas(), None if raw is None else json.loads(raw)


def require_columns(table: pd.DataFrame, columns: tuple[str, ...], source: str | Path) -> pd.DataFrame:
    """``table`` restricted to ``columns`` in that order; TableFormatError naming the missing ones."""
    missing = [c for c in columns if c not in table.columns]
    if missing:
        raise TableFormatError(f"{source}: missing columns {missing} (expected {list(columns)})")
    return table[list(columns)].reset_index(drop=True)
