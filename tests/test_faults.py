"""Bad input and faults (issue 17): each one fails early with one message naming the culprit, and leaves
nothing stale or partial behind."""

import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest
import yaml

from qcsa.config import ConfigError, KeyframeConfig, validate_config
from qcsa.descriptors import Descriptor
from qcsa.descriptors.base import require_finite
from qcsa.descriptors.registry import build_descriptor, plugin_module
from qcsa.gate.cache import run_gate
from qcsa.io.errors import SequenceFormatError
from qcsa.io.files import REBUILD_HINT
from qcsa.io.kitti import KittiReader
from qcsa.io.registry import source_manifest
from qcsa.io.sources import import_real_sequence, parse_source
from qcsa.io.trajectory import Trajectory, matrices_to_poses
from qcsa.provenance import module_provenance
from qcsa.scores.storage import ScoreFile, ScoreFormatError
from qcsa.sim.generate import simulate_sequence
from tests.conftest import ROOT
from tests.test_gate import ListScans, gate_config, library_scene, scan_at
from tests.test_io_kitti import circle_poses, scene_points, sensor_scans, template_config, write_kitti_sequence
from tests.test_sim_generate import KEYFRAMES
from tests.test_sim_world import tiny_simulation


class NanAtScanTwo(Descriptor):
    """A plugin whose compute() is broken for one scan: NaN from the third scan on, finite before."""

    def __init__(self):
        self.calls = 0

    def compute(self, points: np.ndarray) -> np.ndarray:
        self.calls += 1
        return np.full(4, np.nan if self.calls == 3 else float(len(points)), np.float32)

    def distances(self, queries: np.ndarray, database: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        scores = np.abs(queries[:, None, :] - database[None, :, :]).sum(axis=2)
        return scores.astype(np.float32), np.full(scores.shape, np.nan)


# ----------------------------------------------------------------------------- item 2: NaN descriptors


def test_a_plugin_returning_nan_is_rejected_naming_family_sequence_and_scan():
    descriptor = build_descriptor("tests.test_faults:NanAtScanTwo", {})
    stacked, _ = descriptor.compute_all(np.ones((k + 1, 3)) for k in range(5))
    with pytest.raises(ValueError, match=r"descriptor 'mine', sequence 'lib03'.* 1 of 5 scans, first at scan index 2"):
        require_finite(stacked, "mine", "lib03")
    finite = stacked[[0, 1, 3, 4]]
    assert require_finite(finite, "mine", "lib03") is not None
    # Integer descriptors (binary codes) have no NaN to check.
    assert require_finite(np.zeros((3, 2), np.uint8), "iris", "lib01").dtype == np.uint8


def test_a_plugin_module_is_part_of_the_extraction_provenance(tmp_path, monkeypatch):
    assert plugin_module("scan_context_pp") is None  # a built-in: covered by the qcsa code hash
    assert plugin_module("mydesc.ranges:RangeHistogram") == "mydesc.ranges"
    module = tmp_path / "faults_plugin.py"
    module.write_text("VALUE = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    before = module_provenance("faults_plugin")
    assert module_provenance("faults_plugin") == before
    module.write_text("VALUE = 2\n")  # the fix of a broken compute()
    assert module_provenance("faults_plugin") != before
    with pytest.raises(ModuleNotFoundError, match="no module named 'no_such_plugin_module'"):
        module_provenance("no_such_plugin_module")


# ----------------------------------------------------------------------------- item 3: short simulated routes


def test_a_simulated_route_too_short_for_the_horizon_fails_before_writing(tmp_path):
    sim = tiny_simulation()
    out = tmp_path / "a"
    with pytest.raises(
        SequenceFormatError,
        match=r"simulated sequence a: \d+ keyframes, too short for the segment "
        r"horizon \(at least 10000 = retrieval.exclusion_frames \+ the largest horizon\[1\]",
    ):
        simulate_sequence(sim, KEYFRAMES, "a", sim.world.seed, out, min_keyframes=10_000, progress=False)
    assert not out.exists()


# ----------------------------------------------------------------------------- item 4: raw files are inputs


@pytest.fixture()
def kitti_root(tmp_path):
    root = tmp_path / "dataset"
    poses = circle_poses(12)
    for seq in ("00", "01"):
        write_kitti_sequence(root, seq, poses, sensor_scans(poses, scene_points(500)), np.arange(12) * 0.1)
    return root


def test_the_source_manifest_changes_with_every_raw_file(kitti_root, default_config):
    source = parse_source(
        validate_config(template_config("kitti.yaml", default_config, kitti_root)).model_dump()["source"]
    )
    before = source_manifest(source, "01")
    assert source_manifest(source, "01") == before
    assert source_manifest(source, "00") != before
    for name in (
        "poses/01.txt",
        "sequences/01/times.txt",
        "sequences/01/calib.txt",
        "sequences/01/velodyne/000007.bin",
    ):
        path = kitti_root / name
        data = path.read_bytes()
        path.write_bytes(data + b"\n" if path.suffix == ".txt" else data[:-16])
        assert source_manifest(source, "01") != before, name
        path.write_bytes(data)


def _snakemake(workdir, overlay, *args):
    command = [
        sys.executable, "-m", "snakemake", "--cores", "1", "--nolock",
        "--snakefile", str(ROOT / "Snakefile"),
        "--directory", str(workdir),
        *args,
        "--configfile", str(ROOT / "config" / "test.yaml"), str(ROOT / "config" / "kitti.yaml"), str(overlay),
    ]  # fmt: skip
    return subprocess.run(command, capture_output=True, text=True, timeout=600)


def test_editing_a_raw_file_plans_the_import_again(kitti_root, tmp_path):
    workdir = tmp_path / "work"
    workdir.mkdir()
    overlay = workdir / "overlay.yaml"
    overlay.write_text(yaml.safe_dump({
        "dataset": "faults_kitti",
        "paper_tables_dir": "results/faults_kitti/paper_tables",
        "source": {"root": str(kitti_root), "odometry": {"kind": "file", "file": "poses/{seq}.txt", "format": "kitti"}},
        "sequences": ["00"],
        "training_sequences": ["01"],
    }))  # fmt: skip
    target = "results/faults_kitti/sequences/01/keyframes.parquet"
    first = _snakemake(workdir, overlay, target)
    assert first.returncode == 0, first.stderr[-3000:]
    unchanged = _snakemake(workdir, overlay, "-n", target)
    assert unchanged.returncode == 0 and "import_sequence" not in unchanged.stdout + unchanged.stderr
    # The pose file is the odometry here, an input already; the calibration is read by the import only.
    calib = kitti_root / "sequences" / "01" / "calib.txt"
    calib.write_text(calib.read_text() + "\n")  # the same calibration, an edited file
    edited = _snakemake(workdir, overlay, "-n", target)
    output = edited.stdout + edited.stderr
    assert edited.returncode == 0, output[-3000:]
    assert "import_sequence" in output and "Params have changed since last execution" in output, output[-3000:]


def test_a_truncated_scan_that_is_not_a_keyframe_stops_the_import_naming_the_file(kitti_root, tmp_path):
    # Keyframes of this circle at 5 m / 90 deg are frames 0, 3, 6, 9 (tests/test_io_kitti.py): frame 4 is
    # never read by the import, and the import must still refuse the stream.
    poses = circle_poses(12)
    odometry = Trajectory(kitti_root / "poses" / "00.txt", np.arange(12) * 0.1, matrices_to_poses(poses))
    scan = kitti_root / "sequences" / "00" / "velodyne" / "000004.bin"
    scan.write_bytes(scan.read_bytes()[:-3])
    keyframes = KeyframeConfig(min_translation_m=5.0, min_rotation_deg=90.0)
    with pytest.raises(SequenceFormatError, match="000004.bin: .* not a multiple of the 16-byte point record"):
        import_real_sequence(KittiReader(kitti_root, "00", odometry, 0.01, 0.0), tmp_path / "seq", keyframes, 4)
    assert not (tmp_path / "seq").exists()


# ----------------------------------------------------------------------------- item 8: Ctrl-C


def test_a_run_interrupted_by_ctrl_c_resumes_with_the_same_command(tmp_path):
    """SIGINT leaves the running job's outputs flagged incomplete; the default profile's rerun-incomplete makes
    the same command start that job over instead of refusing (run from the repository root, as a user does)."""
    overlay = tmp_path / "overlay.yaml"
    overlay.write_text(yaml.safe_dump({"dataset": "faults_sigint", "paper_tables_dir": "results/faults_sigint/t"}))
    target = "results/faults_sigint/sequences/t02/keyframes.parquet"
    command = [
        sys.executable, "-m", "snakemake", "--cores", "1", "--directory", str(tmp_path), target,
        "--configfile", str(ROOT / "config" / "test.yaml"), str(overlay),
    ]  # fmt: skip
    # SIGINT back to its default in the child: a test run started in the background (`pytest &`) inherits it
    # ignored, and Snakemake would then never see the interrupt.
    first = subprocess.Popen(
        command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    # Interrupt once the job's script runs (its log exists): Snakemake has flagged its outputs in
    # .snakemake/incomplete/ by then.
    job_log = tmp_path / "logs" / "faults_sigint" / "simulate_sequence" / "t02.log"
    deadline = time.monotonic() + 120
    while first.poll() is None and time.monotonic() < deadline and not job_log.is_file():
        time.sleep(0.01)
    assert any((tmp_path / ".snakemake" / "incomplete").iterdir())
    first.send_signal(signal.SIGINT)
    interrupted = first.communicate(timeout=120)[0]
    assert first.returncode != 0, interrupted[-2000:]
    resumed = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=600)
    output = resumed.stdout + resumed.stderr
    assert resumed.returncode == 0 and "simulate_sequence" in output, output[-3000:]
    assert (tmp_path / target).is_file()


# ----------------------------------------------------------------------------- item 6: source.root


def test_a_missing_or_absent_source_root_names_source_root_and_the_template(default_config, tmp_path):
    config = template_config("kitti.yaml", default_config, tmp_path / "nowhere")
    with pytest.raises(ConfigError, match=r"config key 'source.root': .*no such dataset folder.*see config/kitti.yaml"):
        validate_config(config)
    del config["source"]["root"]
    with pytest.raises(ConfigError, match=r"'source.root': missing \(every key of config/kitti.yaml is required\)$"):
        validate_config(config)
    config = template_config("snulib.yaml", default_config, tmp_path)
    config["source"]["topic"] = ""
    with pytest.raises(ConfigError, match=r"config key 'source.topic': .*see config/snulib.yaml"):
        validate_config(config)


# ----------------------------------------------------------------------------- item 7: truncated files


def test_a_truncated_score_file_names_the_file_and_what_to_do(tmp_path):
    scores = np.full((3, 3), np.nan, np.float32)
    scores[2, 0] = 0.5
    score_file = ScoreFile.from_matrix("sc", "lib01", "lib01", 2, scores, np.zeros_like(scores), 1)
    path = tmp_path / "lib01.npz"
    score_file.save(path)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ScoreFormatError) as raised:
        ScoreFile.load(path)
    message = str(raised.value)
    assert message.startswith(f"{path}: not a readable .npz file") and message.endswith(REBUILD_HINT)
    assert "\n" not in message


def test_an_unreadable_gate_cache_is_discarded_and_its_pairs_registered_again(tmp_path, caplog):
    config = gate_config("small_gicp")
    world = library_scene()
    scans = ListScans([scan_at(world, np.array([8.0 + 0.2 * k, 0.05 * k, 0.1 * k]), k) for k in range(3)])
    pairs, yaws = np.array([[1, 0], [2, 0]]), np.zeros(2)
    cache = tmp_path / "gate_cache" / "sc" / "lib01" / "key.parquet"
    fresh = run_gate(cache, scans, pairs, yaws, config, progress=False)
    data = cache.read_bytes()
    cache.write_bytes(data[: len(data) // 2])  # a copy cut short, a full disk
    scans.loads[:] = 0
    with caplog.at_level("WARNING", logger="qcsa.gate.cache"):
        again = run_gate(cache, scans, pairs, yaws, config, progress=False)
    assert f"discarding the unreadable gate cache {cache}" in caplog.text
    assert again.n_registered == 2 and again.n_reused == 0 and scans.loads.tolist() == [1, 1, 1]
    columns = [c for c in again.table.columns if c != "runtime_ms"]
    pd.testing.assert_frame_equal(again.table[columns], fresh.table[columns])
    assert cache.read_bytes() != data[: len(data) // 2]  # the cache was rewritten whole


def test_a_config_error_prints_one_message_without_traceback_lines(tmp_path):
    command = [
        sys.executable, "-m", "snakemake", "-n", "--nolock", "--snakefile", str(ROOT / "Snakefile"),
        "--directory", str(tmp_path), "--config", "qcsa={delta: 2}",
    ]  # fmt: skip
    result = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert result.returncode == 1
    assert "config key 'qcsa.delta': Input should be less than 1 (got '2')" in result.stderr
    assert 'File "' not in result.stderr and "Traceback" not in result.stderr


@pytest.mark.parametrize("fault", ["file_in_the_way", "read_only"])
def test_an_unusable_gate_cache_folder_is_named_and_the_gate_runs_without_it(tmp_path, monkeypatch, fault):
    import builtins

    config = gate_config("small_gicp")
    world = library_scene()
    scans = ListScans([scan_at(world, np.array([8.0 + 0.2 * k, 0.05 * k, 0.1 * k]), k) for k in range(3)])
    pairs, yaws = np.array([[1, 0], [2, 0]]), np.zeros(2)
    fresh = run_gate(None, scans, pairs, yaws, config, progress=False)
    cache = tmp_path / "gate_cache" / "sc" / "lib01" / "key.parquet"
    if fault == "file_in_the_way":  # gate.cache_dir names a file
        (tmp_path / "gate_cache").write_text("not a folder")
    else:  # a read-only mount (root ignores permission bits, so open() says it)
        real_open = builtins.open

        def read_only(file, mode="r", *args, **kwargs):
            if str(file).startswith(str(tmp_path)) and any(m in mode for m in "wax+"):
                raise OSError(30, "Read-only file system", str(file))
            return real_open(file, mode, *args, **kwargs)

        monkeypatch.setattr(builtins, "open", read_only)
        cache.parent.mkdir(parents=True)
    run = run_gate(cache, scans, pairs, yaws, config, progress=False)
    assert run.cache_problem.startswith(f"gate.cache_dir: cannot keep registrations in {cache.parent} (")
    assert run.cache_problem.endswith("registered without the cache (same results, nothing kept for later runs)")
    columns = [c for c in run.table.columns if c != "runtime_ms"]
    pd.testing.assert_frame_equal(run.table[columns], fresh.table[columns])
    assert run_gate(None, scans, pairs, yaws, config, progress=False).cache_problem is None


def test_kiss_icp_odometry_checks_the_reference_before_the_scans(tmp_path):
    from qcsa.io.mulran import MulranReader
    from qcsa.io.stream import kiss_icp_trajectory
    from tests.test_io_mulran import EXTRINSIC, write_mulran_sequence

    write_mulran_sequence(tmp_path / "KAIST01", 0.013 + 0.1 * np.arange(10), 0.05 * np.arange(1, 21),
                          scene_points(500, seed=3))  # fmt: skip
    (tmp_path / "KAIST01" / "global_pose.csv").unlink()  # the import needs it, KISS-ICP does not

    class CountingReader(MulranReader):
        loaded = 0

        def raw_scans(self, indices):
            CountingReader.loaded += len(indices)
            return super().raw_scans(indices)

    reader = CountingReader(tmp_path / "KAIST01", EXTRINSIC, None, 0.01, 0.0)
    with pytest.raises(SequenceFormatError, match=r"KAIST01/global_pose\.csv: file not found"):
        kiss_icp_trajectory(reader, 0.5, 50.0, 0.1, 1)  # on a real sequence: hours of odometry, then this error
    assert CountingReader.loaded == 0
