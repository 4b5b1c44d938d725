"""The streaming admitter (qcsa.online) against batch QCSA: same Z_q, same factors, bounded latency."""

import functools
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from qcsa.admission.factors import SequenceInputs
from qcsa.admission.qcsa import SegmentSettings, qcsa_factors, qcsa_proposals, query_segments
from qcsa.calibration import FoldCalibration, LlrMap
from qcsa.config import GateConfig
from qcsa.descriptors.scan_context_pp import ScanContextPP
from qcsa.gate.registration import Registration, prepare_scan, register
from qcsa.gate.table import GATE_COLUMNS, TRANSFORM_COLUMNS
from qcsa.io.scans import PointCloudWriter
from qcsa.io.sequence import keyframe_table, write_keyframes
from qcsa.labels import ReferenceLabels, motion_clusters
from qcsa.online import (
    Admitter,
    CalibrationMismatchError,
    GicpGate,
    KeyframeError,
    PairRequest,
    factor_proposal_rows,
)
from qcsa.poses import wrap_angle, yaw_to_quaternion
from qcsa.scores.compute import score_matrix
from qcsa.scores.storage import ScoreFile
from tests.plugin_descriptor import RangeHistogram
from tests.synthetic_scans import pillars, rotated

GATE = GateConfig(backend="small_gicp", fitness_min=0.5, rmse_max_m=0.15, voxel_m=0.25, max_correspondence_m=1.0,
                  max_iterations=30)  # fmt: skip
SETTINGS = SegmentSettings([1, -1], (4, 7), ["first", "middle", "last"])
DELTA, TOP_M, EXCLUSION, SUPPRESSION, CLUSTER_M = 0.3, 4, 10, 12, 0.9


def place_sequence() -> np.ndarray:
    """Place index of each keyframe: 0..79 forward, revisits 20..59 forward and 70..30 in reverse, new places."""
    return np.concatenate([np.arange(80), np.arange(20, 60), np.arange(70, 29, -1), np.arange(80, 130)])


def synthetic_inputs(seed: int = 5):
    """(descriptors (N, 16) range histograms, keyframe table) of a route over look-alike places."""
    rng = np.random.default_rng(seed)
    places = place_sequence()
    motifs = rng.dirichlet(np.ones(16), size=9)  # nine look-alike place types
    signature = 0.7 * motifs[np.arange(130) % 9] + 0.3 * rng.dirichlet(np.ones(16), size=130)
    noisy = signature[places] + rng.normal(0.0, 0.012, (len(places), 16))
    descriptors = (np.abs(noisy) / np.abs(noisy).sum(axis=1, keepdims=True)).astype(np.float32)
    reference = np.column_stack([0.3 * places, np.zeros(len(places)), np.zeros(len(places))])
    odometry = reference + np.cumsum(rng.normal(0.0, 0.01, reference.shape), axis=0) * [1, 1, 0]
    odometry[100:103] = odometry[99]  # the robot stands still: zero-length steps
    quaternion = yaw_to_quaternion(np.zeros(len(places)))
    stamps = 0.1 * np.arange(len(places))
    table = keyframe_table(np.arange(len(places)), stamps, np.column_stack([reference, quaternion]),
                           np.column_stack([odometry, quaternion]))  # fmt: skip
    return descriptors, table


def fold_file(tmp_path) -> FoldCalibration:
    """A saved fold whose LLR favours small histogram distances and whose a_delta lies among the queries' Z_q."""
    grid = np.linspace(0.0, 1.0, 101)
    llr = np.clip(2.5 - 14.0 * grid + 6.0 * grid**2, -3.0, 3.0)
    maxima = np.sort(np.random.default_rng(1).normal(2.0, 3.0, 60))
    empty = np.zeros(2)
    fold = FoldCalibration(
        "syn", ("cal1", "cal2"), SETTINGS.horizon, LlrMap(grid, llr, grid * 0, grid * 0, 50, 50, valid=True),
        LlrMap(empty, empty, empty, empty, 0, 0, valid=False), maxima, np.sort(maxima), (),
    )  # fmt: skip
    fold.save(tmp_path / "fold-syn.npz")
    return FoldCalibration.load(tmp_path / "fold-syn.npz")


def fake_registration(q: int, t: int, init_yaw: float) -> Registration:
    """A deterministic stand-in for G-ICP: fitness and RMSE drawn from the pair, a pose near the yaw guess."""
    rng = np.random.default_rng(10_000 * q + t)
    yaw = (0.0 if np.isnan(init_yaw) else init_yaw) + rng.normal(0.0, 0.05)
    transform = np.eye(4)
    transform[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    transform[:2, 3] = rng.normal(0.0, 0.3, 2)
    return Registration(transform, float(rng.uniform(0.2, 1.0)), float(rng.uniform(0.02, 0.2)), 1.0)


def gate_table(proposals: pd.DataFrame) -> pd.DataFrame:
    """The batch gate table of every proposed pair under :func:`fake_registration`."""
    pairs = proposals.drop_duplicates(["q", "t"])
    rows = []
    for q, t, yaw in pairs[["q", "t", "yaw"]].itertuples(index=False):
        registration = fake_registration(int(q), int(t), float(yaw))
        rows.append({"q": q, "t": t, "init_yaw": yaw, "fitness": registration.fitness,
                     "inlier_rmse": registration.inlier_rmse,
                     **dict(zip(TRANSFORM_COLUMNS, registration.transform.ravel(), strict=True)),
                     "runtime_ms": 1.0, "backend": GATE.backend, "voxel_m": GATE.voxel_m,
                     "max_correspondence_m": GATE.max_correspondence_m,
                     "max_iterations": GATE.max_iterations})  # fmt: skip
    return pd.DataFrame(rows, columns=list(GATE_COLUMNS)).astype({"q": np.int64, "t": np.int64})


class HistogramWithYaw(RangeHistogram):
    """The plugin's histogram family with a yaw estimate per pair: the shift between the two histograms' modes."""

    def distances(self, queries: np.ndarray, database: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        scores, _ = super().distances(queries, database)
        shift = np.argmax(queries, axis=1)[:, None] - np.argmax(database, axis=1)[None, :]
        return scores, wrap_angle(shift * (2 * np.pi / self.bins)).astype(np.float32)


def histogram_family():
    return HistogramWithYaw(bins=16, max_range_m=20.0)


def run_online(fold, descriptors, table):
    """Feed the admitter keyframe by keyframe; (factors, keyframe count at each factor's emission, admitter)."""
    requests = []

    def gate(request: PairRequest) -> Registration:
        requests.append(request)
        return fake_registration(request.query_id, request.database_id, request.init_yaw)

    admitter = Admitter(fold, histogram_family(), delta=DELTA, top_m=TOP_M, exclusion=EXCLUSION,
                        horizon=SETTINGS.horizon, directions=SETTINGS.directions,
                        representatives=SETTINGS.representatives, suppression_frames=SUPPRESSION,
                        cluster_size_m=CLUSTER_M, gate_config=GATE, gate=gate)  # fmt: skip
    factors, emitted_at = [], []
    for k, row in enumerate(table.itertuples(index=False)):
        pose = np.eye(4)
        pose[:3, 3] = [row.odo_x, row.odo_y, row.odo_z]
        new = admitter.add(k, odometry_pose=pose, descriptor=descriptors[k])
        factors += new
        emitted_at += [k] * len(new)
    tail = admitter.finish()
    return factors + tail, emitted_at + [None] * len(tail), admitter, requests


def batch_qcsa(tmp_path, fold, descriptors, table):
    """Batch QCSA's factor set and per-query Z_q on the same scores, calibration and gate answers."""
    scores, yaw = score_matrix(histogram_family(), descriptors, EXCLUSION)
    score_file = ScoreFile.from_matrix("hist", "syn", "syn", EXCLUSION, scores, yaw, m=TOP_M)
    proposals = qcsa_proposals([score_file], [fold], DELTA, SETTINGS)
    clusters = motion_clusters(table[["ref_x", "ref_y", "ref_z"]].to_numpy(), cluster_size_m=CLUSTER_M)
    no_pairs = np.zeros((0, 2), dtype=np.int64)
    labels = ReferenceLabels(clusters, no_pairs, no_pairs, np.zeros(0, np.int64), np.zeros(0, np.int8))
    inputs = SequenceInputs("syn", table, labels, score_file, gate_table(proposals))
    factor_set = qcsa_factors(proposals, [inputs], [fold], delta=DELTA, gate_on=True, settings=SETTINGS,
                              suppression_frames=SUPPRESSION, gate_config=GATE, cluster_size_m=CLUSTER_M)  # fmt: skip
    _, best = query_segments(score_file, fold.hard_negative_llr, directions=SETTINGS.directions,
                             horizon=SETTINGS.horizon)  # fmt: skip
    return factor_set, best.z, proposals


COMPARED = ["q", "t", "rank", "score", "yaw", "segment_id", "role", "fitness", "inlier_rmse", "passed",
            "meas_x", "meas_y", "meas_yaw"]  # fmt: skip


def test_streaming_factors_and_z_equal_the_batch(tmp_path):
    descriptors, table = synthetic_inputs()
    fold = fold_file(tmp_path)
    batch, batch_z, proposals = batch_qcsa(tmp_path, fold, descriptors, table)
    factors, emitted_at, admitter, requests = run_online(fold, descriptors, table)

    np.testing.assert_array_equal(admitter.z, batch_z)  # bit for bit, -inf where a query has no segment
    online_rows = factor_proposal_rows(factors, "syn")[COMPARED]
    batch_rows = batch.factors[COMPARED]

    def ordered(rows):
        return rows.sort_values(["segment_id", "q", "t"]).reset_index(drop=True)

    pd.testing.assert_frame_equal(ordered(online_rows), ordered(batch_rows), check_exact=True)
    assert batch.counter("syn") == (admitter.n_query_groups, admitter.n_gate_evaluations)
    # The case is not trivial: factors, gate rejections and suppressed representatives all occur.
    assert 0 < (batch_z >= admitter.boundary).sum() < np.isfinite(batch_z).sum()  # a_delta decides
    triggered = len(proposals)
    assert len(factors) >= 5 and len(factors) < admitter.n_gate_evaluations < triggered
    # Each pair is registered once (a pair two anchors share is evaluated twice), with the batch's initial yaw.
    gated = {(r.query_id, r.database_id): r.init_yaw for r in requests}
    assert len(gated) == len(requests) < batch.counter("syn")[1]
    batch_yaw = proposals.drop_duplicates(["q", "t"]).set_index(["q", "t"])["yaw"]
    assert batch_yaw.notna().all() and all(batch_yaw.loc[pair] == yaw for pair, yaw in gated.items())
    # Latency: a factor of anchor q is emitted by keyframe q + n_max - 1; finish() only decides the tail.
    n_max, n = SETTINGS.horizon[1], len(table)
    for factor, k in zip(factors, emitted_at, strict=True):
        assert (k is None and factor.anchor > n - n_max) or (k is not None and k - factor.anchor == n_max - 1)


def test_latency_is_n_max_minus_one_and_finish_flushes(tmp_path):
    descriptors, table = synthetic_inputs()
    _, _, admitter, _ = run_online(fold_file(tmp_path), descriptors, table)
    assert len(admitter.z) == len(table)
    fresh = Admitter(fold_file(tmp_path), histogram_family(), delta=DELTA, top_m=TOP_M, exclusion=EXCLUSION,
                     horizon=SETTINGS.horizon, directions=SETTINGS.directions, representatives=["first"],
                     suppression_frames=0, cluster_size_m=CLUSTER_M, gate_config=GATE, gate=lambda r: None)  # fmt: skip
    for k in range(SETTINGS.horizon[1] + 2):
        fresh.add(k, odometry_pose=np.eye(4), descriptor=descriptors[k])
        assert len(fresh.z) == max(0, k - SETTINGS.horizon[1] + 2)  # query q decided when q + n_max - 1 arrives
    fresh.finish()
    assert len(fresh.z) == SETTINGS.horizon[1] + 2
    with pytest.raises(RuntimeError, match="finish"):
        fresh.add(99, odometry_pose=np.eye(4), descriptor=descriptors[0])


def test_the_horizon_must_be_the_calibrations(tmp_path):
    with pytest.raises(ValueError, match="horizon"):
        Admitter(fold_file(tmp_path), histogram_family(), delta=DELTA, top_m=TOP_M, exclusion=EXCLUSION,
                 horizon=(5, 9), directions=[1], representatives=["first"], suppression_frames=0,
                 cluster_size_m=CLUSTER_M, gate_config=GATE)  # fmt: skip


def test_gicp_gate_is_the_batch_registration():
    scan = pillars(3)
    moved = rotated(scan, 0.4) + [0.3, -0.2, 0.0]
    gate = GicpGate(GATE)
    online = gate(PairRequest("a", "b", -0.35, scan, moved))
    batch = register(prepare_scan(scan, GATE), prepare_scan(moved, GATE), -0.35, GATE)
    np.testing.assert_array_equal(online.transform, batch.transform)
    assert (online.fitness, online.inlier_rmse) == (batch.fitness, batch.inlier_rmse)
    assert online.fitness > 0.9  # the pillars realign: the pose of b in a's frame undoes the rotation
    assert np.arctan2(online.transform[1, 0], online.transform[0, 0]) == pytest.approx(-0.4, abs=0.02)
    again = gate(PairRequest("a", "b", -0.35, None, None))  # prepared scans are kept by keyframe id
    np.testing.assert_array_equal(again.transform, online.transform)


# ----------------------------------------------------------------------------- bad input (issue 35)


def admitter_for(fold, gate=None, family=None, **changes):
    settings = dict(delta=DELTA, top_m=TOP_M, exclusion=EXCLUSION, horizon=SETTINGS.horizon,
                    directions=SETTINGS.directions, representatives=SETTINGS.representatives,
                    suppression_frames=SUPPRESSION, cluster_size_m=CLUSTER_M, gate_config=GATE)  # fmt: skip
    return Admitter(fold, family or histogram_family(), gate=gate, **(settings | changes))


@functools.cache
def batch_reference(seed: int):
    """(descriptors, table, fold, batch factor rows, batch counters) of synthetic route ``seed``."""
    descriptors, table = synthetic_inputs(seed)
    with tempfile.TemporaryDirectory() as folder:
        fold = fold_file(Path(folder))
        batch, _, _ = batch_qcsa(Path(folder), fold, descriptors, table)
    rows = batch.factors[COMPARED].sort_values(["segment_id", "q", "t"]).reset_index(drop=True)
    return descriptors, table, fold, rows, batch.counter("syn")


def odometry_pose(table, k):
    pose = np.eye(4)
    pose[:3, 3] = table.loc[k, ["odo_x", "odo_y", "odo_z"]].to_numpy()
    return pose


POISONS = ["nan_pose", "inf_pose", "nan_descriptor", "short_descriptor", "repeated_id", "nan_scan", "bad_pose_shape",
           "text_pose", "text_descriptor"]


def poisoned(kind, k, ids, descriptors, table):
    """The keyword arguments of a bad add() in place of keyframe k (ids: the stream's ids so far and k's)."""
    pose, descriptor, scan, keyframe_id = odometry_pose(table, k), descriptors[k].copy(), None, ids[k]
    if kind == "nan_pose":
        pose[1, 3] = np.nan
    elif kind == "inf_pose":
        pose[0, 0] = np.inf
    elif kind == "bad_pose_shape":
        pose = pose[:3]
    elif kind == "text_pose":
        pose = pose.astype(str).tolist()
        pose[2][3] = "north"
    elif kind == "text_descriptor":
        descriptor = descriptor.astype(str)
    elif kind == "nan_descriptor":
        descriptor[3] = np.nan
    elif kind == "short_descriptor":
        descriptor = descriptor[:-1]
    elif kind == "repeated_id":
        keyframe_id = ids[max(k - 1, 0)] if k else None
    elif kind == "nan_scan":
        scan = np.zeros((20, 3))
        scan[4, 2] = np.nan
    return dict(keyframe_id=keyframe_id, odometry_pose=pose, descriptor=descriptor, scan=scan)


@settings(max_examples=25, deadline=None)
@given(seed=st.sampled_from([5, 6]), id_seed=st.integers(0, 2**32 - 1), poison=st.none() | st.tuples(
    st.sampled_from(POISONS), st.integers(0, 129)))  # fmt: skip
def test_any_valid_stream_gives_the_batch_factors_and_a_poisoned_add_raises_naming_its_id(seed, id_seed, poison):
    descriptors, table, fold, batch_rows, batch_counter = batch_reference(seed)
    # Any distinct hashable ids: the factors are those of the batch (arrival indices q, t).
    rng = np.random.default_rng(id_seed)
    ids = [f"kf{v}" for v in rng.choice(10**6, len(table), replace=False)]
    index = {keyframe_id: k for k, keyframe_id in enumerate(ids)}

    def gate(request):
        return fake_registration(index[request.query_id], index[request.database_id], request.init_yaw)

    admitter, factors = admitter_for(fold, gate), []
    for k in range(len(table)):
        # Keyframe 0 has no earlier id to repeat, and it sets the descriptor shape for a family that does not check
        # its input (this one; a checking family refuses it, the next test).
        if poison is not None and poison[1] == k and not (poison[0] in ("repeated_id", "short_descriptor") and k == 0):
            bad = poisoned(poison[0], k, ids, descriptors, table)
            with pytest.raises(KeyframeError, match=f"^keyframe {bad['keyframe_id']!r}: "):
                admitter.add(bad.pop("keyframe_id"), **bad)
        factors += admitter.add(ids[k], odometry_pose=odometry_pose(table, k), descriptor=descriptors[k])
    factors += admitter.finish()
    # The rejected call changed nothing: the stream continues and ends as the batch does.
    online = factor_proposal_rows(factors, "syn")[COMPARED].sort_values(["segment_id", "q", "t"]).reset_index(drop=True)
    pd.testing.assert_frame_equal(online, batch_rows, check_exact=True)
    assert (admitter.n_query_groups, admitter.n_gate_evaluations) == batch_counter
    assert all(f.query_id == ids[f.q] and f.database_id == ids[f.t] for f in factors)


def test_a_wrong_descriptor_shape_on_the_first_keyframe_is_named(tmp_path):
    # A family that checks its input refuses a wrong first descriptor (no earlier one to compare with).
    family = ScanContextPP(context="polar", rings=4, sectors=8, max_radius_m=10.0, cart_rows=4, cart_cols=4,
                           cart_x_max_m=10.0, cart_y_max_m=10.0, search_ratio=1.0, augment=1, shift_m=0.0,
                           height_offset_m=0.0)  # fmt: skip
    context = family.compute(pillars(1))
    checking = admitter_for(fold_file(tmp_path), family=family)
    with pytest.raises(KeyframeError, match=r"^keyframe 0: ScanContextPP"):
        checking.add(0, odometry_pose=np.eye(4), descriptor=context[:, :-1])
    checking.add(0, odometry_pose=np.eye(4), descriptor=context)
    # Every later descriptor must have the first one's shape and dtype.
    descriptors, _ = synthetic_inputs()
    admitter = admitter_for(fold_file(tmp_path))
    admitter.add("a", odometry_pose=np.eye(4), descriptor=descriptors[0])
    with pytest.raises(KeyframeError, match=r"^keyframe 'b': descriptor is float32 \(16, 2\), keyframe 'a' gave"):
        admitter.add("b", odometry_pose=np.eye(4), descriptor=np.stack([descriptors[1]] * 2, axis=1))
    assert admitter.n_keyframes == 1


def test_a_fold_of_other_settings_is_refused_naming_the_file(tmp_path):
    fold = fold_file(tmp_path)
    recorded = FoldCalibration(*(getattr(fold, f) for f in ("test_seq", "calibration_seqs", "horizon",
                               "hard_negative_llr", "generic_llr", "query_maxima", "pair_statistics", "warnings")),
                               descriptor="minkloc3d_v2", exclusion=EXCLUSION, top_m=TOP_M,
                               directions=tuple(SETTINGS.directions))  # fmt: skip
    path = tmp_path / "fold-other.npz"
    recorded.save(path)
    admitter_for(path)  # the settings recorded are the admitter's
    with pytest.raises(CalibrationMismatchError, match=r"fold-other\.npz: .*descriptor 'minkloc3d_v2'.*'hist'"):
        admitter_for(path, descriptor_name="hist")
    admitter_for(path, descriptor_name="minkloc3d_v2")
    for change in ({"exclusion": EXCLUSION + 1}, {"top_m": TOP_M + 1}, {"directions": [1]}):
        with pytest.raises(CalibrationMismatchError, match=rf"fold-other\.npz: .*{next(iter(change))}"):
            admitter_for(path, **change)
    config = yaml.safe_load((Path(__file__).parents[1] / "config" / "config.yaml").read_text())
    config["retrieval"] |= {"top_m": TOP_M, "exclusion_frames": EXCLUSION}
    config["qcsa"] |= {"horizon": list(SETTINGS.horizon), "directions": list(SETTINGS.directions)}
    with pytest.raises(CalibrationMismatchError, match=r"fold-other\.npz: .*'minkloc3d_v2'.*'scan_context_pp'"):
        Admitter.from_config(path, config, "scan_context_pp")


def tiny_sequence(folder: Path, n: int) -> Path:
    """A standard-format sequence of n keyframes along x (pillar scans) and its labels; the sequence folder."""
    _, table = synthetic_inputs()
    (folder / "seq").mkdir()
    write_keyframes(table.iloc[:n].reset_index(drop=True), folder / "seq" / "keyframes.parquet")
    writer = PointCloudWriter(folder / "seq" / "scans")
    for k in range(n):
        writer.append(pillars(k))
    writer.close()
    no_pairs = np.zeros((0, 2), dtype=np.int64)
    ReferenceLabels(np.arange(n), no_pairs, no_pairs, np.zeros(0, np.int64), np.zeros(0, np.int8)).save(
        folder / "labels.npz")  # fmt: skip
    return folder / "seq"


@pytest.mark.parametrize("case", ["other_stack", "missing_sequence", "unknown_family", "other_labels"])
def test_the_example_stops_with_one_line_naming_the_culprit(tmp_path, case):
    sequence = tiny_sequence(tmp_path, 30)
    rows = {"other_stack": 31}.get(case, 30)
    np.save(tmp_path / "descriptors.npy", synthetic_inputs()[0][:rows])
    if case == "other_labels":
        no_pairs = np.zeros((0, 2), dtype=np.int64)
        ReferenceLabels(np.arange(29), no_pairs, no_pairs, np.zeros(0, np.int64), np.zeros(0, np.int8)).save(
            tmp_path / "labels.npz")  # fmt: skip
    fold_file(tmp_path)
    args = [sys.executable, str(Path(__file__).parents[1] / "examples" / "online_admission.py"),
            str(tmp_path / "nowhere" if case == "missing_sequence" else sequence),
            "--calibration", str(tmp_path / "fold-syn.npz"), "--labels", str(tmp_path / "labels.npz"),
            "--descriptor", "no_such_family" if case == "unknown_family" else "scan_context_pp",
            "--descriptors", str(tmp_path / "descriptors.npy"), "--output", str(tmp_path / "out.parquet")]  # fmt: skip
    result = subprocess.run(args, capture_output=True, text=True, timeout=120)
    culprit = {"other_stack": r"descriptors\.npy: 31 descriptors for 30 keyframes", "missing_sequence": "nowhere",
               "unknown_family": "no_such_family", "other_labels": r"labels\.npz: labels of 29 keyframes"}[case]
    assert result.returncode == 1 and not (tmp_path / "out.parquet").exists()
    assert len(result.stderr.strip().splitlines()) == 1 and re.search(culprit, result.stderr), result.stderr


def test_a_pipeline_fold_without_recorded_settings_is_checked_by_its_folder(tmp_path):
    folder = tmp_path / "results" / "lib" / "calibration" / "minkloc3d_v2" / "h4-7"
    folder.mkdir(parents=True)
    fold_file(tmp_path).save(folder / "fold-syn.npz")  # records no family (a file written before they were)
    with pytest.raises(CalibrationMismatchError, match=r"minkloc3d_v2/h4-7/fold-syn\.npz: .*descriptor 'minkloc3d_v2'"):
        admitter_for(folder / "fold-syn.npz", descriptor_name="scan_context_pp")
    admitter_for(folder / "fold-syn.npz", descriptor_name="minkloc3d_v2")
    admitter_for(tmp_path / "fold-syn.npz", descriptor_name="scan_context_pp")  # no record, no pipeline folder


@pytest.mark.parametrize("kind", POISONS)
def test_each_poisoned_add_raises_naming_its_id_and_changes_nothing(tmp_path, kind):
    descriptors, table = synthetic_inputs()
    admitter, ids = admitter_for(fold_file(tmp_path), gate=lambda r: fake_registration(0, 0, 0.0)), list(range(130))
    for k in range(40):
        admitter.add(ids[k], odometry_pose=odometry_pose(table, k), descriptor=descriptors[k])
    bad = poisoned(kind, 40, ids, descriptors, table)
    with pytest.raises(KeyframeError, match=f"^keyframe {bad['keyframe_id']!r}: "):
        admitter.add(bad.pop("keyframe_id"), **bad)
    assert admitter.n_keyframes == 40 and len(admitter.z) == 40 - SETTINGS.horizon[1] + 1
