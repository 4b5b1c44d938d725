"""The admission funnel: where a policy's factor count comes from, stage by stage.

Per policy, descriptor and sequence, recomputed from the same inputs the factor jobs read:

* ``queries``: query groups (keyframes with a retrieval candidate), split by query kind
  (:func:`qcsa.diagnostics.calibration_validity.query_kinds`: the classes of the query's candidate paths at
  the main horizon, classified as the calibration classifies them);
* ``triggered``: queries whose admission stage asks for geometry, split by kind. QCSA: Z_q >= a_delta of the
  fold (main delta and horizon); Top1: every query group (its rank-1 pair); SeqSLAM: every query with a
  SeqSLAM match;
* ``representatives``: pairs of the triggered queries (QCSA: the first/middle/last pairs of pi*(q); Top1 and
  SeqSLAM: one per triggered query), ``suppressed``: representatives skipped because a factor on the same
  odometry motion-cluster pair was inserted within ``suppression_frames`` (QCSA only), ``gate_evaluations``:
  the registrations the policy asks for, ``passed``: those the precision gate accepts;
* ``factors``: the rows of the policy's factor file (QCSA and Top1: the passing evaluations; SeqSLAM: the
  passing matches cut to QCSA's budget), ``tp`` / ``fp``: factor rows on a reference-positive / negative
  cluster pair (rows, not the unique cluster pairs of P), and ``fp`` split by
  :func:`qcsa.metrics.factor_quality.false_factor_kinds`.

:func:`check_against_factors` makes the recomputation agree with the factor file and its counters (query
groups, gate evaluations, the inserted pairs, TP) or raises :class:`FunnelMismatchError`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from qcsa.admission.factors import FactorSet, SequenceInputs, join_gate_results
from qcsa.admission.proposals import PROPOSAL_COLUMNS
from qcsa.admission.qcsa import SegmentSettings, suppressed_insertion, triggered_representatives
from qcsa.calibration import FoldCalibration
from qcsa.config import GateConfig
from qcsa.diagnostics.calibration_validity import QUERY_KINDS, candidate_path_classes, query_kinds
from qcsa.errors import QcsaError
from qcsa.labels import ReferenceLabels, motion_clusters
from qcsa.metrics.counts import factor_is_true
from qcsa.metrics.factor_quality import FALSE_FACTOR_KINDS, false_factor_kinds

POOLED = "pooled"
FUNNEL_POLICIES = ("qcsa", "top1", "seqslam")
FUNNEL_COLUMNS = (
    "policy", "descriptor", "queries", *(f"queries_{k}" for k in QUERY_KINDS),
    "triggered", *(f"triggered_{k}" for k in QUERY_KINDS), "representatives", "suppressed", "gate_evaluations",
    "passed", "factors", "tp", "fp", *(f"fp_{k}" for k in FALSE_FACTOR_KINDS),
)  # fmt: skip


class FunnelMismatchError(QcsaError, RuntimeError):
    """The recomputed funnel disagrees with a factor file or its counters."""


@dataclass(frozen=True, eq=False)
class SequenceFunnel:
    """One policy's stages on one sequence.

    ``kinds`` (N,) query kind of every keyframe, ``has_candidate`` (N,) whether it is a query group,
    ``triggered`` (N,) whether it asks for geometry; ``evaluated`` (E, 2) the (q, t) pairs registered, in
    processing order, ``passed`` (E,) the gate's decision on each; ``inserted`` (F, 2) the pairs the policy
    inserts before any budget cut.
    """

    seq: str
    kinds: np.ndarray
    has_candidate: np.ndarray
    triggered: np.ndarray
    n_representatives: int
    n_suppressed: int
    evaluated: np.ndarray
    passed: np.ndarray
    inserted: np.ndarray


def qcsa_sequence_funnel(
    seq: str,
    kinds: np.ndarray,
    has_candidate: np.ndarray,
    triggered_reps: pd.DataFrame,
    cluster_pairs: np.ndarray,
    suppression_frames: int,
) -> SequenceFunnel:
    """QCSA's stages from its triggered representatives (``q``, ``t``, ``segment_id`` = anchor, ``passed``),
    in processing order, and their (R, 2) odometry motion-cluster pairs; the gate is on."""
    passed = triggered_reps["passed"].to_numpy(dtype=bool)
    evaluated, inserted = suppressed_insertion(
        triggered_reps["segment_id"].to_numpy(), cluster_pairs, passed, suppression_frames
    )
    pairs = triggered_reps[["q", "t"]].to_numpy(dtype=np.int64).reshape(-1, 2)
    triggered = np.zeros(len(kinds), dtype=bool)
    triggered[triggered_reps["segment_id"].to_numpy(dtype=np.int64)] = True
    return SequenceFunnel(
        seq, kinds, has_candidate, triggered, len(pairs), int((~evaluated).sum()),
        pairs[evaluated], passed[evaluated], pairs[inserted],
    )  # fmt: skip


def single_pair_sequence_funnel(
    seq: str, kinds: np.ndarray, has_candidate: np.ndarray, gated: pd.DataFrame
) -> SequenceFunnel:
    """Top1's or SeqSLAM's stages from its gated proposals (``q``, ``t``, ``passed``), one per triggered query:
    every proposal is registered, nothing is suppressed, the passing ones are inserted."""
    if gated["q"].duplicated().any():
        raise ValueError(f"{seq}: a single-pair policy proposes one pair per query")
    pairs = gated[["q", "t"]].to_numpy(dtype=np.int64).reshape(-1, 2)
    passed = gated["passed"].to_numpy(dtype=bool)
    triggered = np.zeros(len(kinds), dtype=bool)
    triggered[pairs[:, 0]] = True
    return SequenceFunnel(seq, kinds, has_candidate, triggered, len(pairs), 0, pairs, passed, pairs[passed])


def _sorted_pairs(pairs: np.ndarray) -> np.ndarray:
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


def check_against_factors(
    funnel: SequenceFunnel, factor_set: FactorSet, labels: ReferenceLabels, *, budget_cut: bool, source: str
) -> None:
    """Raise :class:`FunnelMismatchError` unless the funnel reproduces ``factor_set`` on its sequence.

    Checked: query groups and gate evaluations against the counters; the factor file's pairs equal the
    recomputed insertions (``budget_cut``: are a subset of the passing evaluations); its
    ``reference_positive`` column equals the labels' verdict on its pairs.
    """
    n_query_groups, n_gate_evaluations = factor_set.counter(funnel.seq)
    factors = factor_set.of(funnel.seq)
    file_pairs = _sorted_pairs(factors[["q", "t"]].to_numpy())
    problems = []
    if int(funnel.has_candidate.sum()) != n_query_groups:
        problems.append(f"{int(funnel.has_candidate.sum())} query groups, the counters say {n_query_groups}")
    if (funnel.triggered & ~funnel.has_candidate).any():
        problems.append("a query without a candidate triggered")
    if len(funnel.evaluated) != n_gate_evaluations:
        problems.append(f"{len(funnel.evaluated)} gate evaluations, the counters say {n_gate_evaluations}")
    if budget_cut:
        passing = pd.MultiIndex.from_arrays(funnel.evaluated[funnel.passed].T)
        if not pd.MultiIndex.from_arrays(file_pairs.T).isin(passing).all():
            problems.append("a factor is not a passing gate evaluation")
    elif not np.array_equal(_sorted_pairs(funnel.inserted), file_pairs):
        problems.append(f"{len(funnel.inserted)} recomputed factors differ from the file's {len(file_pairs)}")
    n_true = int(factor_is_true(labels, file_pairs).sum()) if len(file_pairs) else 0
    n_true_file = int(factors["reference_positive"].sum())
    if n_true != n_true_file:
        problems.append(f"{n_true} reference-positive factors, the file says {n_true_file}")
    if problems:
        raise FunnelMismatchError(f"{source}, sequence {funnel.seq}: " + "; ".join(problems))


def check_budget(n_factors: int, n_passed: int, budget: int, source: str) -> None:
    """Raise :class:`FunnelMismatchError` unless a budget-cut policy kept min(budget, passing) factors."""
    if n_factors != min(budget, n_passed):
        raise FunnelMismatchError(
            f"{source}: {n_factors} factors, expected min(budget {budget}, passing matches {n_passed})"
        )


def funnel_row(
    policy: str,
    descriptor: str,
    funnels: list[SequenceFunnel],
    factors: pd.DataFrame,
    *,
    loop_max_distance_m: float,
    loop_max_rotation_deg: float,
    near_miss_m: float,
) -> dict:
    """The stage counts of one (policy, descriptor) summed over its sequences; ``factors`` its factor file rows,
    false ones split with the reference-loop tolerance (m, deg) and the near-miss radius (m)."""
    row: dict = {"policy": policy, "descriptor": descriptor}
    kinds = np.concatenate([f.kinds[f.has_candidate] for f in funnels])
    triggered_kinds = np.concatenate([f.kinds[f.triggered] for f in funnels])
    row["queries"] = len(kinds)
    row |= {f"queries_{k}": int((kinds == k).sum()) for k in QUERY_KINDS}
    row["triggered"] = len(triggered_kinds)
    row |= {f"triggered_{k}": int((triggered_kinds == k).sum()) for k in QUERY_KINDS}
    row["representatives"] = sum(f.n_representatives for f in funnels)
    row["suppressed"] = sum(f.n_suppressed for f in funnels)
    row["gate_evaluations"] = sum(len(f.evaluated) for f in funnels)
    row["passed"] = int(sum(f.passed.sum() for f in funnels))
    false_kinds = false_factor_kinds(
        factors,
        loop_max_distance_m=loop_max_distance_m,
        loop_max_rotation_deg=loop_max_rotation_deg,
        near_miss_m=near_miss_m,
    )
    row["factors"] = len(factors)
    row["tp"] = int(factors["reference_positive"].sum())
    row["fp"] = len(factors) - row["tp"]
    row |= {f"fp_{k}": int((false_kinds == k).sum()) for k in FALSE_FACTOR_KINDS}
    return row


def funnel_table(rows: list[dict]) -> pd.DataFrame:
    """Rows per (policy, descriptor), each policy's block followed by its pooled row (counts summed)."""
    table = pd.DataFrame(rows, columns=list(FUNNEL_COLUMNS))
    counts = list(FUNNEL_COLUMNS[2:])
    blocks = []
    for policy in dict.fromkeys(table["policy"]):
        block = table[table["policy"] == policy]
        pooled = {"policy": policy, "descriptor": POOLED, **block[counts].sum().astype(int).to_dict()}
        blocks.append(pd.concat([block, pd.DataFrame([pooled])], ignore_index=True))
    return pd.concat(blocks, ignore_index=True)[list(FUNNEL_COLUMNS)]


# --------------------------------------------------------------------------- the three policies on loaded inputs


@dataclass(frozen=True)
class FunnelSettings:
    """What the funnel reads of the config: QCSA's segments, main delta and suppression (keyframes), the gate
    thresholds, the motion-cluster size (m), the overlap rule of the path classes, the reference-loop
    tolerance (m, deg) and the near-miss radius (m)."""

    segments: SegmentSettings
    delta: float
    suppression_frames: int
    gate: GateConfig
    cluster_size_m: float
    overlap_min_pairs: int
    overlap_max_gap: int
    loop_max_distance_m: float
    loop_max_rotation_deg: float
    near_miss_m: float


def descriptor_funnels(
    inputs: list[SequenceInputs],
    folds: list[FoldCalibration],
    proposals: dict[str, pd.DataFrame],
    factor_sets: dict[str, FactorSet],
    settings: FunnelSettings,
    source: str,
) -> list[dict]:
    """Funnel rows of QCSA (main delta and horizon), Top1 and SeqSLAM for one descriptor, checked against
    ``factor_sets`` (policy -> factor file); ``folds`` are the main-horizon folds in ``inputs`` order and
    ``proposals`` holds the Top1 and SeqSLAM proposal tables."""
    funnels: dict[str, list[SequenceFunnel]] = {policy: [] for policy in FUNNEL_POLICIES}
    segments = settings.segments
    for item, fold in zip(inputs, folds, strict=True):
        _, classes = candidate_path_classes(
            item.score_file, item.labels, directions=segments.directions, horizon=tuple(segments.horizon),
            min_pairs=settings.overlap_min_pairs, max_gap=settings.overlap_max_gap,
        )  # fmt: skip
        kinds, has_candidate = query_kinds(classes), item.score_file.topm_idx[:, 0] >= 0
        triggered = triggered_representatives(item.score_file, fold, settings.delta, segments).triggered
        gated = join_gate_results(triggered[list(PROPOSAL_COLUMNS)], item.gate_table, settings.gate)
        odometry = item.keyframes[["odo_x", "odo_y", "odo_z"]].to_numpy(dtype=np.float64)
        clusters = motion_clusters(odometry, cluster_size_m=settings.cluster_size_m)
        cluster_pairs = clusters[gated[["q", "t"]].to_numpy(dtype=np.int64)].reshape(-1, 2)
        funnels["qcsa"].append(
            qcsa_sequence_funnel(item.seq, kinds, has_candidate, gated, cluster_pairs, settings.suppression_frames)
        )
        for policy in ("top1", "seqslam"):
            table = proposals[policy]
            gated = join_gate_results(table[table["seq"] == item.seq], item.gate_table, settings.gate)
            funnels[policy].append(single_pair_sequence_funnel(item.seq, kinds, has_candidate, gated))
    rows = []
    for policy, policy_funnels in funnels.items():
        where = f"{source} {policy}"
        for funnel, item in zip(policy_funnels, inputs, strict=True):
            cut = policy == "seqslam"
            check_against_factors(funnel, factor_sets[policy], item.labels, budget_cut=cut, source=where)
        n_passed = int(sum(f.passed.sum() for f in policy_funnels))
        if policy == "seqslam":
            check_budget(len(factor_sets[policy].factors), n_passed, len(factor_sets["qcsa"].factors), where)
        rows.append(
            funnel_row(
                policy, inputs[0].score_file.descriptor, policy_funnels, factor_sets[policy].factors,
                loop_max_distance_m=settings.loop_max_distance_m,
                loop_max_rotation_deg=settings.loop_max_rotation_deg, near_miss_m=settings.near_miss_m,
            )
        )  # fmt: skip
    return rows
