"""QCSA inside a live SLAM system: a streaming admitter fed keyframe by keyframe (usage: docs/online.md).

:class:`Admitter` is built from a saved calibration (a fold file of :mod:`qcsa.calibration`: the LLR map
and the sorted hard-negative query maxima that give a_delta) and the settings of the batch pipeline. Each
:meth:`Admitter.add` takes one keyframe (its scan or its descriptor, and its odometry pose):

1. the keyframe's descriptor is scored against the database of keyframes at least ``exclusion`` older
   (``Descriptor.distances`` on one query row, no N x N matrix) and its top-M candidates are selected
   (:func:`qcsa.scores.retrieval.top_m` on its row, as the score files: lowest scores, ties to the lower index);
2. the score rows of the last n_max keyframes are kept (the look-ahead window), so query q's segment is
   decidable once keyframe q + n_max - 1 has arrived: its paths, LLR lookups, best segment and Z_q are
   those of the batch (:func:`qcsa.segments.anchored_paths`, :func:`qcsa.segments.pair_values` on the
   window, :func:`qcsa.segments.path_scores`, :func:`qcsa.segments.best_segments`);
3. a query with Z_q >= a_delta (:meth:`qcsa.calibration.FoldCalibration.query_boundary`) sends its
   representative pairs (:meth:`qcsa.segments.BestSegments.representatives`), unless suppressed
   (:class:`qcsa.admission.qcsa.Suppression` on odometry motion clusters), to the gate; the passing
   ones are returned as :class:`LoopFactor` (ids, G-ICP relative pose, fitness/RMSE, Z_q).

A factor of anchor query q is therefore emitted at most n_max - 1 keyframes after q; :meth:`Admitter.finish`
decides the last queries, whose paths end with the sequence. Memory grows linearly with the keyframes
(descriptors, motion clusters, kept scans, Z_q, registered pairs); the window holds n_max score rows.

Batch retrieval is causal (database t <= q - exclusion, :mod:`qcsa.scores.compute`), so the streaming decisions
are the batch ones on the same scores: same Z_q, same factors. The scores themselves are equal when the
family scores a pair independently of the other pairs in the call (numpy families); families computed with
block matrix products (FFT correlation in torch) may differ from the batch matrix in the last float32 bit.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from qcsa.admission.factors import GATE_RESULT_COLUMNS
from qcsa.admission.proposals import PROPOSAL_COLUMNS
from qcsa.admission.qcsa import Suppression
from qcsa.calibration import FoldCalibration
from qcsa.config import DescriptorEntry, GateConfig, LabelsConfig, QcsaConfig, RetrievalConfig
from qcsa.descriptors.base import Descriptor
from qcsa.descriptors.registry import build_descriptor
from qcsa.errors import QcsaError
from qcsa.gate.registration import PreparedScan, Registration, prepare_scan, register
from qcsa.gate.table import passes_gate
from qcsa.labels import MotionClusterTracker
from qcsa.poses import transform_to_se2
from qcsa.scores.compute import check_distances
from qcsa.scores.retrieval import top_m
from qcsa.segments import anchored_paths, best_segments, pair_values, path_scores


class KeyframeError(QcsaError, ValueError):
    """A keyframe given to :meth:`Admitter.add` is unusable (repeated id, non-finite pose, descriptor or scan,
    wrong shape); the message names its id. The admitter is left as it was before the call."""


class CalibrationMismatchError(QcsaError, ValueError):
    """The calibration was fitted for another family, horizon or retrieval setting; the message names the file."""


@dataclass(frozen=True, eq=False)
class PairRequest:
    """One pair for the gate: database keyframe ``database_id`` to register onto query keyframe ``query_id``,
    from a rotation of ``init_yaw`` rad about +z (NaN: identity); the scans given to :meth:`Admitter.add`
    (None when only a descriptor was given)."""

    query_id: Hashable
    database_id: Hashable
    init_yaw: float
    query_scan: np.ndarray | None
    database_scan: np.ndarray | None


#: A gate: registers a requested pair (``transform`` maps database points into the query frame, metres).
Gate = Callable[[PairRequest], Registration]


class GicpGate:
    """The project's G-ICP gate on two scans (:func:`qcsa.gate.registration.register`, ``config``'s backend),
    each scan voxelised once and kept (by keyframe id) for later pairs."""

    def __init__(self, config: GateConfig, num_threads: int = 1):
        self.config, self.num_threads = config, num_threads
        self._prepared: dict[Hashable, PreparedScan] = {}

    def _scan(self, keyframe_id: Hashable, points: np.ndarray | None) -> PreparedScan:
        if keyframe_id not in self._prepared:
            if points is None:
                raise ValueError(f"keyframe {keyframe_id!r}: the G-ICP gate needs its scan; add() got none")
            self._prepared[keyframe_id] = prepare_scan(np.asarray(points)[:, :3], self.config, self.num_threads)
        return self._prepared[keyframe_id]

    def __call__(self, request: PairRequest) -> Registration:
        query = self._scan(request.query_id, request.query_scan)
        database = self._scan(request.database_id, request.database_scan)
        return register(query, database, request.init_yaw, self.config, self.num_threads)


@dataclass(frozen=True, eq=False)
class LoopFactor:
    """An inserted loop factor: the pose of keyframe ``database_id`` in the frame of ``query_id``.

    ``q``, ``t`` are the keyframes' arrival indices (0, 1, ...), ``anchor`` the anchor query index of the
    segment it represents and ``role`` its position there, ``rank`` (1-based) the anchor's candidate the
    segment starts from; ``score`` and ``yaw`` (rad) the descriptor's score and yaw of the pair; ``z`` the
    anchor's Z_q. ``transform`` (4, 4) is the G-ICP result (metres), ``measurement`` its SE(2) projection
    (x, y in m, yaw in rad); ``fitness`` and ``inlier_rmse`` (m) passed the gate.
    """

    query_id: Hashable
    database_id: Hashable
    q: int
    t: int
    anchor: int
    role: str
    rank: int
    score: float
    yaw: float
    z: float
    transform: np.ndarray
    measurement: np.ndarray
    fitness: float
    inlier_rmse: float


def check_calibration(
    fold: FoldCalibration,
    source: str,
    *,
    descriptor: str | None,
    horizon: tuple[int, int],
    exclusion: int,
    top_m: int,
    directions: list[int],
) -> None:
    """CalibrationMismatchError naming ``source`` (the fold's file) when the fold was fitted for another family
    (``descriptor``, a key of ``descriptors:``; None: not checked), horizon, exclusion, top-M or directions.
    Settings a fold does not record (written before they were) are not checked, except the family of a pipeline
    file, ``calibration/<descriptor>/h<a>-<b>/<fold>.npz``, named by its folder."""
    parts = Path(source).parts
    folder = parts[-3] if len(parts) >= 4 and parts[-4] == "calibration" else ""
    fitted = {"horizon": fold.horizon, "exclusion": fold.exclusion, "top_m": fold.top_m, "directions": fold.directions,
              "descriptor": (fold.descriptor or folder) if descriptor is not None else None}  # fmt: skip
    expected = {"horizon": tuple(int(h) for h in horizon), "exclusion": int(exclusion), "top_m": int(top_m),
                "directions": tuple(int(d) for d in directions), "descriptor": descriptor}  # fmt: skip
    for key, value in expected.items():
        if fitted[key] not in (None, "") and tuple(np.atleast_1d(fitted[key])) != tuple(np.atleast_1d(value)):
            raise CalibrationMismatchError(f"{source}: the calibration was fitted with {key} {fitted[key]!r}, the "
                                           f"admitter is set to {value!r}")  # fmt: skip


class _GrowingArray:
    """Rows appended one at a time into a buffer whose capacity doubles (amortised O(1), linear memory)."""

    def __init__(self, row: np.ndarray):
        self._data = np.empty((16, *row.shape), dtype=row.dtype)
        self.size = 0

    def append(self, row: np.ndarray) -> None:
        if self.size == len(self._data):
            self._data = np.concatenate([self._data, np.empty_like(self._data)])
        self._data[self.size] = row
        self.size += 1

    def view(self, stop: int) -> np.ndarray:
        return self._data[:stop]


class Admitter:
    """Streaming QCSA admission of one sequence (see the module docstring).

    ``calibration`` is the fold (or a file of one) fitted at ``horizon``; ``delta`` picks its a_delta.
    ``top_m`` and ``exclusion`` (keyframes) are the retrieval settings, ``directions``, ``representatives``
    and ``suppression_frames`` the segment settings of ``qcsa:``, ``cluster_size_m`` (m) the motion-cluster
    size of suppression. ``gate`` registers the representative pairs (default :class:`GicpGate` of
    ``gate_config``), whose thresholds decide which pass; like the batch gate it registers a pair once,
    while ``n_gate_evaluations`` counts every evaluation the policy makes (G-ICP/q, as the batch counts).
    """

    def __init__(
        self,
        calibration: FoldCalibration | str | Path,
        descriptor: Descriptor,
        *,
        delta: float,
        top_m: int,
        exclusion: int,
        horizon: tuple[int, int],
        directions: list[int],
        representatives: list[str],
        suppression_frames: int,
        cluster_size_m: float,
        gate_config: GateConfig,
        gate: Gate | None = None,
        descriptor_name: str | None = None,
    ):
        source = "the calibration" if isinstance(calibration, FoldCalibration) else str(calibration)
        if not isinstance(calibration, FoldCalibration):
            calibration = FoldCalibration.load(calibration)
        check_calibration(calibration, source, descriptor=descriptor_name, horizon=horizon, exclusion=exclusion,
                          top_m=top_m, directions=directions)  # fmt: skip
        self.descriptor = descriptor
        self.llr_map = calibration.hard_negative_llr
        self.boundary = calibration.query_boundary(delta)
        self.top_m, self.exclusion = int(top_m), int(exclusion)
        self.horizon = (int(horizon[0]), int(horizon[1]))
        self.directions, self.representatives = list(directions), list(representatives)
        self.gate_config = gate_config
        self.gate = gate if gate is not None else GicpGate(gate_config)
        self.n_query_groups = 0  # queries with at least one retrieval candidate
        self.n_gate_evaluations = 0
        self._suppression = Suppression(suppression_frames)
        self._clusters = MotionClusterTracker(cluster_size_m)
        self._ids: list[Hashable] = []
        self._seen: set[Hashable] = set()
        self._item: tuple[tuple[int, ...], np.dtype] | None = None  # descriptor shape and dtype of keyframe 0
        self._scans: dict[int, np.ndarray] = {}
        self._database: _GrowingArray | None = None
        n_max = self.horizon[1]
        self._window_scores = np.zeros((n_max, 16), dtype=np.float32)  # row k % n_max: keyframe k's scores
        self._window_yaw = np.zeros((n_max, 16), dtype=np.float32)
        self._pending: deque[tuple[int, np.ndarray]] = deque()  # (query, its top-M) awaiting look-ahead
        self._z: list[float] = []
        self._registrations: dict[tuple[int, int], Registration] = {}  # a pair of two anchors is registered once
        self._finished = False

    @classmethod
    def from_config(
        cls, calibration: FoldCalibration | str | Path, config: dict, descriptor: str, gate: Gate | None = None
    ) -> "Admitter":  # fmt: skip
        """An admitter with the pipeline's settings for the family ``descriptor`` (a key of ``descriptors:``).

        ``config`` is the merged pipeline configuration (a plain mapping); the sections read (the descriptor's
        entry, ``retrieval``, ``qcsa``, ``labels``, ``gate``) are validated with their models.
        """
        if descriptor not in config["descriptors"]:
            raise KeyError(f"no descriptor {descriptor!r} in the configuration: {sorted(config['descriptors'])}")
        entry = DescriptorEntry.model_validate(config["descriptors"][descriptor])
        retrieval, qcsa = RetrievalConfig.model_validate(config["retrieval"]), QcsaConfig.model_validate(config["qcsa"])
        return cls(
            calibration,
            build_descriptor(entry.kind, entry.params),
            delta=qcsa.delta,
            top_m=retrieval.top_m,
            exclusion=retrieval.exclusion_frames,
            horizon=tuple(qcsa.horizon),
            directions=list(qcsa.directions),
            representatives=list(qcsa.representatives),
            suppression_frames=qcsa.suppression_frames,
            cluster_size_m=LabelsConfig.model_validate(config["labels"]).cluster_size_m,
            gate_config=GateConfig.model_validate(config["gate"]),
            gate=gate,
            descriptor_name=descriptor,
        )

    @property
    def n_keyframes(self) -> int:
        return len(self._ids)

    @property
    def z(self) -> np.ndarray:
        """(decided queries,) float64 Z_q of every query decided so far, in keyframe order (-inf: no segment)."""
        return np.array(self._z, dtype=np.float64)

    def add(
        self,
        keyframe_id: Hashable,
        *,
        odometry_pose: np.ndarray,
        scan: np.ndarray | None = None,
        descriptor: np.ndarray | None = None,
    ) -> list[LoopFactor]:
        """Take the next keyframe and return the factors of the queries that became decidable (latency n_max - 1).

        ``odometry_pose`` is its (4, 4) pose in the odometry frame (metres); ``scan`` its (n, 3) sensor-frame
        points (kept for the gate), ``descriptor`` its descriptor (computed from ``scan`` when not given).
        """
        if self._finished:
            raise RuntimeError("finish() was called: the admitter takes no more keyframes")
        pose, scan, value = self._checked(keyframe_id, odometry_pose, scan, descriptor)
        k = self.n_keyframes
        top, rows = self._retrieve(k, value, keyframe_id)  # before any state changes: a failing call changes nothing
        if self._database is None:
            self._database, self._item = _GrowingArray(value), (value.shape, value.dtype)
        self._database.append(value)
        self._ids.append(keyframe_id)
        self._seen.add(keyframe_id)
        if scan is not None:
            self._scans[k] = scan
        self._clusters.add(pose[:3, 3])
        self._store_window(k, rows)
        self.n_query_groups += int(top[0] >= 0)
        self._pending.append((k, top))
        factors = []
        while self._pending and self._pending[0][0] + self.horizon[1] - 1 <= k:
            factors += self._decide(*self._pending.popleft())
        return factors

    def finish(self) -> list[LoopFactor]:
        """Decide the queries still waiting for look-ahead (their paths end with the sequence); no more add()."""
        self._finished = True
        factors = []
        while self._pending:
            factors += self._decide(*self._pending.popleft())
        return factors

    def _checked(
        self, keyframe_id: Hashable, odometry_pose, scan, descriptor
    ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:  # fmt: skip
        """(pose, scan, descriptor) of a keyframe, or KeyframeError naming it; changes no state."""
        name = f"keyframe {keyframe_id!r}"
        try:
            repeated = keyframe_id in self._seen
        except TypeError:
            raise KeyframeError(f"{name}: a keyframe id must be hashable") from None
        if repeated:
            raise KeyframeError(f"{name}: this id was added before; every keyframe needs a new id")
        if scan is None and descriptor is None:
            raise KeyframeError(f"{name}: give its scan, its descriptor or both")
        try:
            pose = np.asarray(odometry_pose, dtype=np.float64)
        except (TypeError, ValueError):
            raise KeyframeError(f"{name}: odometry_pose must be a (4, 4) array of numbers") from None
        if pose.shape != (4, 4):
            raise KeyframeError(f"{name}: odometry_pose must be a (4, 4) transform, got {pose.shape}")
        if not np.isfinite(pose).all():
            raise KeyframeError(f"{name}: odometry_pose has NaN or infinite entries")
        if scan is not None:
            scan = np.asarray(scan)
            if scan.ndim != 2 or scan.shape[1] not in (3, 4) or scan.dtype.kind not in "fiu" or not np.isfinite(
                    scan[:, :3]).all():  # fmt: skip
                raise KeyframeError(f"{name}: the scan must be finite (n, 3) or (n, 4) points, got {scan.shape}")
        try:
            value = np.asarray(self.descriptor.compute(scan) if descriptor is None else descriptor)
        except (TypeError, ValueError) as error:
            raise KeyframeError(f"{name}: {error}") from None
        if value.dtype.kind not in "fciub":
            raise KeyframeError(f"{name}: descriptor must be an array of numbers, got dtype {value.dtype}")
        if value.dtype.kind in "fc" and not np.isfinite(value).all():
            raise KeyframeError(f"{name}: descriptor has NaN or infinite values")
        if self._item is not None and (value.shape, value.dtype) != self._item:
            raise KeyframeError(f"{name}: descriptor is {value.dtype} {value.shape}, keyframe {self._ids[0]!r} "
                                f"gave {self._item[1]} {self._item[0]}")  # fmt: skip
        if self._item is None:  # the family must accept the first descriptor: score it against itself
            try:
                check_distances(self.descriptor, *self.descriptor.distances(value[None], value[None]), (1, 1))
            except (TypeError, ValueError) as error:
                raise KeyframeError(f"{name}: {error}") from None
        return pose, scan, value

    def _retrieve(
        self, k: int, value: np.ndarray, keyframe_id: Hashable
    ) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray] | None]:
        """Keyframe k's (M,) top-M against its database (t <= k - exclusion) and its (scores, yaw) rows."""
        past = k - self.exclusion + 1
        if past <= 0:
            return np.full(self.top_m, -1, dtype=np.int64), None
        scores, yaw = self.descriptor.distances(value[None], self._database.view(past))
        try:
            check_distances(self.descriptor, scores, yaw, (1, past))
        except ValueError as error:
            raise KeyframeError(f"keyframe {keyframe_id!r}: {error}") from None
        scores = np.asarray(scores, dtype=np.float32)[0]
        padded = np.pad(scores, (0, max(self.top_m - past, 0)), constant_values=np.nan)  # fewer than M: -1 padding
        return top_m(padded[None], self.top_m)[0][0], (scores, np.asarray(yaw, dtype=np.float32)[0])

    def _store_window(self, k: int, rows: tuple[np.ndarray, np.ndarray] | None) -> None:
        """Keep keyframe k's (scores, yaw) rows, if any, in the look-ahead window (grown to the database length)."""
        if rows is None:
            return
        scores, yaw = rows
        past = len(scores)
        if past > self._window_scores.shape[1]:
            grown = max(past, 2 * self._window_scores.shape[1])
            for name in ("_window_scores", "_window_yaw"):
                window = getattr(self, name)
                setattr(self, name, np.concatenate([window, np.zeros((len(window), grown - window.shape[1]),
                                                                      dtype=np.float32)], axis=1))  # fmt: skip
        slot = k % self.horizon[1]
        self._window_scores[slot, :past] = scores
        self._window_yaw[slot, :past] = yaw

    def _decide(self, q: int, top: np.ndarray) -> list[LoopFactor]:
        """Best segment and Z_q of query q; the factors of its representatives when Z_q >= a_delta."""
        n = self.n_keyframes
        paths = anchored_paths(
            np.array([q]), top[None], self.directions, self.horizon, n_query=n, n_database=n, exclusion=self.exclusion
        )
        rows = paths.query_idx % self.horizon[1]
        pair_llr = self.llr_map(pair_values(paths, self._window_scores, rows))
        best = best_segments(paths, path_scores(paths, pair_llr))
        z = float(best.z[0])
        self._z.append(z)
        if not z >= self.boundary:
            return []
        reps = best.representatives(paths, self.representatives)
        factors = []
        for pair_q, pair_t, role, rank in zip(reps["q"].tolist(), reps["t"].tolist(), reps["role"], reps["rank"]):
            cluster_pair = (self._clusters.cluster_id[pair_q], self._clusters.cluster_id[pair_t])
            if self._suppression.suppresses(q, cluster_pair):
                continue
            slot = pair_q % self.horizon[1]
            yaw = float(self._window_yaw[slot, pair_t])
            request = PairRequest(self._ids[pair_q], self._ids[pair_t], yaw, self._scans.get(pair_q),
                                  self._scans.get(pair_t))  # fmt: skip
            if (pair_q, pair_t) not in self._registrations:
                self._registrations[pair_q, pair_t] = self.gate(request)
            registration = self._registrations[pair_q, pair_t]
            self.n_gate_evaluations += 1
            if not passes_gate(registration.fitness, registration.inlier_rmse, self.gate_config):
                continue
            self._suppression.record(q, cluster_pair)
            factors.append(
                LoopFactor(
                    query_id=request.query_id,
                    database_id=request.database_id,
                    q=pair_q,
                    t=pair_t,
                    anchor=q,
                    role=str(role),
                    rank=int(rank) + 1,
                    score=float(self._window_scores[slot, pair_t]),
                    yaw=yaw,
                    z=z,
                    transform=registration.transform,
                    measurement=transform_to_se2(registration.transform),
                    fitness=float(registration.fitness),
                    inlier_rmse=float(registration.inlier_rmse),
                )
            )
        return factors


def factor_proposal_rows(factors: list[LoopFactor], seq: str) -> pd.DataFrame:
    """The factors as gated proposal rows of sequence ``seq`` (PROPOSAL_COLUMNS + GATE_RESULT_COLUMNS), q and
    t the arrival indices: :func:`qcsa.admission.factors.factor_rows` adds the reference columns."""
    table = pd.DataFrame(
        {
            "seq": seq,
            "q": np.array([f.q for f in factors], dtype=np.int64),
            "t": np.array([f.t for f in factors], dtype=np.int64),
            "rank": np.array([f.rank for f in factors], dtype=np.int64),
            "score": np.array([f.score for f in factors], dtype=np.float64),
            "yaw": np.array([f.yaw for f in factors], dtype=np.float64),
            "segment_id": np.array([f.anchor for f in factors], dtype=np.int64),
            "role": [f.role for f in factors],
            "fitness": np.array([f.fitness for f in factors], dtype=np.float64),
            "inlier_rmse": np.array([f.inlier_rmse for f in factors], dtype=np.float64),
            "passed": np.ones(len(factors), dtype=bool),
        }
    )
    measurement = np.array([f.measurement for f in factors], dtype=np.float64).reshape(-1, 3)
    table[["meas_x", "meas_y", "meas_yaw"]] = measurement
    return table[[*PROPOSAL_COLUMNS, *GATE_RESULT_COLUMNS]]

