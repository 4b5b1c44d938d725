"""The same-budget comparison (paper Sec. V-B, Table IV): sparse selections at QCSA's factor budget.

**Budget.** Per descriptor family, the number of loop factors QCSA inserts
at the main operating point (the rows of ``factors/qcsa/{descriptor}.parquet``);
the paper's 492 is the sum of these over the seven families. Every sparse
row keeps exactly that many factors of the same family, or all of its
candidates when it has fewer (:attr:`Selection.short`).

**Sparse Top1+G-ICP** keeps a subset of the dense Top1+G-ICP factors (pairs
that passed the shared gate), so it registers nothing new: its gate
evaluations are Top1's, one per query group (the registrations happened
before the cut; the paper's G-ICP/q of 1.000 for these rows). The rules, each
with a total, deterministic order (sequence order = the factor set's counters):

* ``top1_score``: global top-k by descriptor score (ascending), then sequence, q, t;
* ``top1_fitness``: global top-k by registration fitness (descending), then
  inlier RMSE (ascending), descriptor score, sequence, q, t;
* ``top1_run_balanced``: round-robin over sequence runs, each run ranked by
  descriptor score: round r takes the r-th best factor of every run that
  still has one; within a round the factors are ordered by score, then
  sequence, q, t, so a partial last round keeps the best-scored ones.

**SeqSLAM** (:mod:`qcsa.admission.seqslam`) ranks its gated matches by its
own score (the ``score`` column, lower is better) with the same global top-k
as ``top1_score``; its gate evaluations are its own proposals.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from qcsa.admission.factors import FactorSet, SequenceInputs, proposal_factors
from qcsa.config import GateConfig


def factor_budget(qcsa: FactorSet) -> int:
    """The factor budget of one descriptor family: the number of loop factors QCSA inserted."""
    return len(qcsa.factors)


def _sequence_index(factors: pd.DataFrame, sequences: list[str]) -> np.ndarray:
    position = {seq: i for i, seq in enumerate(sequences)}
    unknown = sorted(set(factors["seq"]) - set(position))
    if unknown:
        raise ValueError(f"factors of sequences {unknown} not in the sequence order {sequences}")
    return factors["seq"].map(position).to_numpy(dtype=np.int64)


def _take(factors: pd.DataFrame, keys: list[np.ndarray], budget: int) -> pd.DataFrame:
    """The first ``budget`` rows in lexicographic order of ``keys`` (the first key most significant)."""
    order = np.lexsort(keys[::-1])
    return factors.iloc[order[:budget]]


def _base_keys(factors: pd.DataFrame, sequences: list[str]) -> list[np.ndarray]:
    return [_sequence_index(factors, sequences), factors["q"].to_numpy(), factors["t"].to_numpy()]


def rank_by_score(factors: pd.DataFrame, budget: int, sequences: list[str]) -> pd.DataFrame:
    """Global top-``budget`` by ``score`` (ascending), ties by sequence order, q, t."""
    return _take(factors, [factors["score"].to_numpy(), *_base_keys(factors, sequences)], budget)


def rank_by_fitness(factors: pd.DataFrame, budget: int, sequences: list[str]) -> pd.DataFrame:
    """Global top-``budget`` by fitness (descending), ties by inlier RMSE (ascending), score, sequence, q, t."""
    keys = [
        -factors["fitness"].to_numpy(dtype=np.float64),
        factors["inlier_rmse"].to_numpy(dtype=np.float64),
        factors["score"].to_numpy(),
        *_base_keys(factors, sequences),
    ]
    return _take(factors, keys, budget)


def run_balanced(factors: pd.DataFrame, budget: int, sequences: list[str]) -> pd.DataFrame:
    """Round-robin over sequence runs, each ranked by score: the r-th best of every run before any (r+1)-th."""
    by_score = rank_by_score(factors, len(factors), sequences)
    round_index = by_score.groupby("seq", sort=False).cumcount().to_numpy()
    keys = [round_index, by_score["score"].to_numpy(), *_base_keys(by_score, sequences)]
    return _take(by_score, keys, budget)


SelectionRule = Callable[[pd.DataFrame, int, list[str]], pd.DataFrame]
#: The sparse Top1+G-ICP policies of Table IV and their rules.
SPARSE_TOP1_RULES: dict[str, SelectionRule] = {
    "top1_score": rank_by_score,
    "top1_fitness": rank_by_fitness,
    "top1_run_balanced": run_balanced,
}


@dataclass(frozen=True, eq=False)
class Selection:
    """A budget-cut factor set and what it was cut from."""

    factor_set: FactorSet
    budget: int
    n_candidates: int  # factors available before the cut

    @property
    def short(self) -> bool:
        """Whether fewer candidates than the budget existed (all of them were kept)."""
        return self.n_candidates < self.budget

    def __str__(self) -> str:
        kept = self.factor_set.factors
        per_sequence = kept["seq"].value_counts().reindex(self.factor_set.sequences, fill_value=0).to_dict()
        text = (
            f"{len(kept)} of {self.n_candidates} candidates kept ({int(kept['reference_positive'].sum())} "
            f"reference-positive), per sequence {per_sequence}"
        )
        return text + (f"; fewer candidates than the budget {self.budget}: all kept" if self.short else "")


def _cut(factors: pd.DataFrame, counters: pd.DataFrame, budget: int, rule: SelectionRule) -> Selection:
    if budget < 0:
        raise ValueError(f"the factor budget must be non-negative, got {budget}")
    sequences = counters["seq"].tolist()
    kept = rule(factors.reset_index(drop=True), budget, sequences)
    kept = kept.iloc[np.lexsort(_base_keys(kept, sequences)[::-1])].reset_index(drop=True)
    return Selection(FactorSet(kept, counters.copy()), budget, len(factors))


def sparse_top1(top1: FactorSet, budget: int, policy: str) -> Selection:
    """The factors of a sparse Top1+G-ICP ``policy`` (SPARSE_TOP1_RULES) among the dense gated Top1 factors.

    Counters are Top1's: the same query groups, and the gate evaluations that
    produced the candidates.
    """
    if policy not in SPARSE_TOP1_RULES:
        raise ValueError(f"unknown sparse Top1 policy {policy!r} (expected one of {sorted(SPARSE_TOP1_RULES)})")
    if not top1.factors["passed"].all():
        raise ValueError("sparse Top1 selections cut the gated Top1+G-ICP factors (every factor must have passed)")
    return _cut(top1.factors, top1.counters, budget, SPARSE_TOP1_RULES[policy])


def seqslam_cut(gated: FactorSet, budget: int) -> Selection:
    """SeqSLAM's gate-passing matches (one factor per matched query) ranked by SeqSLAM score, cut to the budget.

    ``gated`` holds the passing matches of every sequence with SeqSLAM's own
    counters (query groups, one gate evaluation per proposal).
    """
    if not gated.factors["passed"].all():
        raise ValueError("SeqSLAM factors are cut from gate-passing matches only")
    if gated.factors.duplicated(["seq", "q", "t"]).any():
        raise ValueError("SeqSLAM matches must be unique keyframe pairs")
    return _cut(gated.factors, gated.counters, budget, rank_by_score)


def seqslam_factors(
    proposals: pd.DataFrame, sequences: list[SequenceInputs], config: GateConfig, budget: int
) -> Selection:
    """SeqSLAM's factors: its gate-passing matches on every sequence (one gate evaluation per match), cut to
    ``budget`` by :func:`seqslam_cut`."""
    passing = proposal_factors(proposals, sequences, config, lambda gated, _: (gated[gated["passed"]], len(gated)))
    return seqslam_cut(passing, budget)
