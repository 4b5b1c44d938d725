"""The admission stages' parquet tables (proposals, factors) and their format error.

Reading, writing and column checks are :mod:`qcsa.io.files`'; the two readers
here raise :class:`TableFormatError`, the error of these tables.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pandas as pd

from qcsa.io import files
from qcsa.io.errors import QcsaFormatError
from qcsa.io.files import write_parquet

__all__ = ["TableFormatError", "read_parquet", "require_columns", "write_parquet"]


class TableFormatError(QcsaFormatError):
    """A proposals or factors table does not follow its contract; the message names the file (trajectory tables
    raise :class:`qcsa.pgo.trajectories.TrajectoryFormatError`)."""


def read_parquet(path: str | Path, what: str) -> tuple[pd.DataFrame, dict[str, Any] | None]:
    """The table of an admission parquet file and its JSON metadata (None if absent); ``what`` names it in errors."""
    return files.read_parquet(path, what, TableFormatError)


def require_columns(table: pd.DataFrame, columns: tuple[str, ...], source: str | Path) -> pd.DataFrame:
    """``table`` restricted to ``columns`` in that order; TableFormatError naming the missing ones."""
    return files.require_columns(table, columns, source, TableFormatError)
