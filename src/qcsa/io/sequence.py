"""The keyframe table of the standard sequence format.

A sequence lives in one folder::

    keyframes.parquet   one row per keyframe k (columns: KEYFRAME_COLUMNS)
    scans/              one scan per keyframe, sensor frame (see qcsa.io.scans)

Poses are sensor poses in a common world frame: position in metres and a unit
quaternion (w, x, y, z). ``ref_*`` is the reference trajectory (ground truth for
simulated data), ``odo_*`` the odometry the robot itself would have. ``stamp`` is
in seconds and strictly increasing; ``frame_id`` indexes the source's frame
stream the keyframe was selected from.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from qcsa.io.errors import SequenceFormatError
from qcsa.io.files import read_parquet
from qcsa.io.scans import ScanStore, open_scans
from qcsa.poses import quaternion_to_yaw

POSE_FIELDS = ("x", "y", "z", "qw", "qx", "qy", "qz")
KEYFRAME_COLUMNS = (
    ["k", "frame_id", "stamp"]
    + [f"ref_{f}" for f in POSE_FIELDS]
    + [f"odo_{f}" for f in POSE_FIELDS]
)


def keyframe_table(
    frame_id: np.ndarray, stamp: np.ndarray, ref_pose: np.ndarray, odo_pose: np.ndarray
) -> pd.DataFrame:
    """Build the keyframe table from (N,) frame ids and stamps and (N, 7) poses."""
    table = pd.DataFrame({"k": np.arange(len(stamp), dtype=np.int64)})
    table["frame_id"] = np.asarray(frame_id, dtype=np.int64)
    table["stamp"] = np.asarray(stamp, dtype=np.float64)
    for prefix, pose in (("ref", ref_pose), ("odo", odo_pose)):
        pose = np.asarray(pose, dtype=np.float64)
        for i, field in enumerate(POSE_FIELDS):
            table[f"{prefix}_{field}"] = pose[:, i]
    return table


def validate_keyframes(table: pd.DataFrame, source: str | Path) -> pd.DataFrame:
    """Check columns, finiteness, indexing, time order and quaternion norms."""
    missing = [c for c in KEYFRAME_COLUMNS if c not in table.columns]
    if missing:
        raise SequenceFormatError(f"{source}: missing columns {missing}")
    if len(table) == 0:
        raise SequenceFormatError(f"{source}: no keyframes")
    values = table[KEYFRAME_COLUMNS].to_numpy(dtype=np.float64)
    if not np.isfinite(values).all():
        bad = table.index[~np.isfinite(values).all(axis=1)][0]
        raise SequenceFormatError(f"{source}: non-finite value in keyframe row {bad}")
    if not np.array_equal(table["k"].to_numpy(), np.arange(len(table))):
        raise SequenceFormatError(f"{source}: column k must be 0, 1, ..., N-1 in order")
    steps = np.diff(table["stamp"].to_numpy())
    if (steps <= 0).any():
        bad = int(np.argmax(steps <= 0)) + 1
        raise SequenceFormatError(f"{source}: stamps not strictly increasing at keyframe {bad}")
    for prefix in ("ref", "odo"):
        q = table[[f"{prefix}_q{a}" for a in "wxyz"]].to_numpy()
        norm_error = np.abs(np.linalg.norm(q, axis=1) - 1.0)
        if (norm_error > 1e-3).any():
            bad = int(np.argmax(norm_error > 1e-3))
            raise SequenceFormatError(
                f"{source}: {prefix} quaternion of keyframe {bad} is not unit length"
            )
    return table[KEYFRAME_COLUMNS].reset_index(drop=True)


def write_keyframes(table: pd.DataFrame, path: str | Path) -> None:
    """Validate and write a keyframe table to parquet."""
    validate_keyframes(table, path).to_parquet(path, index=False)


def read_keyframes(path: str | Path) -> pd.DataFrame:
    """Read and validate ``keyframes.parquet``."""
    table, _ = read_parquet(path, "keyframe table", SequenceFormatError)
    return validate_keyframes(table, path)


def planar_poses(table: pd.DataFrame, prefix: str) -> np.ndarray:
    """(N, 3) planar poses (x, y, yaw) of the ``ref`` or ``odo`` trajectory."""
    quaternions = table[[f"{prefix}_q{a}" for a in "wxyz"]].to_numpy()
    return np.column_stack(
        [table[f"{prefix}_x"].to_numpy(), table[f"{prefix}_y"].to_numpy(), quaternion_to_yaw(quaternions)]
    )


@dataclass(frozen=True)
class Sequence:
    """A loaded sequence: the keyframe table and lazily loaded scans."""

    name: str
    keyframes: pd.DataFrame
    scans: ScanStore

    def __len__(self) -> int:
        return len(self.keyframes)


def load_sequence(folder: str | Path) -> Sequence:
    """Open a sequence folder; checks that there is exactly one scan per keyframe."""
    folder = Path(folder)
    keyframes = read_keyframes(folder / "keyframes.parquet")
    scans = open_scans(folder / "scans")
    if len(scans) != len(keyframes):
        raise SequenceFormatError(
            f"{folder / 'scans'}: {len(scans)} scans for {len(keyframes)} keyframes"
        )
    return Sequence(folder.name, keyframes, scans)
