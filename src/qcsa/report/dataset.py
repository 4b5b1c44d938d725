"""The dataset table: per-sequence statistics of the evaluation sequences.

``skipped_scans`` counts the scans of a recording its import skipped (half-written scan files, gaps in the
reference or odometry; ``qcsa.io.sources.import_real_sequence`` records the count in the keyframe table's
metadata). It is always in the CSV; the LaTeX table shows it only when some sequence skipped a scan, so a
dataset without any (the embedded simulated one) keeps its table as before. ``dropped_scans`` likewise counts the
scans before or after the reference / odometry time range (a ground truth shorter than the recording).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from qcsa.config import AliasingConfig
from qcsa.io.errors import SequenceFormatError
from qcsa.io.files import read_parquet
from qcsa.io.sequence import planar_poses
from qcsa.labels import ReferenceLabels
from qcsa.metrics.trajectory import ate_xy_rmse, max_xy_error
from qcsa.poses import path_length
from qcsa.report.tables import Column
from qcsa.scores.retrieval import RetrievalQuality

DATASET_COLUMNS = [
    Column("seq", "Seq.", "l"),
    Column("keyframes", "KFs", fmt="{:d}"),
    Column("length_m", "Length [m]", fmt="{:.1f}"),
    Column("duration_s", "Duration [s]", fmt="{:.0f}"),
    Column("ref_loop_pairs", "Ref. loops", fmt="{:d}"),
    Column("ref_segments", "Ref. seg.", fmt="{:d}"),
    Column("pos_cluster_pairs", "Pos. cl. pairs", fmt="{:d}"),
    Column("odom_ate_m", "Odom. ATE [m]", fmt="{:.3f}"),
    Column("odom_max_error_m", "Odom. max [m]", fmt="{:.2f}"),
    Column("revisit_queries", "Revisit q.", fmt="{:d}"),
    Column("alias_rate", "Far top-1", fmt="{:.3f}"),
]
#: The LaTeX columns of skipped and dropped scans, after "KFs", each shown only when some sequence has one.
SKIPPED_COLUMN = Column("skipped_scans", "Skipped scans", fmt="{:d}")
DROPPED_COLUMN = Column("dropped_scans", "Dropped scans", fmt="{:d}")


def import_count(keyframes_path: str | Path, key: str) -> int:
    """A count the import of a sequence recorded in its keyframe table's metadata (``skipped``, ``dropped``; 0
    when it has none: simulated sequences and imports before the count existed)."""
    _, metadata = read_parquet(keyframes_path, "keyframe table", SequenceFormatError)
    return int(((metadata or {}).get("import") or {}).get(key, 0))


def skipped_scans(keyframes_path: str | Path) -> int:
    """Scans the import of a sequence skipped (:func:`import_count`)."""
    return import_count(keyframes_path, "skipped")


def dropped_scans(keyframes_path: str | Path) -> int:
    """Scans the import of a sequence dropped outside the reference / odometry time range (:func:`import_count`)."""
    return import_count(keyframes_path, "dropped")


def dataset_columns(rows: pd.DataFrame) -> list[Column]:
    """The LaTeX columns: :data:`DATASET_COLUMNS`, with :data:`SKIPPED_COLUMN` and :data:`DROPPED_COLUMN` after
    "KFs" where some row skipped or dropped scans."""
    extra = [c for c in (SKIPPED_COLUMN, DROPPED_COLUMN) if c.key in rows and (rows[c.key] > 0).any()]
    return [DATASET_COLUMNS[0], DATASET_COLUMNS[1], *extra, *DATASET_COLUMNS[2:]]


def sequence_statistics(
    name: str,
    keyframes: pd.DataFrame,
    labels: ReferenceLabels,
    aliasing: RetrievalQuality,
    skipped: int = 0,
    dropped: int = 0,
) -> dict:
    """One row of the dataset table (lengths in metres, durations in seconds; ``skipped`` and ``dropped`` scans on
    import)."""
    reference = planar_poses(keyframes, "ref")
    odometry = planar_poses(keyframes, "odo")
    return {
        "seq": name,
        "keyframes": len(keyframes),
        "length_m": float(path_length(keyframes[["ref_x", "ref_y", "ref_z"]].to_numpy())[-1]),
        "duration_s": float(keyframes["stamp"].iloc[-1] - keyframes["stamp"].iloc[0]),
        "ref_loop_pairs": len(labels.loop_pairs),
        "ref_segments": labels.n_segments,
        "pos_cluster_pairs": len(labels.positive_cluster_pairs),
        "odom_ate_m": ate_xy_rmse(reference[:, :2], odometry[:, :2]),
        "odom_max_error_m": max_xy_error(reference[:, :2], odometry[:, :2]),
        "revisit_queries": aliasing.revisit_queries,
        "alias_rate": aliasing.wrong_far_top1,
        "recall_at_1": aliasing.recall_at_1,
        "skipped_scans": int(skipped),
        "dropped_scans": int(dropped),
    }


SUMMED = (
    "keyframes", "length_m", "duration_s", "ref_loop_pairs", "ref_segments", "pos_cluster_pairs", "revisit_queries",
    "skipped_scans", "dropped_scans",
)


def dataset_summary(rows: pd.DataFrame) -> pd.DataFrame:
    """The "All" row: counts and lengths summed, odometry ATE averaged over sequences,
    odometry max error the worst sequence's, retrieval rates pooled over revisit queries."""
    summary = {column: rows[column].sum() for column in SUMMED if column in rows}
    summary |= {
        "seq": "All",
        "odom_ate_m": rows["odom_ate_m"].mean(),
        "odom_max_error_m": rows["odom_max_error_m"].max(),
    }
    queries = rows["revisit_queries"].to_numpy()
    for column in ("alias_rate", "recall_at_1"):
        rates = rows[column].to_numpy()
        has = queries > 0
        summary[column] = float(np.sum(rates[has] * queries[has]) / queries.sum()) if queries.sum() else np.nan
    return pd.DataFrame([summary])[rows.columns]


def dataset_caption(dataset: str, aliasing: AliasingConfig, skipped: bool = False, dropped: bool = False) -> str:
    """The LaTeX caption of the dataset table: what Odom. ATE and far top-1 measure (and, with ``skipped`` /
    ``dropped``, the skipped- and dropped-scans columns)."""
    return (
        f"Evaluation sequences of the {dataset.replace('_', ' ')} dataset. "
        "Odom.\\ ATE is the odometry-only XY RMSE against the reference (All: mean over sequences; "
        "Odom.\\ max: worst error); far top-1 is the share of queries with a true revisit "
        f"(a keyframe within {aliasing.revisit_radius_m:g}\\,m beyond the exclusion) whose "
        f"{aliasing.descriptor.replace('_', ' ')} top-1 lies on a wrong place more than "
        f"{aliasing.wrong_far_m:g}\\,m away (All: pooled)."
        + (
            " Skipped scans: scans of the recording left out on import (half-written scan files, scans in a gap "
            "of the reference or odometry wider than the interpolation tolerance)."
            if skipped
            else ""
        )
        + (
            " Dropped scans: scans before or after the time range of the reference or odometry, left out on import."
            if dropped
            else ""
        )
    )
