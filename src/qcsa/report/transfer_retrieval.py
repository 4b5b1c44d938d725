"""Retrieval on the transfer anchors (beside Table VI): does the descriptor find the true place at all?

Table VI counts what each policy accepts; this table says what the policies had to choose from. Per query
anchor of one (family, evaluation), over the database anchors of the cross-sequence score matrix
(``transfer/scores/<descriptor>/<query>__<database>.npz`` restricted to the anchors, lower score better, ties
to the lower index as :func:`qcsa.scores.retrieval.top_m`):

* the query is *answerable* when some database anchor is reference-positive (< ``positive_max_m``);
* R@1 / R@M: the share of answerable queries whose rank-1 / some top-M candidate is positive;
* true-place rank: the rank (1 = best) of the best-scoring positive database anchor, median over the
  answerable queries; with n database anchors, a descriptor blind to the place puts it near n / 2;
* rank-1 offset: the reference distance (m) between the query anchor and its rank-1 database anchor,
  median over every query with a candidate; a world that repeats with period L shows medians near L;
* score gap: the true place's best score minus the rank-1 score (0 when rank 1 is positive), median over
  the answerable queries, in the family's score units.

Rows per (family, evaluation) and per family over the evaluations (``evaluation`` "all": counts summed,
medians over the pooled queries).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from qcsa.descriptors.registry import descriptor_label
from qcsa.report.helipr_fixed import ALL_EVALUATIONS, evaluation_name
from qcsa.report.tables import Column, escape_latex, write_table
from qcsa.scores.storage import ScoreFile
from qcsa.transfer.anchors import TransferAnchors

TRANSFER_RETRIEVAL_COLUMNS = [
    Column("label", "Descriptor", "l"),
    Column("answerable", "Answ. q.", fmt="{:d}"),
    Column("recall_at_1", "R@1", fmt="{:.3f}"),
    Column("recall_at_m", "R@M", fmt="{:.3f}"),
    Column("true_rank_median", "True rank", fmt="{:.0f}"),
    Column("database_anchors_median", "DB anchors", fmt="{:.0f}"),
    Column("rank1_offset_median_m", "Rank-1 off. (m)", fmt="{:.1f}"),
    Column("score_gap_median", "Score gap", fmt="{:.3f}"),
]


@dataclass(frozen=True)
class AnchorRetrieval:
    """Per query anchor of one (family, evaluation): (Qa,) arrays, NaN / -1 where undefined."""

    descriptor: str
    evaluation: str
    answerable: np.ndarray  # bool: some database anchor is positive
    true_rank: np.ndarray  # float: rank of the best positive database anchor (1 = best), NaN if none
    rank1_offset_m: np.ndarray  # float: reference distance to the rank-1 anchor, NaN if no candidate
    score_gap: np.ndarray  # float: best positive score - rank-1 score, NaN if not answerable
    n_database_anchors: int


def anchor_retrieval(score_file: ScoreFile, anchors: TransferAnchors) -> AnchorRetrieval:
    """Rank of the true place and rank-1 offset of every query anchor (module docstring)."""
    scores = score_file.scores[np.ix_(anchors.query_anchors, anchors.database_anchors)].astype(np.float64)
    if scores.shape[1] == 0:
        raise ValueError(f"{score_file.descriptor}/{score_file.query_seq}: no database anchors")
    filled = np.where(np.isnan(scores), np.inf, scores)
    order = np.argsort(filled, axis=1, kind="stable")
    rank = np.empty_like(order)
    np.put_along_axis(rank, order, np.arange(1, filled.shape[1] + 1)[None, :], axis=1)
    positive = anchors.positive & np.isfinite(filled)
    answerable = positive.any(axis=1)
    rows = np.arange(len(filled))
    rank1 = order[:, 0]
    rank1_score = filled[rows, rank1]
    best_positive = np.where(positive, filled, np.inf).min(axis=1)
    return AnchorRetrieval(
        descriptor=score_file.descriptor,
        evaluation=evaluation_name(score_file.query_seq, score_file.database_seq),
        answerable=answerable,
        true_rank=np.where(answerable, np.where(positive, rank, rank.shape[1] + 1).min(axis=1), np.nan),
        rank1_offset_m=np.where(np.isfinite(rank1_score), anchors.distance_m[rows, rank1], np.nan),
        score_gap=np.where(answerable, best_positive - rank1_score, np.nan),
        n_database_anchors=int(filled.shape[1]),
    )


def _median(values: np.ndarray) -> float:
    finite = values[np.isfinite(values)]
    return float(np.median(finite)) if len(finite) else float("nan")


def _summary(descriptor: str, evaluation: str, parts: list[AnchorRetrieval], top_m: int) -> dict:
    answerable = np.concatenate([p.answerable for p in parts])
    true_rank = np.concatenate([p.true_rank for p in parts])
    n_answerable = int(answerable.sum())
    return {
        "descriptor": descriptor,
        "label": descriptor_label(descriptor),
        "evaluation": evaluation,
        "query_anchors": len(answerable),
        "answerable": n_answerable,
        "recall_at_1": float((true_rank == 1).sum() / n_answerable) if n_answerable else float("nan"),
        "recall_at_m": float((true_rank <= top_m).sum() / n_answerable) if n_answerable else float("nan"),
        "top_m": top_m,
        "true_rank_median": _median(true_rank),
        "database_anchors_median": float(np.median([p.n_database_anchors for p in parts])),
        "rank1_offset_median_m": _median(np.concatenate([p.rank1_offset_m for p in parts])),
        "score_gap_median": _median(np.concatenate([p.score_gap for p in parts])),
    }


def transfer_retrieval_rows(parts: list[AnchorRetrieval], top_m: int) -> pd.DataFrame:
    """One row per (family, evaluation), then one per family over its evaluations, families in input order."""
    if not parts:
        raise ValueError("no transfer retrieval results")
    descriptors = list(dict.fromkeys(p.descriptor for p in parts))
    detail = [_summary(p.descriptor, p.evaluation, [p], top_m) for p in parts]
    family = [_summary(d, ALL_EVALUATIONS, [p for p in parts if p.descriptor == d], top_m) for d in descriptors]
    return pd.DataFrame(detail + family)


def transfer_retrieval_caption(dataset: str, n_evaluations: int, top_m: int, positive_max_m: float) -> str:
    """The LaTeX caption: what each column measures."""
    return escape_latex(
        f"Retrieval on the {dataset} transfer anchors, per descriptor family over its {n_evaluations} "
        f"evaluations (beside Table VI: what the policies choose from). Answ. q.: query anchors with a "
        f"reference-positive database anchor (< {positive_max_m:g} m); R@1 / R@M: share of them whose rank-1 / "
        f"some top-{top_m} candidate is positive; True rank: median rank of the best-scoring positive database "
        "anchor (1 = best) out of the median DB anchors per evaluation (a descriptor blind to the place puts it "
        "near half of them); Rank-1 off.: median reference distance from the query anchor to its rank-1 "
        "anchor; Score gap: median of the true place's best score minus the rank-1 score, in the family's "
        "score units (0 when rank 1 is the true place)."
    )


def write_transfer_retrieval(rows: pd.DataFrame, tex_path: str | Path, csv_path: str | Path, caption: str) -> None:
    """The per-family rows (``evaluation`` "all") as LaTeX, every row unrounded as CSV."""
    family = rows[rows["evaluation"] == ALL_EVALUATIONS]
    write_table(family, TRANSFER_RETRIEVAL_COLUMNS, tex_path, csv_path, caption, "tab:transfer_retrieval",
                csv_rows=rows)  # fmt: skip
