"""End to end on real-data input: the whole DAG from config/kitti.yaml on a generated KITTI-layout folder.

The folder holds three short sequences ray-cast (Open3D, a 16 x 256 LiDAR, a frame every 0.5 m)
in a hand-made scene: a room with a central block the routes circle 1.5 times (same-direction
revisits after one 33.7 m lap) and a few distinct objects. They are written as KITTI odometry
data: velodyne bins, times.txt, a hand-made calib.txt and camera-0 poses. Odometry is
KISS-ICP's, as in the template. The last scan of 02 is half-written, as a real recording's often is:
KISS-ICP and the import skip it, the console and the import log warn, the dataset table counts it.
"""

import re
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import yaml

from qcsa.config import LidarConfig
from qcsa.io.scans import points_from_range_image
from qcsa.io.trajectory import euler_pose_matrix
from qcsa.sim.lidar import RaycastLidar
from qcsa.sim.world import box_mesh
from tests.conftest import ROOT
from tests.test_io_kitti import write_kitti_sequence

pytestmark = pytest.mark.workflow

DATASET = "kitti_test"
#: Boxes (xmin, ymin, zmin, xmax, ymax, zmax), metres: floor, walls, the central block, distinct objects.
SCENE = np.array(
    [
        [-12, -9, -0.05, 12, 9, 0], [-12, -9, 0, 12, -8.8, 3], [-12, 8.8, 0, 12, 9, 3],
        [-12, -9, 0, -11.8, 9, 3], [11.8, -9, 0, 12, 9, 3],
        [-4, -2, 0, 4, 2, 2.2],
        [8, 5, 0, 9, 7, 1.5], [-10, -7, 0, -8, -6, 2.5], [-9, 4, 0, -8.5, 4.5, 3], [6, -8, 0, 9, -7, 1.0],
        [9.5, -2, 0, 11, 1, 2.0], [-2, 6, 0, 1, 7, 1.2], [-7, -1, 0, -6.5, -0.5, 1.8],
    ]
)  # fmt: skip
#: The routes' rounded rectangle around the block: half-extents and corner radius, metres.
LANE = (6.0, 3.5, 2.5)
#: Sequence -> (start along the lane m, length m, direction): 00 and 02 revisit places, 01 is a short training route.
ROUTES = {"00": (0.0, 52.0, 1), "01": (10.0, 20.0, 1), "02": (20.0, 52.0, -1)}
FRAME_SPACING_M = 0.5
SPEED_MPS = 1.0


def lane_poses(arc: np.ndarray) -> np.ndarray:
    """(N, 3) planar poses (x, y, yaw) at arc lengths along the counter-clockwise rounded rectangle LANE."""
    a, b, r = LANE
    straights = [2 * (b - r), 2 * (a - r), 2 * (b - r), 2 * (a - r)]  # right, top, left, bottom sides
    corner = 0.5 * np.pi * r
    period = sum(straights) + 4 * corner
    arc = np.mod(arc, period)
    poses = np.empty((len(arc), 3))
    starts = [(a, -b + r, 0.5 * np.pi), (a - r, b, np.pi), (-a, b - r, 1.5 * np.pi), (-a + r, -b, 0.0)]
    centres = [(a - r, b - r), (-a + r, b - r), (-a + r, -b + r), (a - r, -b + r)]
    offset = 0.0
    for side in range(4):
        x0, y0, heading = starts[side]
        on_straight = (arc >= offset) & (arc < offset + straights[side])
        d = arc[on_straight] - offset
        poses[on_straight] = np.column_stack(
            [x0 + d * np.cos(heading), y0 + d * np.sin(heading), np.full(len(d), heading)]
        )
        offset += straights[side]
        on_corner = (arc >= offset) & (arc < offset + corner)
        angle = heading - 0.5 * np.pi + (arc[on_corner] - offset) / r
        cx, cy = centres[side]
        poses[on_corner] = np.column_stack([cx + r * np.cos(angle), cy + r * np.sin(angle), angle + 0.5 * np.pi])
        offset += corner
    return poses


def write_kitti_dataset(root, default_config) -> dict[str, np.ndarray]:
    """Ray-cast every route of ROUTES into a KITTI layout under ``root``; returns the (N, 4, 4) LiDAR poses per
    sequence."""
    lidar_cfg = LidarConfig.model_validate({**default_config["simulation"]["lidar"], "beams": 16, "columns": 256})
    lidar = RaycastLidar(*box_mesh(SCENE), lidar_cfg)
    rng = np.random.default_rng(0)
    poses = {}
    for seq, (start_m, length_m, direction) in ROUTES.items():
        travelled = np.arange(0.0, length_m, FRAME_SPACING_M)
        planar = lane_poses(start_m + direction * travelled)
        if direction < 0:
            planar[:, 2] += np.pi
        scans = []
        for pose in planar:
            points = points_from_range_image(lidar.scan(pose, rng), lidar.elevation, lidar.azimuth)
            scans.append(np.column_stack([points, np.full(len(points), 0.5, np.float32)]))
        poses[seq] = np.stack(
            [euler_pose_matrix(x, y, lidar_cfg.mount_height_m, 0, 0, np.rad2deg(t)) for x, y, t in planar]
        )
        write_kitti_sequence(root, seq, poses[seq], scans, travelled / SPEED_MPS)
    return poses


def snakemake(workdir, overlay, *targets):
    command = [
        sys.executable, "-m", "snakemake", "-j2",
        "--snakefile", str(ROOT / "Snakefile"),
        "--directory", str(workdir),
        *targets,
        # Last: it takes several values. The test overlay, then the template, then the run's own paths.
        "--configfile", str(ROOT / "config" / "test.yaml"), str(ROOT / "config" / "kitti.yaml"), str(overlay),
    ]  # fmt: skip
    return subprocess.run(command, capture_output=True, text=True, timeout=2400)  # ~5 min on two free cores


@pytest.fixture(scope="module")
def kitti_dataset(tmp_path_factory):
    default_config = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    root = tmp_path_factory.mktemp("kitti") / "dataset"
    poses = write_kitti_dataset(root, default_config)
    last = sorted((root / "sequences" / "02" / "velodyne").glob("*.bin"))[-1]
    last.write_bytes(last.read_bytes()[:-10])  # not a whole number of 16-byte records
    return root, poses, default_config


def write_overlay(workdir, root, default_config):
    """The run's own overlay: dataset name, root and sequences of the generated folder."""
    overlay = workdir / "kitti_test.yaml"
    values = {
        "dataset": DATASET,
        "paper_tables_dir": f"results/{DATASET}/paper_tables",
        "source": {"root": str(root)},
        "sequences": ["00", "02"],
        "training_sequences": ["01"],
        # One family: this run checks the reader and the odometry, test_workflow every stage's families.
        "run_descriptors": ["scan_context_pp"],
        # One sweep point each: the sensitivity table's machinery runs, on the main operating point.
        "sweeps": {"delta": [default_config["qcsa"]["delta"]], "horizon": [default_config["qcsa"]["horizon"]]},
    }
    overlay.write_text(yaml.safe_dump(values))
    return overlay


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory, kitti_dataset):
    root, poses, default_config = kitti_dataset
    workdir = tmp_path_factory.mktemp("workflow_kitti")
    overlay = write_overlay(workdir, root, default_config)
    training = f"results/{DATASET}/sequences/01/keyframes.parquet"
    result = snakemake(workdir, overlay, "all", training)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return workdir, poses, result.stdout + result.stderr


def test_a_user_odometry_file_replaces_kiss_icp(tmp_path, kitti_dataset):
    root, _, default_config = kitti_dataset
    overlay = write_overlay(tmp_path, root, default_config)
    values = yaml.safe_load(overlay.read_text())
    # absolute: root not prefixed
    values["source"]["odometry"] = {"kind": "file", "file": str(tmp_path / "aloam" / "{seq}.tum")}
    overlay.write_text(yaml.safe_dump(values))
    target = f"results/{DATASET}/sequences/00/keyframes.parquet"
    missing = snakemake(tmp_path, overlay, "-n", target)
    assert missing.returncode != 0 and str(tmp_path / "aloam" / "00.tum") in missing.stdout + missing.stderr
    (tmp_path / "aloam").mkdir()
    (tmp_path / "aloam" / "00.tum").write_text("0 0 0 0 0 0 0 1\n")
    planned = snakemake(tmp_path, overlay, "-n", target)
    assert planned.returncode == 0, planned.stdout[-3000:] + planned.stderr[-3000:]
    assert "import_sequence" in planned.stdout and "kiss_icp_odometry" not in planned.stdout


def test_keyframes_carry_the_lidar_reference_poses(finished_run):
    workdir, poses, _ = finished_run
    for seq in ("00", "02", "01"):
        keyframes = pd.read_parquet(workdir / "results" / DATASET / "sequences" / seq / "keyframes.parquet")
        reference = poses[seq][keyframes["frame_id"].to_numpy()]
        np.testing.assert_allclose(keyframes[["ref_x", "ref_y", "ref_z"]].to_numpy(), reference[:, :3, 3], atol=1e-6)
        # KISS-ICP odometry starts where the reference starts and stays within a metre on these short routes.
        drift = np.hypot(keyframes["odo_x"] - keyframes["ref_x"], keyframes["odo_y"] - keyframes["ref_y"])
        assert drift.iloc[0] < 1e-9 and drift.max() < 1.0
    offsets = np.load(workdir / "results" / DATASET / "sequences" / "00" / "scans" / "offsets.npy")
    assert 1000 < np.diff(offsets).mean() < 16 * 256


def test_kiss_icp_ran_on_every_frame_with_a_log(finished_run):
    workdir, poses, _ = finished_run
    odometry = np.loadtxt(workdir / "results" / DATASET / "odometry" / "00.tum")
    assert len(odometry) == len(poses["00"])
    logs = workdir / "logs" / DATASET
    assert "kiss-icp" in (logs / "kiss_icp_odometry" / "00.log").read_text()
    assert re.search(r": \d+ scans, 0 dropped", (logs / "import_sequence" / "02.log").read_text())


def test_tables_cover_the_kitti_sequences(finished_run):
    workdir, _, _ = finished_run
    table = pd.read_csv(workdir / "results" / DATASET / "tables" / "dataset.csv", dtype={"seq": str})
    assert list(table["seq"][:2]) == ["00", "02"]
    assert (table["keyframes"][:2] >= 36).all() and (table["ref_loop_pairs"][:2] > 0).all()
    lib_sparse = pd.read_csv(workdir / "results" / DATASET / "tables" / "lib_sparse.csv")
    assert len(lib_sparse) > 0


def test_a_half_written_scan_is_skipped_with_a_warning_and_counted(finished_run):
    workdir, poses, console = finished_run
    scans = len(poses["02"])
    assert re.search(rf"WARNING import_sequence\[02\]: .*sequences/02: 1 of {scans} scans skipped", console)
    logs = workdir / "logs" / DATASET
    assert re.search(rf": {scans} scans, 0 dropped .*, 1 skipped", (logs / "import_sequence" / "02.log").read_text())
    assert "1 unreadable scan files skipped" in (logs / "kiss_icp_odometry" / "02.log").read_text()
    assert len(np.loadtxt(workdir / "results" / DATASET / "odometry" / "02.tum")) == scans - 1
    table = pd.read_csv(workdir / "results" / DATASET / "tables" / "dataset.csv", dtype={"seq": str})
    assert table["skipped_scans"].tolist() == [0, 1, 1]  # 00, 02, All
    assert "Skipped scans" in (workdir / "results" / DATASET / "paper_tables" / "dataset.tex").read_text()
