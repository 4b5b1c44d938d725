"""Wallclock cost of the online verifier stage (paper Sec. V-F) on one evaluation sequence, one thread.

Per descriptor family, on the timed sequence (by default the aliasing-heavy one: the highest wrong-far
top-1 rate of the dataset table, :func:`aliasing_heavy_sequence`):

* **QCSA's descriptor-stage overhead**, ms per query (:func:`time_qcsa_admission`): the per-query work
  of admission from the sequence's score file and its LOSO fold, repeated: candidate segment paths,
  LLR lookups, best segments, the boundary a_delta and the representatives
  (:func:`qcsa.admission.qcsa.triggered_representatives`), then motion clusters on the odometry and
  suppression (:func:`qcsa.admission.qcsa.suppressed_insertion`). Offline calibration, descriptor
  extraction and the score matrix are not timed, nor is reading the gate decisions suppression needs
  (the verifier's answers). Every query is processed in one batch; ms per query is the batch time over
  the sequence's query groups (:func:`qcsa.metrics.counts.query_groups`).
* **G-ICP/q** of QCSA and Top1+G-ICP: gate evaluations over query groups on that sequence, from the
  factor files' counters (the paper's definition); the timed admission must evaluate exactly QCSA's
  counted pairs.
* **Gate cost** (:func:`time_registrations`): the unique pairs either policy gated on the sequence
  (Top1's proposals and QCSA's evaluated representatives; all, or those of a uniform sample of the requested
  pairs, ``runtime.gate_sample_pairs`` per family) registered afresh in one thread, each from
  its two stored scans: both scans preprocessed as the gate does (voxel grid and covariances,
  :func:`qcsa.gate.registration.prepare_scan`) and registered (:func:`qcsa.gate.registration.register`);
  reading the scans is not timed. ``align_ms`` is the registration alone (the gate table's
  ``runtime_ms``). The pairs are timed once, in their own job (:func:`time_gate_requests`), over the
  proposal tables, which QCSA makes at the loosest configured delta: a superset of the pairs gated at
  any delta up to it, from which :func:`time_family` selects the gated ones. A delta override thus
  repeats the overhead timing, not the registrations.

The expected online verifier cost per query (:func:`expected_verifier_ms`) is the descriptor-stage
overhead plus G-ICP/q times the mean gate cost: Top1+G-ICP has no overhead beyond retrieval and gates
every query, so its cost is the gate mean.

**MapClosures** (:func:`map_closures_rows`, one row per MapClosures policy of the catalogue) is its own front end:
local maps along the odometry, then its voxel maps and closure search, with no descriptor. Its time is what its
closures job recorded on the timed sequence, one thread, wall clock, once (``integration_ms``: loading the maps'
scans, moving them into the anchor frame and thinning; ``closure_ms``: the worker's voxel map and closure search;
:mod:`qcsa.admission.map_closures`), in ms per keyframe of the sequence. ``map_closures_gicp`` also registers
every closure's anchor pair: those pairs are timed with the families' by :func:`time_gate_requests` (descriptor
:data:`qcsa.policies.MAP_CLOSURES_FAMILY` in the gate timing file), and its cost per keyframe adds its gate
evaluations (its factor file's counters) times their mean gate cost over the keyframes.
"""

from __future__ import annotations

import logging
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from qcsa.admission.factors import FactorSet, join_gate_results
from qcsa.admission.map_closures import MapClosuresResult
from qcsa.admission.map_closures_factors import closure_proposals
from qcsa.admission.proposals import PROPOSAL_COLUMNS, read_proposals
from qcsa.admission.qcsa import SegmentSettings, suppressed_insertion, triggered_representatives
from qcsa.calibration import FoldCalibration
from qcsa.config import GateConfig, LabelsConfig, QcsaConfig
from qcsa.gate.cache import gate_requests
from qcsa.gate.registration import prepare_scan, register
from qcsa.gate.table import lookup, read_gate_table, unique_requests
from qcsa.io.scans import ScanStore
from qcsa.labels import motion_clusters
from qcsa.metrics.counts import query_groups
from qcsa.policies import MAP_CLOSURES_FAMILY
from qcsa.policies import policy as catalogue_entry
from qcsa.scores.storage import ScoreFile

log = logging.getLogger(__name__)

#: The two policies of the runtime comparison (their factor files' names).
TOP1, QCSA = "top1", "qcsa"
AGGREGATE = "Aggregate"
RUNTIME_CSV_COLUMNS = (
    "seq", "descriptor", "policy", "queries", "gicp_evaluations", "gicp_q", "overhead_ms_q", "overhead_min_ms_q",
    "overhead_max_ms_q", "gate_pairs", "gate_mean_ms", "gate_median_ms", "gate_p95_ms", "align_mean_ms",
    "verifier_ms_q",
)  # fmt: skip
#: The columns MapClosures' rows add (empty in the families' rows): keyframes and local maps of the timed sequence,
#: ms per keyframe of building its local maps, of its voxel maps and closure search, of its G-ICP registrations, and
#: their sum.
MAP_CLOSURES_RUNTIME_COLUMNS = ("keyframes", "local_maps", "maps_ms_kf", "closures_ms_kf", "gate_ms_kf", "cost_ms_kf")


@dataclass(frozen=True)
class TimedSequence:
    """The sequence the runtime table times, its wrong-far top-1 rate and whether the config named it."""

    name: str
    alias_rate: float
    configured: bool


def aliasing_heavy_sequence(dataset_rows: pd.DataFrame, sequences: list[str], requested: str | None = None
                            ) -> TimedSequence:  # fmt: skip
    """The timed sequence: ``requested`` when given, else the one of ``sequences`` with the highest
    wrong-far top-1 rate (``alias_rate`` of the dataset table's rows, ``seq`` naming each; the first in
    ``sequences`` order on ties; a NaN rate, no revisit query, is never chosen)."""
    rates = dataset_rows.astype({"seq": str}).set_index("seq")["alias_rate"]
    missing = [seq for seq in sequences if seq not in rates.index]
    if missing:
        raise ValueError(f"the dataset table has no rows for sequences {missing}")
    rates = rates.loc[sequences]
    if requested is not None:
        if requested not in sequences:
            raise ValueError(f"runtime.sequence {requested!r} is not an evaluation sequence {sequences}")
        return TimedSequence(requested, float(rates[requested]), True)
    if rates.isna().all():
        raise ValueError("no evaluation sequence has a wrong-far top-1 rate (no revisit queries)")
    name = str(rates.idxmax())
    return TimedSequence(name, float(rates[name]), False)


@dataclass(frozen=True)
class AdmissionSettings:
    """QCSA's operating point as the factor job runs it: delta, segment keys, suppression window (keyframes),
    motion-cluster size (m) and the gate's thresholds."""

    delta: float
    segments: SegmentSettings
    suppression_frames: int
    cluster_size_m: float
    gate: GateConfig

    @classmethod
    def from_config(cls, qcsa: QcsaConfig, labels: LabelsConfig, gate: GateConfig) -> "AdmissionSettings":
        """The main operating point of the ``qcsa:``, ``labels:`` and ``gate:`` config sections."""
        segments = SegmentSettings(qcsa.directions, tuple(qcsa.horizon), qcsa.representatives)
        return cls(qcsa.delta, segments, qcsa.suppression_frames, labels.cluster_size_m, gate)


@dataclass(frozen=True, eq=False)
class TimedAdmission:
    """QCSA's admission of one sequence and its wall time per query in each repeat."""

    triggered: pd.DataFrame  # the triggered representatives (proposal columns and z), in anchor order
    evaluated: np.ndarray  # (R,) bool: gated (triggered, not suppressed)
    inserted: np.ndarray  # (R,) bool: became a loop factor
    n_queries: int  # query groups of the sequence
    ms_per_query: np.ndarray  # (repeats,) admission wall time over query groups, ms

    @property
    def evaluated_pairs(self) -> pd.DataFrame:
        """The representatives QCSA asks the gate about, in proposal columns."""
        return self.triggered.loc[self.evaluated, list(PROPOSAL_COLUMNS)].reset_index(drop=True)


def time_qcsa_admission(
    score_file: ScoreFile,
    fold: FoldCalibration,
    gate_table: pd.DataFrame,
    odometry_xyz: np.ndarray,
    settings: AdmissionSettings,
    repeats: int,
) -> TimedAdmission:
    """QCSA's admission of one sequence timed ``repeats`` times (module docstring: what is timed).

    ``gate_table`` holds the registrations of the triggered pairs (their pass/fail decides suppression,
    read untimed); ``odometry_xyz`` (N, 3) are the odometry positions (m) the motion clusters follow.
    """
    if repeats < 1:
        raise ValueError(f"repeats must be at least 1, got {repeats}")
    n_queries = query_groups(score_file)
    elapsed_s = []
    for _ in range(repeats):
        start = time.perf_counter()
        triggered = triggered_representatives(score_file, fold, settings.delta, settings.segments).triggered
        scored = time.perf_counter()
        accepts = join_gate_results(triggered[list(PROPOSAL_COLUMNS)], gate_table, settings.gate)["passed"]
        resumed = time.perf_counter()
        clusters = motion_clusters(odometry_xyz, cluster_size_m=settings.cluster_size_m)
        evaluated, inserted = suppressed_insertion(
            triggered["segment_id"].to_numpy(),
            clusters[triggered[["q", "t"]].to_numpy(dtype=np.int64)],
            accepts.to_numpy(),
            settings.suppression_frames,
        )
        elapsed_s.append((scored - start) + (time.perf_counter() - resumed))
    ms_per_query = 1e3 * np.asarray(elapsed_s) / n_queries if n_queries else np.full(repeats, np.nan)
    return TimedAdmission(triggered, evaluated, inserted, n_queries, ms_per_query)


def time_registrations(scans: ScanStore, pairs: np.ndarray, init_yaw: np.ndarray, config: GateConfig) -> pd.DataFrame:
    """Each unique pair of ``pairs`` (M, 2) (q, t) with its initial yaw (M,) registered afresh, one thread.

    Columns ``q, t, init_yaw``, ``gate_ms`` (both scans preprocessed, then registered, ms) and ``align_ms``
    (the registration alone, ms); rows sorted by (q, t).
    """
    pairs, init_yaw = unique_requests(pairs, init_yaw, len(scans))
    gate_ms, align_ms = np.zeros(len(pairs)), np.zeros(len(pairs))
    for i, ((q, t), yaw) in enumerate(zip(pairs.tolist(), init_yaw.tolist())):
        query_points, database_points = scans.load(q), scans.load(t)
        start = time.perf_counter()
        query, database = prepare_scan(query_points, config), prepare_scan(database_points, config)
        registration = register(query, database, yaw, config)
        gate_ms[i], align_ms[i] = 1e3 * (time.perf_counter() - start), registration.runtime_ms
    return pd.DataFrame({"q": pairs[:, 0], "t": pairs[:, 1], "init_yaw": init_yaw, "gate_ms": gate_ms,
                         "align_ms": align_ms})  # fmt: skip


def time_gate_requests(
    scans: ScanStore, proposals: list[pd.DataFrame], seq: str, config: GateConfig, sample_pairs: int | None = None
) -> pd.DataFrame:
    """The unique pairs the proposal tables request on ``seq`` registered afresh in one thread
    (:func:`time_registrations` columns): all of them, or a uniform sample of ``sample_pairs`` (NumPy's
    default_rng(0), in the pairs' (q, t) order). :func:`time_family` selects the gated pairs from it: a uniform
    sample of the requested pairs holds a uniform sample of the gated ones, so their mean cost is unbiased."""
    pairs, init_yaw = gate_requests(proposals, seq)
    if sample_pairs is not None and len(pairs) > sample_pairs:
        keep = np.sort(np.random.default_rng(0).choice(len(pairs), sample_pairs, replace=False))
        pairs, init_yaw = pairs[keep], init_yaw[keep]
    return time_registrations(scans, pairs, init_yaw, config)


#: Columns of the gate timing file (``diagnostics/runtime/gate_timing.parquet``): one row per timed pair.
GATE_TIMING_COLUMNS = ("descriptor", "seq", "q", "t", "init_yaw", "gate_ms", "align_ms")


def write_gate_timing(tables: dict[str, pd.DataFrame], seq: str, path: str | Path) -> None:
    """Write the :func:`time_gate_requests` table of each descriptor on ``seq`` as one gate timing file."""
    rows = [table.assign(descriptor=descriptor, seq=seq) for descriptor, table in tables.items()]
    frame = pd.concat(rows, ignore_index=True) if rows else pd.DataFrame(columns=list(GATE_TIMING_COLUMNS))
    frame[list(GATE_TIMING_COLUMNS)].to_parquet(path, index=False)


def read_gate_timing(
    path: str | Path, seq: str, descriptors: list[str], optional: tuple[str, ...] | list[str] = ()
) -> dict[str, pd.DataFrame]:
    """A gate timing file as descriptor -> its rows (:func:`time_registrations` columns), read once; ValueError
    when the file timed another sequence, lacks a column or has no rows of one of ``descriptors``. The ``optional``
    ones (MapClosures', which may propose nothing on the sequence) are given too, with no rows when the file has
    none."""
    frame = pd.read_parquet(path)
    missing = sorted(set(GATE_TIMING_COLUMNS) - set(frame.columns))
    if missing:
        raise ValueError(f"{path}: not a gate timing file (missing columns {missing})")
    if len(frame) and set(frame["seq"]) != {seq}:
        raise ValueError(f"{path}: timed on {sorted(set(frame['seq']))}, the runtime table times {seq}")
    groups = dict(tuple(frame.drop(columns="seq").groupby("descriptor", sort=False)))
    absent = [d for d in descriptors if d not in groups]
    if absent:
        raise ValueError(f"{path}: no timed pairs of {', '.join(absent)}")
    groups |= {d: frame.iloc[:0].drop(columns="seq") for d in optional if d not in groups}
    return {d: groups[d].drop(columns="descriptor").reset_index(drop=True) for d in [*descriptors, *optional]}


def gated_registrations(
    timed: pd.DataFrame, pairs: np.ndarray, source: str, sample_pairs: int | None = None
) -> pd.DataFrame:
    """The rows of ``timed`` (a :func:`time_gate_requests` table) of the (M, 2) gated ``pairs``, in their order.
    A complete timing must hold every gated pair; a sampled one (``sample_pairs`` set and reached by ``timed``)
    at least one: ValueError naming ``source`` otherwise (a table timed from other proposals)."""
    if sample_pairs is not None and len(timed) >= sample_pairs:
        wanted = pd.MultiIndex.from_arrays([pairs[:, 0], pairs[:, 1]])
        pairs = pairs[wanted.isin(pd.MultiIndex.from_frame(timed[["q", "t"]]))]
        if not len(pairs):
            raise ValueError(f"{source}: no gated pair in the timed sample: it was timed from other proposals")
    try:
        return lookup(timed, pairs)
    except KeyError as exc:
        raise ValueError(f"{source}: {exc.args[0]}: it was timed from other proposals than the factors'") from None


def expected_verifier_ms(gicp_q: float, gate_mean_ms: float, overhead_ms_q: float = 0.0) -> float:
    """Expected online verifier cost per query, ms: ``overhead_ms_q + gicp_q * gate_mean_ms``."""
    return overhead_ms_q + gicp_q * gate_mean_ms


@dataclass(frozen=True, eq=False)
class FamilyTiming:
    """The runtime measurements of one descriptor family on the timed sequence."""

    descriptor: str
    seq: str
    n_queries: int  # query groups
    overhead_ms_q: np.ndarray  # (repeats,) QCSA's descriptor-stage overhead, ms per query
    gate_evaluations: dict[str, int]  # policy (TOP1, QCSA) -> gate evaluations on the sequence
    registrations: pd.DataFrame  # time_registrations of the unique pairs both policies gated


def time_family(
    score_file: ScoreFile,
    fold: FoldCalibration,
    gate_table: pd.DataFrame,
    timed_pairs: pd.DataFrame,
    odometry_xyz: np.ndarray,
    top1_proposals: pd.DataFrame,
    factor_sets: dict[str, FactorSet],
    settings: AdmissionSettings,
    repeats: int,
    sample_pairs: int | None = None,
) -> FamilyTiming:
    """Overhead, G-ICP/q counters and gate cost of one family on the score file's sequence.

    ``timed_pairs`` is the family's :func:`time_gate_requests` table of the sequence (every requested pair, a
    superset of the gated ones, or, when it has ``sample_pairs`` rows, a uniform sample); ``factor_sets`` are the
    TOP1 and QCSA factor files of the family (their counters give G-ICP/q); ``top1_proposals`` Top1's proposals
    (every one is gated).
    """
    seq = score_file.query_seq
    admission = time_qcsa_admission(score_file, fold, gate_table, odometry_xyz, settings, repeats)
    evaluations = {}
    for policy in (TOP1, QCSA):
        groups, evaluations[policy] = factor_sets[policy].counter(seq)
        if groups != admission.n_queries:
            raise ValueError(f"factors/{policy} counts {groups} query groups on {seq}, the score file "
                             f"{admission.n_queries}")  # fmt: skip
    if evaluations[QCSA] != int(admission.evaluated.sum()):
        raise ValueError(
            f"the timed QCSA admission evaluates {int(admission.evaluated.sum())} pairs on {seq}, its factor "
            f"file counts {evaluations[QCSA]}: the factors were made with other settings"
        )
    pairs, _ = gate_requests([top1_proposals, admission.evaluated_pairs], seq)
    source = f"the gate timing of {score_file.descriptor} on {seq}"
    registrations = gated_registrations(timed_pairs, pairs, source, sample_pairs)
    log.info(
        "%s/%s: %d queries, overhead %s ms/q, G-ICP evaluations %s, %d unique gated pairs: mean %.1f ms",
        score_file.descriptor, seq, admission.n_queries, np.round(admission.ms_per_query, 3), evaluations,
        len(registrations), registrations["gate_ms"].mean(),
    )  # fmt: skip
    return FamilyTiming(score_file.descriptor, seq, admission.n_queries, admission.ms_per_query, evaluations,
                        registrations)  # fmt: skip


def time_family_files(
    files: dict[str, str | Path],
    timed_pairs: pd.DataFrame,
    odometry_xyz: np.ndarray,
    settings: AdmissionSettings,
    repeats: int,
    sample_pairs: int | None = None,
) -> FamilyTiming:
    """:func:`time_family` from one family's files on the timed sequence: ``files`` maps ``scores``, ``folds``,
    ``gate``, ``top1_proposals``, ``top1_factors`` and ``qcsa_factors`` to their paths."""
    return time_family(
        ScoreFile.load(files["scores"]),
        FoldCalibration.load(files["folds"]),
        read_gate_table(files["gate"]),
        timed_pairs,
        odometry_xyz,
        read_proposals(files["top1_proposals"]),
        {TOP1: FactorSet.load(files["top1_factors"]), QCSA: FactorSet.load(files["qcsa_factors"])},
        settings,
        repeats,
        sample_pairs,
    )


def _stat(values: np.ndarray, statistic) -> float:
    return float(statistic(values)) if len(values) else np.nan


def _policy_rows(descriptor: str, seq: str, n_queries: int, overhead_ms_q: np.ndarray, evaluations: dict[str, int],
                 gate_ms: np.ndarray, align_ms: np.ndarray) -> list[dict]:  # fmt: skip
    """The TOP1 and QCSA rows (RUNTIME_CSV_COLUMNS) of one family or of the pooled families; Top1 has no
    overhead column (NaN) and no overhead in its verifier cost."""
    shared = {
        "seq": seq,
        "descriptor": descriptor,
        "queries": n_queries,
        "gate_pairs": len(gate_ms),
        "gate_mean_ms": _stat(gate_ms, np.mean),
        "gate_median_ms": _stat(gate_ms, np.median),
        "gate_p95_ms": _stat(gate_ms, lambda v: np.percentile(v, 95)),
        "align_mean_ms": _stat(align_ms, np.mean),
    }
    overhead = {
        TOP1: {"overhead_ms_q": np.nan, "overhead_min_ms_q": np.nan, "overhead_max_ms_q": np.nan},
        QCSA: {
            "overhead_ms_q": _stat(overhead_ms_q, np.mean),
            "overhead_min_ms_q": _stat(overhead_ms_q, np.min),
            "overhead_max_ms_q": _stat(overhead_ms_q, np.max),
        },
    }
    rows = []
    for policy in (TOP1, QCSA):
        gicp_q = evaluations[policy] / n_queries if n_queries else np.nan
        policy_overhead = 0.0 if policy == TOP1 else overhead[QCSA]["overhead_ms_q"]
        rows.append(
            shared
            | overhead[policy]
            | {
                "policy": policy,
                "gicp_evaluations": evaluations[policy],
                "gicp_q": gicp_q,
                "verifier_ms_q": expected_verifier_ms(gicp_q, shared["gate_mean_ms"], policy_overhead),
            }
        )
    return rows


def runtime_rows(timings: list[FamilyTiming]) -> pd.DataFrame:
    """The runtime table's tidy rows: TOP1 and QCSA per family, then per policy the Aggregate over families
    (queries and evaluations summed, G-ICP/q their ratio, overhead mean and min-max over every repeat of
    every family, gate cost over every family's registrations)."""
    rows = []
    for timing in timings:
        rows += _policy_rows(timing.descriptor, timing.seq, timing.n_queries, timing.overhead_ms_q,
                             timing.gate_evaluations, timing.registrations["gate_ms"].to_numpy(),
                             timing.registrations["align_ms"].to_numpy())  # fmt: skip
    if timings:
        rows += _policy_rows(
            AGGREGATE,
            timings[0].seq,
            sum(t.n_queries for t in timings),
            np.concatenate([t.overhead_ms_q for t in timings]),
            {policy: sum(t.gate_evaluations[policy] for t in timings) for policy in (TOP1, QCSA)},
            np.concatenate([t.registrations["gate_ms"].to_numpy() for t in timings]),
            np.concatenate([t.registrations["align_ms"].to_numpy() for t in timings]),
        )
    return pd.DataFrame(rows, columns=list(RUNTIME_CSV_COLUMNS))


def map_closures_rows(
    closures: MapClosuresResult,
    factor_sets: dict[str, FactorSet],
    timed_pairs: pd.DataFrame,
    sample_pairs: int | None = None,
) -> pd.DataFrame:
    """One runtime row per MapClosures policy (``factor_sets``: policy -> its factor file, in table order) on the
    timed sequence of ``closures`` (module docstring): RUNTIME_CSV_COLUMNS (descriptor MAP_CLOSURES_FAMILY; queries
    and G-ICP evaluations from the factor file's counters; the gate statistics of its gated pairs among
    ``timed_pairs``, the gate timing's MAP_CLOSURES_FAMILY rows, all or a uniform sample of ``sample_pairs``; no
    overhead or verifier cost, NaN) then MAP_CLOSURES_RUNTIME_COLUMNS (ms per keyframe). ValueError when a factor
    file counts other gate evaluations than the closures above the threshold (gate on) or none (gate off)."""
    seq, n_keyframes = closures.seq, closures.n_keyframes
    maps_ms_kf, closures_ms_kf = closures.ms_per_keyframe()
    pairs = closure_proposals(closures)[["q", "t"]].to_numpy(dtype=np.int64).reshape(-1, 2)
    rows = []
    for name, factor_set in factor_sets.items():
        n_queries, evaluations = factor_set.counter(seq)
        gate_on = catalogue_entry(name).gate_on
        if evaluations != (len(pairs) if gate_on else 0):
            gate = "on" if gate_on else "off"
            raise ValueError(f"factors/{name} counts {evaluations} gate evaluations on {seq}; its closures file has "
                             f"{len(pairs)} closures above the threshold, gate {gate}")  # fmt: skip
        registrations = timed_pairs.iloc[:0]
        if gate_on and len(pairs):
            source = f"the gate timing of {MAP_CLOSURES_FAMILY} on {seq}"
            registrations = gated_registrations(timed_pairs, pairs, source, sample_pairs)
        gate_ms, align_ms = registrations["gate_ms"].to_numpy(), registrations["align_ms"].to_numpy()
        gate_mean_ms = _stat(gate_ms, np.mean)
        gate_ms_kf = evaluations * gate_mean_ms / n_keyframes if evaluations else 0.0
        rows.append({
            "seq": seq, "descriptor": MAP_CLOSURES_FAMILY, "policy": name, "queries": n_queries,
            "gicp_evaluations": evaluations, "gicp_q": evaluations / n_queries if n_queries else np.nan,
            "overhead_ms_q": np.nan, "overhead_min_ms_q": np.nan, "overhead_max_ms_q": np.nan,
            "gate_pairs": len(gate_ms), "gate_mean_ms": gate_mean_ms, "gate_median_ms": _stat(gate_ms, np.median),
            "gate_p95_ms": _stat(gate_ms, lambda v: np.percentile(v, 95)), "align_mean_ms": _stat(align_ms, np.mean),
            "verifier_ms_q": np.nan, "keyframes": n_keyframes, "local_maps": len(closures.map_start),
            "maps_ms_kf": maps_ms_kf, "closures_ms_kf": closures_ms_kf, "gate_ms_kf": gate_ms_kf,
            "cost_ms_kf": maps_ms_kf + closures_ms_kf + gate_ms_kf,
        })  # fmt: skip
    log.info("MapClosures on %s: %.2f + %.2f ms per keyframe, %d closures", seq, maps_ms_kf, closures_ms_kf, len(pairs))
    return pd.DataFrame(rows, columns=[*RUNTIME_CSV_COLUMNS, *MAP_CLOSURES_RUNTIME_COLUMNS])


def map_closures_files(
    closures: str | Path, factors: dict[str, str | Path], timed_pairs: pd.DataFrame, sample_pairs: int | None = None
) -> pd.DataFrame:
    """:func:`map_closures_rows` from the timed sequence's closures file and each MapClosures policy's factor file
    (``factors``: policy -> path)."""
    factor_sets = {name: FactorSet.load(path) for name, path in factors.items()}
    return map_closures_rows(MapClosuresResult.load(closures), factor_sets, timed_pairs, sample_pairs)


def machine_description(cpuinfo: str | Path = "/proc/cpuinfo") -> str:
    """The CPU model (the first ``model name`` of ``cpuinfo``, else "unknown CPU") and the logical core count."""
    path = Path(cpuinfo)
    lines = path.read_text().splitlines() if path.is_file() else []
    model = next((line.split(":", 1)[1].strip() for line in lines if line.startswith("model name")), "unknown CPU")
    return f"{model}, {os.cpu_count()} cores"
