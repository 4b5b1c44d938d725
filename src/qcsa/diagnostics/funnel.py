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

**MapClosures** (:func:`map_closures_funnel_rows`; policies ``map_closures``, ``map_closures_gicp``) uses no
descriptor: one row per policy, with :data:`qcsa.policies.MAP_CLOSURES_FAMILY` as its ``descriptor``, recomputed from
the closures files (:mod:`qcsa.admission.map_closures_factors`). ``queries``: the keyframes ``q >=
retrieval.exclusion_frames`` (its factor files' query groups); no query kinds (those columns are missing);
``triggered``: the query keyframes (query-map anchors) with a closure above the inlier threshold;
``representatives``: those closures (the proposals), none suppressed; ``gate_evaluations``: every closure for
``map_closures_gicp``, none for ``map_closures``, whose ``passed`` is missing (no gate: its inlier test admits every
closure); ``factors`` and the TP/FP split as above.

:func:`check_against_factors` makes the recomputation agree with the factor file and its counters (query
groups, gate evaluations, the inserted pairs, TP) or raises :class:`FunnelMismatchError`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from qcsa.admission.factors import FactorSet, SequenceInputs, join_gate_results, keyframe_pairs, pairs_among
from qcsa.admission.map_closures import MapClosuresResult
from qcsa.admission.map_closures_factors import closure_proposals
from qcsa.admission.proposals import PROPOSAL_COLUMNS
from qcsa.admission.qcsa import SegmentSettings, suppressed_insertion, triggered_representatives
from qcsa.calibration import FoldCalibration
from qcsa.config import GateConfig
from qcsa.diagnostics.calibration_validity import QUERY_KINDS, candidate_path_classes, query_kinds
from qcsa.errors import QcsaError
from qcsa.gate.table import read_gate_table
from qcsa.io.sequence import read_keyframes
from qcsa.labels import ReferenceLabels, motion_clusters
from qcsa.metrics.counts import factor_is_true
from qcsa.metrics.factor_quality import FALSE_FACTOR_KINDS, false_factor_kinds
from qcsa.policies import MAP_CLOSURES_FAMILY
from qcsa.policies import policy as catalogue_entry

POOLED = "pooled"
#: The per-family policies :func:`descriptor_funnels` computes (MapClosures' rows: :func:`map_closures_funnel_rows`).
FUNNEL_POLICIES = ("qcsa", "top1", "seqslam")
FUNNEL_COLUMNS = (
    "policy", "descriptor", "queries", *(f"queries_{k}" for k in QUERY_KINDS),
    "triggered", *(f"triggered_{k}" for k in QUERY_KINDS), "representatives", "suppressed", "gate_evaluations",
    "passed", "factors", "tp", "fp", *(f"fp_{k}" for k in FALSE_FACTOR_KINDS),
)  # fmt: skip
#: The query-kind columns, missing in the rows of a policy without a descriptor (MapClosures).
KIND_COLUMNS = tuple(f"{stage}_{k}" for stage in ("queries", "triggered") for k in QUERY_KINDS)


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
    pairs = keyframe_pairs(triggered_reps)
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
    pairs = keyframe_pairs(gated)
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
    rows = factor_set.rows_of(funnel.seq)
    file_pairs = _sorted_pairs(keyframe_pairs(factor_set.factors)[rows])
    problems = []
    if int(funnel.has_candidate.sum()) != n_query_groups:
        problems.append(f"{int(funnel.has_candidate.sum())} query groups, the counters say {n_query_groups}")
    if (funnel.triggered & ~funnel.has_candidate).any():
        problems.append("a query without a candidate triggered")
    if len(funnel.evaluated) != n_gate_evaluations:
        problems.append(f"{len(funnel.evaluated)} gate evaluations, the counters say {n_gate_evaluations}")
    if budget_cut:
        if not pairs_among(file_pairs, funnel.evaluated[funnel.passed]).all():
            problems.append("a factor is not a passing gate evaluation")
    elif not np.array_equal(_sorted_pairs(funnel.inserted), file_pairs):
        problems.append(f"{len(funnel.inserted)} recomputed factors differ from the file's {len(file_pairs)}")
    n_true = int(factor_is_true(labels, file_pairs).sum()) if len(file_pairs) else 0
    n_true_file = int(factor_set.factors["reference_positive"].to_numpy()[rows].sum())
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
    """Rows per (policy, descriptor), each policy's block followed by its pooled row (counts summed; a count
    missing in every row of the block, pd.NA, stays missing). Counts are nullable integers (pandas Int64)."""
    counts = list(FUNNEL_COLUMNS[2:])
    table = pd.DataFrame(rows, columns=list(FUNNEL_COLUMNS)).astype(dict.fromkeys(counts, "Int64"))
    blocks = []
    for policy in dict.fromkeys(table["policy"]):
        block = table[table["policy"] == policy]
        pooled = {"policy": policy, "descriptor": POOLED, **block[counts].sum(min_count=1).to_dict()}
        blocks.append(pd.concat([block, pd.DataFrame([pooled])], ignore_index=True))
    return pd.concat(blocks, ignore_index=True)[list(FUNNEL_COLUMNS)].astype(dict.fromkeys(counts, "Int64"))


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


def _join_each(
    candidates: dict[str, pd.DataFrame], gate_table: pd.DataFrame, config: GateConfig
) -> dict[str, pd.DataFrame]:
    """:func:`join_gate_results` of each policy's proposals (policy -> rows) on one sequence, in one gate lookup."""
    joined = join_gate_results(pd.concat(list(candidates.values()), ignore_index=True), gate_table, config)
    ends = np.cumsum([len(rows) for rows in candidates.values()])
    return {policy: joined.iloc[end - len(rows) : end] for (policy, rows), end in zip(candidates.items(), ends)}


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
        candidates = {"qcsa": triggered[list(PROPOSAL_COLUMNS)]} | {
            policy: proposals[policy][proposals[policy]["seq"] == item.seq] for policy in ("top1", "seqslam")
        }
        gated = _join_each(candidates, item.gate_table, settings.gate)
        clusters = motion_clusters(item.odometry, cluster_size_m=settings.cluster_size_m)
        funnels["qcsa"].append(
            qcsa_sequence_funnel(item.seq, kinds, has_candidate, gated["qcsa"],
                                 clusters[keyframe_pairs(gated["qcsa"])], settings.suppression_frames)
        )  # fmt: skip
        for policy in ("top1", "seqslam"):
            funnels[policy].append(single_pair_sequence_funnel(item.seq, kinds, has_candidate, gated[policy]))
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


# --------------------------------------------------------------------------- MapClosures (no descriptor)


def map_closures_sequence_funnel(
    seq: str, n_keyframes: int, exclusion: int, proposals: pd.DataFrame, gated: pd.DataFrame | None = None
) -> SequenceFunnel:
    """MapClosures' stages on one sequence of ``n_keyframes`` from its proposals (``q``, ``t``: the closures above
    the inlier threshold) and, for ``map_closures_gicp``, the same rows joined to the gate (``passed``, in proposal
    order; None: no gate, every closure inserted). Query groups are the keyframes ``q >= exclusion``; no kinds."""
    pairs = keyframe_pairs(proposals)
    kinds = np.full(n_keyframes, "", dtype=object)
    has_candidate = np.arange(n_keyframes) >= exclusion
    triggered = np.zeros(n_keyframes, dtype=bool)
    triggered[pairs[:, 0]] = True
    if gated is None:
        no_pairs = np.zeros((0, 2), dtype=np.int64)
        return SequenceFunnel(seq, kinds, has_candidate, triggered, len(pairs), 0, no_pairs, np.zeros(0, bool), pairs)
    if not np.array_equal(keyframe_pairs(gated), pairs):
        raise ValueError(f"{seq}: the gated rows are not the proposals in their order")
    passed = gated["passed"].to_numpy(dtype=bool)
    return SequenceFunnel(seq, kinds, has_candidate, triggered, len(pairs), 0, pairs, passed, pairs[passed])


@dataclass(frozen=True, eq=False)
class MapClosuresSequence:
    """What the MapClosures funnel reads of one sequence: its closures, keyframe count, labels and the gate table of
    its closures (None when no policy of the funnel gates them)."""

    result: MapClosuresResult
    n_keyframes: int
    labels: ReferenceLabels
    gate_table: pd.DataFrame | None

    @classmethod
    def load_all(cls, sequences: list[str], *, closures: list, keyframes: list, labels: list, gate: list | None):
        """Read every sequence's files; each list is in ``sequences`` order (``gate`` may be None)."""
        gates = gate if gate else [None] * len(sequences)
        items = []
        for seq, path, kf, lab, gt in zip(sequences, closures, keyframes, labels, gates, strict=True):
            result = MapClosuresResult.load(path)
            if result.seq != seq:
                raise ValueError(f"{path}: closures of {result.seq}, expected {seq}")
            table = None if gt is None else read_gate_table(gt)
            items.append(cls(result, len(read_keyframes(kf)), ReferenceLabels.load(lab), table))
        return items


def map_closures_funnel_rows(
    policies: list[str],
    sequences: list[MapClosuresSequence],
    factor_sets: dict[str, FactorSet],
    settings: FunnelSettings,
    exclusion: int,
) -> list[dict]:
    """Funnel rows (FUNNEL_COLUMNS) of the MapClosures ``policies`` (catalogue names; the catalogue's ``gate_on``
    says which read the gate), one per policy with descriptor MAP_CLOSURES_FAMILY, each checked against its factor
    file (``factor_sets``); ``exclusion`` is retrieval.exclusion_frames (module docstring)."""
    rows = []
    for name in policies:
        gate_on, funnels = catalogue_entry(name).gate_on, []
        for item in sequences:
            seq, n_closure_keyframes = item.result.seq, item.result.n_keyframes
            if n_closure_keyframes != item.n_keyframes:
                raise ValueError(f"{seq}: closures of {n_closure_keyframes} keyframes, {item.n_keyframes} in the table")
            proposals = closure_proposals(item.result)
            if gate_on and item.gate_table is None:
                raise ValueError(f"{name} passes its closures through the gate: the gate table of {seq} is needed")
            gated = join_gate_results(proposals, item.gate_table, settings.gate) if gate_on else None
            funnel = map_closures_sequence_funnel(seq, item.n_keyframes, exclusion, proposals, gated)
            check_against_factors(funnel, factor_sets[name], item.labels, budget_cut=False,
                                  source=f"{MAP_CLOSURES_FAMILY} {name}")  # fmt: skip
            funnels.append(funnel)
        row = funnel_row(
            name, MAP_CLOSURES_FAMILY, funnels, factor_sets[name].factors,
            loop_max_distance_m=settings.loop_max_distance_m,
            loop_max_rotation_deg=settings.loop_max_rotation_deg, near_miss_m=settings.near_miss_m,
        )  # fmt: skip
        row |= dict.fromkeys(KIND_COLUMNS, pd.NA)
        if not gate_on:
            row["passed"] = pd.NA
        rows.append(row)
    return rows


def map_closures_funnel_files(
    policies: list[str],
    sequences: list[str],
    *,
    closures: list,
    keyframes: list,
    labels: list,
    gate: list,
    factors: list,
    settings: FunnelSettings,
    exclusion: int,
) -> list[dict]:
    """:func:`map_closures_funnel_rows` from the files: ``closures``, ``keyframes``, ``labels`` and ``gate`` (the
    gate tables of MapClosures' closures; empty when no policy gates them) in ``sequences`` order, ``factors`` one
    factor file per policy in ``policies`` order. No policies: no rows."""
    if not policies:
        return []
    items = MapClosuresSequence.load_all(sequences, closures=closures, keyframes=keyframes, labels=labels, gate=gate)
    factor_sets = {name: FactorSet.load(path) for name, path in zip(policies, factors, strict=True)}
    return map_closures_funnel_rows(policies, items, factor_sets, settings, exclusion)
