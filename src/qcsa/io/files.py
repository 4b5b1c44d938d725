"""Reading pipeline files (parquet tables, npz archives) with errors that name the file.

Every reader of a pipeline file goes through :func:`read_parquet`,
:func:`read_npz` or :func:`read_csv`; ``error`` is the format error of that kind of file (a
subclass of :class:`~qcsa.io.errors.QcsaFormatError`), so callers catch the
kind they expect and every message starts with the path.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from qcsa.io.atomic import atomic_write
from qcsa.io.errors import QcsaFormatError

#: What to do about a truncated or corrupt pipeline file (an interrupted copy, a full disk).
REBUILD_HINT = "delete it and rerun the pipeline to rebuild it"

#: Schema metadata key of the JSON metadata :func:`write_parquet` stores.
METADATA_KEY = b"qcsa"


def _require_file(path: Path, what: str, error: type[QcsaFormatError]) -> None:
    if not path.is_file():
        raise error(f"{path}: {what} not found")


def read_parquet(
    path: str | Path, what: str, error: type[QcsaFormatError] = QcsaFormatError
) -> tuple[pd.DataFrame, dict[str, Any] | None]:
    """The table of a parquet file and its JSON metadata (None if absent); ``what`` names the file in errors."""
    path = Path(path)
    _require_file(path, what, error)
    try:
        arrow = pq.read_table(path)
    except Exception as exc:  # pyarrow raises several types for unreadable files
        raise error(f"{path}: not a readable parquet file ({exc}); {REBUILD_HINT}") from None
    raw = (arrow.schema.metadata or {}).get(METADATA_KEY)
    return arrow.to_pandas(), None if raw is None else json.loads(raw)


def write_parquet(table: pd.DataFrame, path: str | Path, metadata: dict[str, Any] | None = None) -> None:
    """Write ``table`` (without its index) atomically; ``metadata`` is stored as JSON in the schema."""
    arrow = pa.Table.from_pandas(table, preserve_index=False)
    if metadata is not None:
        extra = {METADATA_KEY: json.dumps(metadata, sort_keys=True).encode()}
        arrow = arrow.replace_schema_metadata({**(arrow.schema.metadata or {}), **extra})
    with atomic_write(path) as handle:
        pq.write_table(arrow, handle)


def require_columns(
    table: pd.DataFrame, columns: tuple[str, ...], source: str | Path, error: type[QcsaFormatError] = QcsaFormatError
) -> pd.DataFrame:
    """``table`` restricted to ``columns`` in that order; ``error`` naming the missing ones."""
    missing = [c for c in columns if c not in table.columns]
    if missing:
        raise error(f"{source}: missing columns {missing} (expected {list(columns)})")
    return table[list(columns)].reset_index(drop=True)


def read_npz(
    path: str | Path, what: str, keys: tuple[str, ...], error: type[QcsaFormatError] = QcsaFormatError
) -> dict[str, np.ndarray]:
    """Every array of an .npz file (no pickles), which must hold at least ``keys``; errors name the file."""
    path = Path(path)
    _require_file(path, what, error)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except Exception as exc:  # zipfile / numpy raise several types for unreadable files
        raise error(f"{path}: not a readable .npz file ({exc}); {REBUILD_HINT}") from None
    missing = [key for key in keys if key not in arrays]
    if missing:
        raise error(f"{path}: missing keys {missing} (expected {list(keys)})")
    return arrays


def read_csv(
    path: str | Path, what: str, error: type[QcsaFormatError] = QcsaFormatError, **options: Any
) -> pd.DataFrame:
    """A tidy CSV table the pipeline wrote (``pandas.read_csv`` ``options``), checked whole first: a file that is
    empty, whose last line has no line end or whose rows have another field count than the header (a truncated or
    half-copied file) raises ``error`` naming it, where pandas would read the rows left as the whole table."""
    path = Path(path)
    _require_file(path, what, error)
    text = path.read_text(encoding="utf-8", errors="replace")
    rows = list(csv.reader(io.StringIO(text)))
    widths = {len(row) for row in rows}
    if not text.endswith("\n") or len(widths) != 1:
        problem = ("empty" if not text else "its last line has no line end" if not text.endswith("\n")
                   else f"rows of {sorted(widths)} fields")  # fmt: skip
        raise error(f"{path}: not a complete CSV table ({problem}); {REBUILD_HINT}")
    return pd.read_csv(io.StringIO(text), **options)
