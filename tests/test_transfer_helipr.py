"""Table VI on recorded sequences: ``transfer.source`` (config/helipr.yaml), import_transfer_sequence and the
anchors, on generated HeLiPR-format Bridge folders."""

import copy
import subprocess
import sys

import numpy as np
import pytest
import yaml
from snakemake.utils import update_config

from qcsa.config import ConfigError, validate_config
from qcsa.io.keyframes import select_keyframes
from qcsa.io.mulran import MulranReader
from qcsa.io.sequence import load_sequence
from qcsa.io.sources import reference_odometry
from qcsa.io.trajectory import euler_pose_matrix, matrices_to_poses, poses_to_matrices
from qcsa.transfer.anchors import TransferAnchors
from tests.conftest import ROOT
from tests.test_io_helipr import START_NS, write_helipr_sequence
from tests.test_io_kitti import scene_points
from tests.test_io_mulran import EXTRINSIC, base_pose, write_mulran_sequence
from tests.test_transfer_data import assert_labels_match_a_brute_force_count

HELIPR = ROOT / "config" / "helipr.yaml"
OVERLAY = yaml.safe_load(HELIPR.read_text())
DATASET = OVERLAY["dataset"]
# Generated sequences: name -> (lane y, start x, sensor yaw wobble amplitude in degrees). Bridge02's sensor swings
# +-30 deg every 4 m of travel (the library's 20 deg rotation keyframes would fire there; distance alone must not).
BRIDGES = {"Bridge01": (-2.15, 0.0, 0.0), "Bridge02": (-5.65, 3.0, 30.0)}
LENGTH_M = 40.0
MAX_STEP_M = 0.3  # scans are 0.1-0.3 m apart, 0.1 s apart


def merged(*overlays: dict) -> dict:
    """config/config.yaml with the overlays merged in order, as Snakemake merges --configfile files."""
    config = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    for overlay in overlays:
        update_config(config, copy.deepcopy(overlay))
    return config


def root_overlay(root, **transfer) -> dict:
    """transfer.source.root set to ``root``, and further transfer keys."""
    return {"transfer": {"source": {"root": str(root)}, **transfer}}


def write_bridges(root) -> dict[str, tuple[np.ndarray, list[np.ndarray]]]:
    """Straight drives along x in HeLiPR format under ``root``: name -> (sensor poses (n, 4, 4), scans)."""
    written = {}
    for seed, (name, (lane_y, start_x, wobble_deg)) in enumerate(BRIDGES.items()):
        steps = np.random.default_rng(seed).uniform(0.1, MAX_STEP_M, size=400)
        x = start_x + np.concatenate([[0.0], np.cumsum(steps)])
        x = x[x <= start_x + LENGTH_M]
        yaw = wobble_deg * np.sin(2 * np.pi * x / 4.0)
        poses = np.stack([euler_pose_matrix(xi, lane_y, 1.8, 0.0, 0.0, yi) for xi, yi in zip(x, yaw)])
        stamps = START_NS + 100_000_000 * np.arange(len(x))
        scans = write_helipr_sequence(root / name, "Ouster", stamps, poses, [30] * len(x), seed=seed)
        written[name] = (poses, scans)
    return written


def path_length(xy: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])


def first_at_or_past(xy: np.ndarray, spacing_m: float) -> list[int]:
    """Brute force: for every multiple of the spacing, the first position whose path length reaches it."""
    s = path_length(xy)
    found = []
    for j in range(int(s[-1] // spacing_m) + 1):
        k = next(i for i, length in enumerate(s) if length >= j * spacing_m - 1e-3)
        if k not in found:
            found.append(k)
    return found


def snakemake(workdir, overlay: dict, *args: str) -> subprocess.CompletedProcess:
    """snakemake -j1 in ``workdir`` with config/helipr.yaml and then ``overlay`` (a file in ``workdir``)."""
    workdir.mkdir(exist_ok=True)
    overlay_file = workdir / "overlay.yaml"
    overlay_file.write_text(yaml.safe_dump(overlay))
    command = [
        sys.executable, "-m", "snakemake", "-j1", "--snakefile", str(ROOT / "Snakefile"), "--directory", str(workdir),
        *args, "--configfile", str(HELIPR), str(overlay_file),
    ]  # fmt: skip
    return subprocess.run(command, capture_output=True, text=True, timeout=600)


def job_counts(log: str) -> dict[str, int]:
    """Rule -> job count of the first "Job stats" table Snakemake printed."""
    lines = log[log.index("Job stats:") :].splitlines()[3:]
    rows = [line.split() for line in lines[: next(i for i, line in enumerate(lines) if line.startswith("total"))]]
    return {rule: int(count) for rule, count in rows}


# --------------------------------------------------------------------------- config


def test_overlay_reads_the_bridge_sequences_and_keeps_the_library(tmp_path):
    config = validate_config(merged(OVERLAY, root_overlay(tmp_path)))
    default = validate_config(merged())
    transfer = config.transfer
    assert transfer.source.kind == "helipr" and transfer.source.root == str(tmp_path)
    assert transfer.sequence_names == ["Bridge01", "Bridge02", "Bridge03", "Bridge04"]
    assert transfer.pairs == [["Bridge01", "Bridge02"], ["Bridge02", "Bridge03"], ["Bridge03", "Bridge04"],
                              ["Bridge04", "Bridge01"]]
    # The same cyclic pairing as the default's simulated bridge sequences.
    index = {name: i for i, name in enumerate(transfer.sequence_names)}
    default_index = {name: i for i, name in enumerate(default.transfer.sequence_names)}
    assert [[index[q], index[d]] for q, d in transfer.pairs] == [
        [default_index[q], default_index[d]] for q, d in default.transfer.pairs
    ]
    # The library is the main dataset, unchanged: its thresholds, keyframes and descriptor parameters are those the
    # calibration Table VI carries over was fitted with.
    assert config.source.kind == "simulated" and config.sequences == default.sequences
    for section in ("keyframes", "labels", "descriptors", "qcsa", "llr_tests", "gate", "retrieval"):
        assert getattr(config, section) == getattr(default, section), section
    assert transfer.anchors == default.transfer.anchors and transfer.evaluation == default.transfer.evaluation
    # Its own results and tables folder, never the tracked paper_tables/.
    assert config.dataset != default.dataset and config.paper_tables_dir == f"results/{config.dataset}/paper_tables"


def test_snulib_given_last_keeps_the_transfer_source(tmp_path, monkeypatch):
    snulib = yaml.safe_load((ROOT / "config" / "snulib.yaml").read_text())
    monkeypatch.chdir(tmp_path)  # snulib.yaml's checkpoints, relative to the working directory
    for entry in snulib["descriptors"].values():
        (tmp_path / entry["params"]["weights"]).parent.mkdir(exist_ok=True)
        (tmp_path / entry["params"]["weights"]).touch()
    roots = [root_overlay(tmp_path), {"source": {"root": str(tmp_path)}}]
    config = validate_config(merged(OVERLAY, snulib, *roots))
    assert config.dataset == "snulib" and config.source.kind == "rosbag"
    assert config.transfer.source.kind == "helipr" and config.transfer.sequence_names[0] == "Bridge01"
    # The other order would put the SNU library run into this overlay's results folder.
    assert validate_config(merged(snulib, OVERLAY, *roots)).dataset == DATASET


def test_transfer_source_errors_name_the_key(tmp_path):
    with pytest.raises(ConfigError, match=r"'transfer.source.root': .*no such dataset folder.*see config/helipr.yaml"):
        validate_config(merged(OVERLAY, root_overlay(tmp_path / "nowhere")))
    config = merged(OVERLAY)
    del config["transfer"]["source"]["root"]
    with pytest.raises(ConfigError, match=r"'transfer.source.root': missing \(every key of config/helipr.yaml"):
        validate_config(config)
    bad_pair = root_overlay(tmp_path, pairs=[["Bridge01", "Bridge09"]])
    with pytest.raises(ConfigError, match=r"'transfer': .*pairs: \['Bridge09'\] are not transfer sequences"):
        validate_config(merged(OVERLAY, bad_pair))
    with pytest.raises(ConfigError, match=r"'transfer': .*sequences: missing"):
        validate_config(merged(OVERLAY, root_overlay(tmp_path, sequences=None)))
    odometry = {"transfer": {"source": {"root": str(tmp_path), "odometry": {"kind": "kiss_icp"}}}}
    with pytest.raises(ConfigError, match=r"'transfer.source': .*odometry: not a transfer.source key"):
        validate_config(merged(OVERLAY, odometry))
    with pytest.raises(ConfigError, match=r"'transfer.source.sensor': .*see config/helipr.yaml"):
        validate_config(merged(OVERLAY, root_overlay(tmp_path), {"transfer": {"source": {"sensor": "Hesai"}}}))


# --------------------------------------------------------------------------- workflow


ANCHORS_FILE = f"results/{DATASET}/transfer/anchors/Bridge01__Bridge02.npz"


@pytest.fixture(scope="module")
def imported(tmp_path_factory):
    """(tmp folder, generated sequences, overlay) after snakemake ran the anchors of Bridge01 vs Bridge02 on the
    generated folders: the two imports and the anchors job, and only those (no library job)."""
    tmp_path = tmp_path_factory.mktemp("transfer_helipr")
    written = write_bridges(tmp_path / "helipr")
    pairs = [["Bridge01", "Bridge02"], ["Bridge02", "Bridge01"]]
    overlay = root_overlay(tmp_path / "helipr", sequences=list(BRIDGES), pairs=pairs)
    result = snakemake(tmp_path / "work", overlay, ANCHORS_FILE)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert job_counts(result.stdout + result.stderr) == {"import_transfer_sequence": 2, "transfer_anchors": 1}
    return tmp_path, written, overlay


def test_import_and_anchors_on_generated_bridge_folders(imported):
    tmp_path, written, _ = imported
    sequences = tmp_path / "work" / "results" / DATASET / "transfer" / "sequences"
    reference_xy = {}
    for name, (poses, scans) in written.items():
        sequence = load_sequence(sequences / name)
        table = sequence.keyframes
        frames = table["frame_id"].to_numpy()
        # A keyframe once the sensor is 1.0 m (anchors.trajectory_spacing_m) from the previous one, by distance
        # alone: greedy selection by hand over the generated positions.
        expected, last = [0], 0
        for i in range(1, len(poses)):
            if np.linalg.norm(poses[i, :3, 3] - poses[last, :3, 3]) >= 1.0:
                expected.append(i)
                last = i
        assert frames.tolist() == expected
        gaps = np.diff(poses[frames, 0, 3])
        assert (gaps >= 1.0 - 1e-9).all() and (gaps < 1.0 + MAX_STEP_M).all()
        if name == "Bridge02":  # the library's 20 deg rotation keyframes would add keyframes on the wobble
            wobble = select_keyframes(poses[:, :3, 3], matrices_to_poses(poses)[:, 3:], 1.0, 20.0)
            assert len(wobble) > len(frames)
        # Reference = the ground truth at the keyframes; the odometry is the reference.
        ref = table[[f"ref_{c}" for c in ("x", "y", "z", "qw", "qx", "qy", "qz")]].to_numpy()
        odo = table[[f"odo_{c}" for c in ("x", "y", "z", "qw", "qx", "qy", "qz")]].to_numpy()
        np.testing.assert_allclose(ref, matrices_to_poses(poses[frames]), atol=1e-6)
        np.testing.assert_allclose(odo, ref, atol=1e-9)
        np.testing.assert_allclose(table["stamp"] - START_NS / 1e9, 0.1 * frames, atol=1e-6)
        # One scan per keyframe, the generated points of its frame.
        assert len(sequence.scans) == len(frames)
        for k in (0, len(frames) // 2, len(frames) - 1):
            np.testing.assert_array_equal(sequence.scans.load(k), scans[frames[k]])
        reference_xy[name] = ref[:, :2]

    anchors = TransferAnchors.load(tmp_path / "work" / ANCHORS_FILE)
    query_xy, database_xy = reference_xy["Bridge01"], reference_xy["Bridge02"]
    assert anchors.query_anchors.tolist() == first_at_or_past(query_xy, 10.0)
    assert anchors.database_anchors.tolist() == first_at_or_past(database_xy, 5.0)
    for xy, chosen, spacing in ((query_xy, anchors.query_anchors, 10.0), (database_xy, anchors.database_anchors, 5.0)):
        assert chosen[0] == 0
        steps = np.diff(path_length(xy)[chosen])
        assert (np.abs(steps - spacing) < 1.0 + MAX_STEP_M).all()
    assert_labels_match_a_brute_force_count(anchors, query_xy, database_xy)


def test_table_vi_plans_imports_and_no_simulated_bridge(imported):
    tmp_path, _, overlay = imported
    # An edited raw file (the same poses, one more blank line) plans that sequence's import again, and only it.
    ground_truth = tmp_path / "helipr" / "Bridge02" / "LiDAR_GT" / "global_Ouster_gt.txt"
    ground_truth.write_text(ground_truth.read_text() + "\n")
    result = snakemake(tmp_path / "work", overlay, "-n", "helipr_fixed_table")
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    log = result.stdout + result.stderr
    counts = job_counts(log)
    assert counts["import_transfer_sequence"] == 1 and "simulate_transfer_sequence" not in counts
    assert "wildcards: tseq=Bridge02" in log and "wildcards: tseq=Bridge01" not in log
    assert "Params have changed since last execution" in log
    # Thresholds from the library: its sequences and the calibration on all of them are part of Table VI's DAG.
    default = validate_config(merged())
    # Every learned family of the default loads its shipped file: no training route is simulated.
    assert counts["simulate_sequence"] == len(default.sequences)
    assert counts["calibration"] == len(default.descriptors)


def test_reference_odometry_carries_the_extrinsic(tmp_path):
    # MulRan's reference tracks the base: the odometry must be the LiDAR's poses, so that odo_* equals ref_*.
    scan_seconds = 0.06 + 0.1 * np.arange(8)
    write_mulran_sequence(tmp_path / "KAIST01", scan_seconds, 0.05 * np.arange(1, 21), scene_points(500, seed=3))
    odometry = reference_odometry(MulranReader(tmp_path / "KAIST01", EXTRINSIC, None, 0.03, 0.0))
    _, _, ref, odo = MulranReader(tmp_path / "KAIST01", EXTRINSIC, odometry, 0.03, 0.0).poses()
    np.testing.assert_allclose(poses_to_matrices(ref), base_pose(scan_seconds) @ EXTRINSIC, atol=1e-6)
    np.testing.assert_allclose(odo, ref, atol=1e-6)
