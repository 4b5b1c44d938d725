"""Trajectory tables: optimised SE(2) poses per sequence (``pgo/{policy}/{descriptor}.parquet``).

Columns TRAJECTORY_COLUMNS: ``seq, k, x, y, yaw`` (keyframe index, metres,
radians). Reading needs no pose-graph library, so figure jobs stay light. A file that does not follow the
format raises :class:`TrajectoryFormatError` naming it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from qcsa.io.errors import QcsaFormatError
from qcsa.io.files import read_parquet, require_columns, write_parquet

TRAJECTORY_COLUMNS = ("seq", "k", "x", "y", "yaw")


class TrajectoryFormatError(QcsaFormatError):
    """A trajectory table does not follow its format; the message names the file."""


def trajectory_rows(seq: str, poses: np.ndarray) -> pd.DataFrame:
    """TRAJECTORY_COLUMNS rows of one sequence's (N, 3) poses."""
    x, y, yaw = np.asarray(poses, dtype=np.float64).T
    return pd.DataFrame({"seq": seq, "k": np.arange(len(x)), "x": x, "y": y, "yaw": yaw})


def write_trajectories(table: pd.DataFrame, path: str | Path) -> None:
    """Write a trajectory table atomically."""
    write_parquet(require_columns(table, TRAJECTORY_COLUMNS, path, TrajectoryFormatError), path)


def read_trajectories(path: str | Path) -> dict[str, np.ndarray]:
    """``pgo/...parquet`` as {seq: (N, 3) poses}, in file order."""
    table, _ = read_parquet(path, "trajectory table", TrajectoryFormatError)
    table = require_columns(table, TRAJECTORY_COLUMNS, path, TrajectoryFormatError)
    return {
        str(seq): group.sort_values("k")[["x", "y", "yaw"]].to_numpy(dtype=np.float64)
        for seq, group in table.groupby("seq", sort=False)
    }
