"""Fixed-transfer overlap admission on anchors (paper Sec. IV-B, HeLiPR paragraph; Table VI ``helipr_fixed``).

An evaluation pairs a query sequence with a database sequence of the transfer route family
(``transfer.pairs``). Its anchors (``transfer/anchors/<query>__<database>.npz``, :mod:`qcsa.transfer.anchors`)
are query keyframes every 10 m and database keyframes every 5 m of the dense 1.0 m keyframes; an anchor
pair is reference-positive when closer than 7.5 m and a hard negative when farther than 20 m. A query
group is one query anchor evaluated on one pair with one descriptor family.

**Retrieval.** Per query anchor, the top-M database anchors (``retrieval.top_m``; lower score first, ties
to the lower index, :func:`qcsa.scores.retrieval.top_m`) of the dense cross-sequence score matrix
(``transfer/scores/<descriptor>/<query>__<database>.npz``, every query keyframe against every database
keyframe) restricted to the anchors.

**Nothing is fitted here.** The LLR maps and a_delta are the library's all-sequences calibration
(:func:`qcsa.calibration.calibrate_all`, ``calibration/<descriptor>/h<a>-<b>/all.npz``); delta, the
horizon, the directions and the representative roles are ``qcsa``'s, the SPRT boundaries
``llr_tests``', the gate thresholds ``gate``'s. The transfer block only chooses the segment steps.

**Segments** (``transfer.evaluation.segment_steps``; the paper leaves this open). The path of query
anchor q and retrieved database anchor t_m is {(q + k i, t_m + s k i)}, i = 0 .. h-1, in dense keyframe
indices of the two sequences (:func:`qcsa.segments.anchored_paths`; no exclusion, the database is another
sequence, so a path only has to stay inside both sequences):

* ``keyframes`` (the default), k = 1: both sides step one dense 1.0 m keyframe, as the library's
  segments step keyframes; a segment spans h - 1 m (4 to 10 m at the main horizon, the scale of the
  7.5 m positive radius) and the decision waits for at most n_max - 1 m of query travel.
* ``anchors``, k = the query anchor spacing in keyframes (10): the query side steps along its anchors and
  the database side the same distance (every second database anchor), so both sides progress alike;
  a segment spans 10 (h - 1) m, and needs the query anchors evenly spaced in keyframes.

**Policies.** Each accepts a subset of the retrieved (query anchor, top-M candidate) pairs, a (Qa, M) mask:

* ``top1``: the rank-1 candidate of every query anchor (Acc. = query groups). No gate.
* ``top1_same_acc``: of the Top1 pairs, the K of lowest descriptor score (ties to the earlier query
  anchor), K = QCSA's accepted count on the same (family, evaluation). No gate.
* ``llr_vanilla`` / ``llr_hardneg``: the truncated SPRT of :func:`qcsa.admission.llr_tests.sprt_admissions`
  with the fixed accept/reject boundaries along each candidate's paths, under the generic / hard-negative
  null map; pair-level (several candidates of one query may pass). No gate (Table V's Stages 1-2).
* ``qcsa``: the best segment of each query anchor under the hard-negative map triggers at Z_q >= a_delta;
  its representative pairs go to the G-ICP gate (:mod:`qcsa.transfer.gate`), and the query accepts its
  segment's anchor pair (q, t_m*) when at least one representative passes. Every query group counts on its
  own: no pose graph is built, so the library's same-cluster suppression does not apply.

**Metrics** (:class:`PolicyOutcome`, :class:`qcsa.metrics.counts.FactorCounts` on anchor pairs): TP / FP are the
accepted reference-positive / other anchor pairs, Acc. = TP + FP, P = TP / Acc., R = TP / the
reference-positive anchor pairs of the evaluation (every (query anchor, database anchor) pair closer than
7.5 m, retrieved or not), FA/1k = 1000 FP / query groups, HN-acc = accepted / retrieved (top-M) hard
negatives, G-ICP/q = gate evaluations / query groups. One (family, evaluation) is written to
``transfer/outcomes/<descriptor>/<query>__<database>.json`` (:func:`write_outcome`).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from qcsa.admission.llr_tests import sprt_admissions
from qcsa.admission.proposals import PROPOSAL_COLUMNS
from qcsa.admission.qcsa import Trigger, segment_representatives
from qcsa.calibration import ALL_SEQUENCES, FoldCalibration, LlrMap
from qcsa.config import GateConfig, LlrTestConfig
from qcsa.gate.table import lookup, passes_gate
from qcsa.io.atomic import atomic_write
from qcsa.io.errors import QcsaFormatError
from qcsa.metrics.counts import FactorCounts, HardNegativeCounts, hard_negative_counts
from qcsa.scores.retrieval import top_m
from qcsa.scores.storage import ScoreFile
from qcsa.segments import BestSegments, SegmentPaths, anchored_paths, best_segments, pair_values, path_scores
from qcsa.transfer.anchors import TransferAnchors

#: The policies of Table VI in row order.
TRANSFER_POLICIES = ("top1", "top1_same_acc", "llr_vanilla", "llr_hardneg", "qcsa")
#: ``transfer.evaluation.segment_steps`` values.
SEGMENT_STEPS = ("keyframes", "anchors")


class TransferFormatError(QcsaFormatError):
    """An outcome file does not follow its format; the message names the file."""


@dataclass(frozen=True)
class TransferSettings:
    """The library's segment and retrieval settings the evaluation uses, and the segment steps."""

    directions: list[int]
    horizon: tuple[int, int]
    representatives: list[str]
    top_m: int
    segment_steps: str

    @classmethod
    def from_config(cls, qcsa, retrieval, evaluation) -> "TransferSettings":
        """From validated ``qcsa`` (directions, horizon, representatives), ``retrieval`` (top_m) and
        ``transfer.evaluation`` (segment_steps) sections."""
        return cls(list(qcsa.directions), (int(qcsa.horizon[0]), int(qcsa.horizon[1])), list(qcsa.representatives),
                   int(retrieval.top_m), evaluation.segment_steps)  # fmt: skip


@dataclass(frozen=True, eq=False)
class AnchorEvaluation:
    """One (family, evaluation pair): the top-M retrieval on anchors and the candidates' segment paths.

    ``candidate`` (Qa, M) database keyframe of each retrieved database anchor (-1 = none), ``score`` its
    descriptor score, ``positive`` / ``hard_negative`` its labels; ``paths`` the (Qa, M, S, n_max) segment
    paths in keyframe indices and ``pair_scores`` the descriptor scores along them (NaN where absent).
    """

    score_file: ScoreFile
    anchors: TransferAnchors
    candidate: np.ndarray
    score: np.ndarray
    positive: np.ndarray
    hard_negative: np.ndarray
    paths: SegmentPaths
    pair_scores: np.ndarray

    @property
    def retrieved(self) -> np.ndarray:
        """(Qa, M) bool: the candidate exists."""
        return self.candidate >= 0

    @property
    def n_query_keyframes(self) -> int:
        return self.score_file.scores.shape[0]


def segment_stride(anchors: TransferAnchors, segment_steps: str) -> int:
    """Keyframes per segment step: 1 (``keyframes``), or the query anchor spacing (``anchors``), which must be
    constant and a multiple of the database anchor spacing."""
    if segment_steps == "keyframes":
        return 1
    if segment_steps != "anchors":
        raise ValueError(f"segment_steps must be one of {list(SEGMENT_STEPS)}, got {segment_steps!r}")
    query_spacing, database_spacing = (np.unique(np.diff(a)) for a in (anchors.query_anchors, anchors.database_anchors))
    if len(query_spacing) != 1 or len(database_spacing) != 1 or query_spacing[0] % database_spacing[0]:
        raise ValueError(
            "segment_steps 'anchors' needs evenly spaced anchors, the query spacing a multiple of the database "
            f"spacing; got keyframe spacings {query_spacing.tolist()} and {database_spacing.tolist()}"
        )
    return int(query_spacing[0])


def anchor_evaluation(score_file: ScoreFile, anchors: TransferAnchors, settings: TransferSettings) -> AnchorEvaluation:
    """Retrieval of database anchors for every query anchor and the candidates' segment paths."""
    if not score_file.is_cross_sequence:
        raise ValueError(f"{score_file.descriptor}/{score_file.query_seq}: the transfer needs cross-sequence scores")
    n_query, n_database = score_file.scores.shape
    if anchors.query_anchors.max(initial=-1) >= n_query or anchors.database_anchors.max(initial=-1) >= n_database:
        raise ValueError(f"anchors outside the {n_query} x {n_database} score matrix of {score_file.query_seq}")
    grid = np.ix_(anchors.query_anchors, anchors.database_anchors)
    column, score = top_m(score_file.scores[grid], settings.top_m)
    retrieved = column >= 0
    safe = np.maximum(column, 0)
    candidate = np.where(retrieved, anchors.database_anchors[safe], -1)
    paths = anchored_paths(
        anchors.query_anchors, candidate, settings.directions, settings.horizon, n_query=n_query,
        n_database=n_database, stride=segment_stride(anchors, settings.segment_steps),
    )  # fmt: skip
    return AnchorEvaluation(
        score_file=score_file,
        anchors=anchors,
        candidate=candidate,
        score=score.astype(np.float64),
        positive=retrieved & np.take_along_axis(anchors.positive, safe, axis=1),
        hard_negative=retrieved & np.take_along_axis(anchors.hard_negative, safe, axis=1),
        paths=paths,
        pair_scores=pair_values(paths, score_file.scores),
    )


# --------------------------------------------------------------------------- policies


def top1_accepts(evaluation: AnchorEvaluation) -> np.ndarray:
    """(Qa, M) mask of Top1: the rank-1 candidate of every query anchor that has one."""
    accepted = np.zeros_like(evaluation.retrieved)
    accepted[:, 0] = evaluation.retrieved[:, 0]
    return accepted


def same_count_top1_accepts(evaluation: AnchorEvaluation, count: int) -> np.ndarray:
    """(Qa, M) mask of Top1@same-Acc: the ``count`` rank-1 pairs of lowest descriptor score (ties to the earlier
    query anchor)."""
    rank1 = np.flatnonzero(evaluation.retrieved[:, 0])
    if not 0 <= count <= len(rank1):
        raise ValueError(f"cannot match an accepted count of {count} with {len(rank1)} Top1 pairs")
    keep = rank1[np.argsort(evaluation.score[rank1, 0], kind="stable")[:count]]
    accepted = np.zeros_like(evaluation.retrieved)
    accepted[keep, 0] = True
    return accepted


def llr_test_accepts(evaluation: AnchorEvaluation, llr_map: LlrMap, tests: LlrTestConfig) -> np.ndarray:
    """(Qa, M) mask of the fixed-boundary LLR test under ``llr_map`` (an invalid map admits nothing)."""
    pair_llr = llr_map(evaluation.pair_scores)
    admitted = sprt_admissions(evaluation.paths, pair_llr, accept_llr=tests.accept_llr, reject_llr=tests.reject_llr)
    return admitted & llr_map.valid & evaluation.retrieved


def qcsa_segments(evaluation: AnchorEvaluation, calibration: FoldCalibration) -> BestSegments:
    """The best segment of every query anchor under the calibration's hard-negative map."""
    pair_llr = calibration.hard_negative_llr(evaluation.pair_scores)
    return best_segments(evaluation.paths, path_scores(evaluation.paths, pair_llr))


def library_calibration(calibration: FoldCalibration) -> FoldCalibration:
    """``calibration`` if it is the library's all-sequences fit; ValueError otherwise (a LOSO fold)."""
    if calibration.test_seq != ALL_SEQUENCES:
        raise ValueError(f"the transfer needs the all-sequences calibration, got the fold of {calibration.test_seq}")
    return calibration


def qcsa_trigger(
    evaluation: AnchorEvaluation, calibration: FoldCalibration, delta: float, settings: TransferSettings
) -> Trigger:
    """The representatives of every query anchor's best segment (proposal columns and ``z``; ``segment_id``
    the query anchor's row, ``t`` the database keyframe plus the query keyframe count, the gate's scan store
    index) and a_delta of the library calibration."""
    calibration = library_calibration(calibration)
    best = qcsa_segments(evaluation, calibration)
    table = segment_representatives(
        evaluation.score_file, evaluation.paths, best, settings.representatives,
        database_offset=evaluation.n_query_keyframes,
    )  # fmt: skip
    return Trigger(table, calibration.query_boundary(delta))


def qcsa_proposals(
    evaluation: AnchorEvaluation, calibration: FoldCalibration, delta: float, settings: TransferSettings
) -> pd.DataFrame:
    """The triggered representatives the gate registers, in proposal columns."""
    return qcsa_trigger(evaluation, calibration, delta, settings).triggered[list(PROPOSAL_COLUMNS)]


def qcsa_accepts(
    evaluation: AnchorEvaluation,
    calibration: FoldCalibration,
    delta: float,
    settings: TransferSettings,
    gate_table: pd.DataFrame,
    gate_config: GateConfig,
) -> tuple[np.ndarray, int]:
    """(Qa, M) mask of QCSA and its gate evaluations: a triggered query anchor accepts its segment's anchor
    pair when at least one representative passes the gate (``gate_table`` must hold every representative)."""
    triggered = qcsa_trigger(evaluation, calibration, delta, settings).triggered
    gated = lookup(gate_table, triggered[["q", "t"]].to_numpy(dtype=np.int64))
    passed = passes_gate(gated["fitness"].to_numpy(), gated["inlier_rmse"].to_numpy(), gate_config)
    rows = np.unique(triggered["segment_id"].to_numpy()[passed])
    accepted = np.zeros_like(evaluation.retrieved)
    accepted[rows, triggered.groupby("segment_id")["rank"].first().loc[rows].to_numpy() - 1] = True
    return accepted, len(triggered)


# --------------------------------------------------------------------------- outcomes


@dataclass(frozen=True)
class PolicyOutcome:
    """One policy's counts on one or more (family, evaluation): anchor-pair counts and hard negatives."""

    counts: FactorCounts
    hard_negatives: HardNegativeCounts

    def __add__(self, other: "PolicyOutcome") -> "PolicyOutcome":
        return PolicyOutcome(self.counts + other.counts, self.hard_negatives + other.hard_negatives)


def policy_outcome(evaluation: AnchorEvaluation, accepted: np.ndarray, n_gate_evaluations: int = 0) -> PolicyOutcome:
    """The counts of a (Qa, M) mask of accepted retrieved candidates (see the module docstring)."""
    accepted = np.asarray(accepted, dtype=bool) & evaluation.retrieved
    counts = FactorCounts(
        n_factors=int(accepted.sum()),
        tp=int((accepted & evaluation.positive).sum()),
        fp=int((accepted & ~evaluation.positive).sum()),
        n_positive=int(evaluation.anchors.positive.sum()),
        n_query_groups=int(evaluation.retrieved[:, 0].sum()),
        n_gate_evaluations=int(n_gate_evaluations),
    )
    hard = hard_negative_counts(evaluation.hard_negative[evaluation.retrieved], accepted[evaluation.retrieved])
    return PolicyOutcome(counts, hard)


def evaluate_policies(
    evaluation: AnchorEvaluation,
    calibration: FoldCalibration,
    *,
    delta: float,
    settings: TransferSettings,
    tests: LlrTestConfig,
    gate_table: pd.DataFrame,
    gate_config: GateConfig,
) -> dict[str, PolicyOutcome]:
    """Every policy's outcome on one (family, evaluation), in :data:`TRANSFER_POLICIES` order."""
    calibration = library_calibration(calibration)
    qcsa, n_gate = qcsa_accepts(evaluation, calibration, delta, settings, gate_table, gate_config)
    masks = {
        "top1": (top1_accepts(evaluation), 0),
        "top1_same_acc": (same_count_top1_accepts(evaluation, int(qcsa.sum())), 0),
        "llr_vanilla": (llr_test_accepts(evaluation, calibration.generic_llr, tests), 0),
        "llr_hardneg": (llr_test_accepts(evaluation, calibration.hard_negative_llr, tests), 0),
        "qcsa": (qcsa, n_gate),
    }
    return {policy: policy_outcome(evaluation, *masks[policy]) for policy in TRANSFER_POLICIES}


def write_outcome(
    outcomes: dict[str, PolicyOutcome], path: str | Path, *, descriptor: str, query_seq: str, database_seq: str
) -> None:
    """``transfer/outcomes/<descriptor>/<query>__<database>.json``: per policy the counts, atomically."""
    record = {
        "descriptor": descriptor,
        "query_seq": query_seq,
        "database_seq": database_seq,
        "policies": {
            policy: {"counts": asdict(o.counts), "hard_negatives": asdict(o.hard_negatives)}
            for policy, o in outcomes.items()
        },
    }
    with atomic_write(path) as handle:
        handle.write((json.dumps(record, indent=2) + "\n").encode())


@dataclass(frozen=True)
class TransferOutcome:
    """One outcome file: the family, the evaluation pair and every policy's counts."""

    descriptor: str
    query_seq: str
    database_seq: str
    policies: dict[str, PolicyOutcome]


def read_outcome(path: str | Path) -> TransferOutcome:
    """Read an outcome file; errors name the file."""
    try:
        record = json.loads(Path(path).read_text())
        policies = {
            policy: PolicyOutcome(FactorCounts(**entry["counts"]), HardNegativeCounts(**entry["hard_negatives"]))
            for policy, entry in record["policies"].items()
        }
        return TransferOutcome(record["descriptor"], record["query_seq"], record["database_seq"], policies)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise TransferFormatError(f"{path}: not a transfer outcome file ({exc})") from None
