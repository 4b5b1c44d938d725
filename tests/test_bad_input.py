"""Bad input found by the fault campaign of issue 35, stopped before any job with one line naming the culprit
(Snakemake dry runs on config/test.yaml in a scratch directory), and the checkpoint-card checks behind them."""

import json
import os
import subprocess
import sys

import pytest
import torch

from qcsa.descriptors.learned.checkpoints import WeightsError, card_mismatch, load_strict, read_card
from tests.conftest import ROOT


def dry_run(workdir, *args, test_overlay=True):
    """``snakemake -n`` in ``workdir`` (config/test.yaml first unless ``test_overlay`` is False)."""
    overlay = ["--configfile", str(ROOT / "config" / "test.yaml")] if test_overlay else []
    command = [sys.executable, "-m", "snakemake", "-n", "-j1", "--nolock", "--snakefile", str(ROOT / "Snakefile"),
               "--directory", str(workdir), *overlay, *args]  # fmt: skip
    return subprocess.run(command, capture_output=True, text=True, timeout=300, env=dict(os.environ))


def only_message(result) -> str:
    """The last stderr line of a run that stopped before any job, with no traceback."""
    assert result.returncode == 1, result.stdout[-2000:] + result.stderr[-2000:]
    assert "Traceback" not in result.stderr and 'File "' not in result.stderr, result.stderr[-3000:]
    return result.stderr.strip().splitlines()[-1]


@pytest.mark.workflow
def test_an_unknown_robust_policy_stops_naming_the_key(tmp_path):
    result = dry_run(tmp_path, "--config", "robust_backends={policies: [qcsa, top2]}", "--", "robust_backends_table")
    message = only_message(result)
    assert message.startswith("config key 'robust_backends.policies': no factor policy 'top2' (one of [")
    assert "'qcsa_gate_off'" in message and "'seqslam'" in message


@pytest.mark.workflow
def test_another_dataset_writes_its_latex_tables_under_its_results_unless_named(tmp_path):
    planned = dry_run(tmp_path, "--config", "dataset=mydata", "--", "all", test_overlay=False)
    assert planned.returncode == 0, planned.stderr[-2000:]
    tex = {word.rstrip(",") for word in planned.stdout.split() if word.endswith((".tex", ".tex,"))}
    assert "results/mydata/paper_tables/dataset.tex" in tex and len(tex) >= 10
    assert all(path.startswith("results/mydata/paper_tables/") for path in tex), sorted(tex)
    named = dry_run(tmp_path, "--config", "dataset=mydata", "paper_tables_dir=elsewhere", "--", "all",
                    test_overlay=False)  # fmt: skip
    assert "elsewhere/dataset.tex" in named.stdout, named.stderr[-2000:]


@pytest.fixture()
def released_file(tmp_path):
    """A small checkpoint of a linear layer and its sha256."""
    torch.save({"state_dict": torch.nn.Linear(3, 2).state_dict()}, tmp_path / "net.pt")
    import hashlib

    return tmp_path / "net.pt", hashlib.sha256((tmp_path / "net.pt").read_bytes()).hexdigest()


def test_a_truncated_card_is_named_and_a_card_of_another_file_captions_it_modified(released_file):
    path, digest = released_file
    card = path.with_suffix(".json")
    card.write_text(json.dumps({"file": {"sha256": digest}, "data": {"training": ["w1"]}, "steps": 4,
                                "best_step": 2, "best_recall_at_1": 0.5}, indent=2))  # fmt: skip
    assert read_card(path)["steps"] == 4 and card_mismatch(path, digest) is None
    assert load_strict(torch.nn.Linear(3, 2), path).text.startswith("shipped net.pt, trained on w1")
    card.write_text(card.read_text().replace(digest, "0" * 64))
    assert card_mismatch(path, digest) == "its card net.json is for sha256 000000000000"
    origin = load_strict(torch.nn.Linear(3, 2), path)
    assert origin.text == f"modified net.pt (sha256 {digest[:12]}; its card net.json is for sha256 000000000000)"
    card.write_text(card.read_text()[:40])
    with pytest.raises(WeightsError, match=r"net\.json: not a readable weights card \(.*line") as error:
        read_card(path)
    assert "\n" not in str(error.value)


def test_random_bytes_as_a_checkpoint_never_advise_unpickling(tmp_path):
    (tmp_path / "junk.pt").write_bytes(bytes(range(256)) * 8)
    with pytest.raises(WeightsError, match=r"junk\.pt: not a readable torch checkpoint") as error:
        load_strict(torch.nn.Linear(3, 2), tmp_path / "junk.pt")
    assert "weights_only" not in str(error.value) and "False" not in str(error.value)
    assert "\n" not in str(error.value)


@pytest.mark.workflow
def test_a_truncated_card_of_a_configured_checkpoint_stops_before_any_job(tmp_path, released_file):
    path, digest = released_file
    path.with_suffix(".json").write_text('{"file": {"sha256": "' + digest[:20])
    weights = f"descriptors={{minkloc3d_v2: {{params: {{weights: {path}}}}}}}"
    target = "results/library_test/descriptors/minkloc3d_v2/t01.npy"
    message = only_message(dry_run(tmp_path / "work", "--config", weights, "--", target))
    assert message.startswith(f"{path.with_suffix('.json')}: not a readable weights card")
    path.with_suffix(".json").write_text(json.dumps({"file": {"sha256": "f" * 64}}))
    warned = dry_run(tmp_path / "work", "--config", weights, "--", target)
    assert warned.returncode == 0, warned.stderr[-2000:]
    assert f"warning: {path}: its card net.json is for sha256 ffffffffffff, not this file's" in warned.stderr


def make(*args):
    return subprocess.run(["make", "-o", ".venv/.installed", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)  # fmt: skip


def test_make_report_takes_the_dataset_of_the_merged_config():
    planned = make("-n", "report", "SNAKEMAKE_ARGS=--configfile config/test.yaml")
    assert planned.returncode == 0, planned.stderr
    assert "--configfile config/test.yaml --report results/library_test/report.html all" in planned.stdout
    overridden = make("-n", "report", "SNAKEMAKE_ARGS=--configfile config/test.yaml --config dataset=other")
    assert "--report results/other/report.html all" in overridden.stdout


def test_make_report_before_a_finished_run_says_to_run_all_first():
    result = make("report", "SNAKEMAKE_ARGS=--config dataset=no_run_here")
    assert result.returncode != 0 and "Building DAG" not in result.stdout + result.stderr
    assert "make report: results/no_run_here/ holds no finished run; run 'make all'" in result.stderr


@pytest.mark.workflow
@pytest.mark.parametrize("kind", ["scores", "descriptors", "keyframes"])
def test_a_truncated_file_a_resource_function_reads_stops_the_start_naming_it(tmp_path, kind):
    import numpy as np

    from qcsa.io.files import REBUILD_HINT
    from qcsa.scores.storage import ScoreFile

    results = tmp_path / "results" / "library_test"
    path = {"scores": results / "scores/scan_context_pp/t01.npz",
            "descriptors": results / "descriptors/scan_context_pp/t01.npy",
            "keyframes": results / "sequences/t02/keyframes.parquet"}[kind]  # fmt: skip
    path.parent.mkdir(parents=True)
    if kind == "scores":
        scores = np.full((30, 30), 0.5, np.float32)
        ScoreFile.from_matrix("scan_context_pp", "t01", "t01", 2, scores, np.zeros_like(scores), 3).save(path)
    elif kind == "descriptors":
        np.save(path, np.zeros((300, 64), np.float32))
    else:
        import pandas as pd

        pd.DataFrame({"k": np.arange(100)}).to_parquet(path)
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])  # an interrupted copy
    message = only_message(dry_run(tmp_path, "--", "all"))
    relative = path.relative_to(tmp_path)
    assert message.startswith(f"{relative}: not a readable file (") and message.endswith(REBUILD_HINT)


@pytest.mark.workflow
def test_a_simulated_transfer_route_too_short_for_a_segment_stops_naming_its_key(tmp_path):
    result = dry_run(tmp_path, "--config", "transfer={routes: {bridge01: {length_m: 3.0}}}", "--", "helipr_fixed_table")
    assert only_message(result) == (
        "config key 'transfer.routes.bridge01.length_m': 3 m, too short for one transfer segment (11 keyframes every "
        "1 m = (qcsa.horizon[1] - 1) x the step of transfer.evaluation.segment_steps + 1)"
    )


def import_bridge01(tmp_path, stamps_kept: int) -> tuple[subprocess.CompletedProcess, str]:
    """Snakemake's import of a generated HeLiPR Bridge01 (40 m, a scan every 0.1-0.3 m) whose ground truth keeps
    only its first ``stamps_kept`` stamps; (the run, the target keyframes file)."""
    import yaml

    from tests.test_transfer_helipr import DATASET, HELIPR, root_overlay, write_bridges

    write_bridges(tmp_path / "helipr")
    truth = tmp_path / "helipr" / "Bridge01" / "LiDAR_GT" / "global_Ouster_gt.txt"
    lines = truth.read_text().splitlines()
    truth.write_text("\n".join([line for line in lines if line.startswith("#")] + [
        line for line in lines if not line.startswith("#")][:stamps_kept]) + "\n")  # fmt: skip
    overlay = tmp_path / "overlay.yaml"
    pairs = [["Bridge01", "Bridge02"], ["Bridge02", "Bridge01"]]
    sequences = ["Bridge01", "Bridge02"]
    overlay.write_text(yaml.safe_dump(root_overlay(tmp_path / "helipr", sequences=sequences, pairs=pairs)))
    target = f"results/{DATASET}/transfer/sequences/Bridge01/keyframes.parquet"
    command = [sys.executable, "-m", "snakemake", "-j1", "--snakefile", str(ROOT / "Snakefile"), "--directory",
               str(tmp_path / "work"), "--configfile", str(HELIPR), str(overlay), "--", target]  # fmt: skip
    return subprocess.run(command, capture_output=True, text=True, timeout=600), target


@pytest.mark.workflow
def test_a_recorded_transfer_sequence_too_short_for_a_segment_stops_its_import_before_writing(tmp_path):
    from tests.test_transfer_helipr import DATASET

    result, target = import_bridge01(tmp_path, 4)  # ground truth of 4 stamps
    assert result.returncode == 1
    log = (tmp_path / "work" / "logs" / DATASET / "import_transfer_sequence" / "Bridge01.log").read_text()
    assert "scans outside the reference time range dropped): 1 keyframes every 1 m, too short for one transfer " \
        "segment (at least 11 = " in log, log[-2000:]  # fmt: skip
    assert not (tmp_path / "work" / target).parent.exists() or not any((tmp_path / "work" / target).parent.iterdir())


def test_a_transfer_segment_steps_keyframes_or_query_anchors():
    from qcsa.config import AnchorConfig
    from qcsa.transfer.anchors import minimum_transfer_keyframes

    anchors = AnchorConfig(trajectory_spacing_m=1.0, query_spacing_m=10.0, database_spacing_m=5.0,
                           positive_max_m=7.5, hard_negative_min_m=20.0)  # fmt: skip
    assert minimum_transfer_keyframes(11, "keyframes", anchors) == 11
    assert minimum_transfer_keyframes(11, "anchors", anchors) == 101  # ten 10 m steps along the query anchors


def test_the_range_image_writer_reserves_its_disk_space_before_mapping(tmp_path, monkeypatch):
    import errno

    import numpy as np

    from qcsa.io.scans import RangeImageWriter

    elevation, azimuth = np.linspace(-0.3, 0.3, 32), np.linspace(-np.pi, np.pi, 512, endpoint=False)
    writer = RangeImageWriter(tmp_path / "a", 64, elevation, azimuth)  # 2 MB of uint16 ranges
    stat = (tmp_path / "a" / "ranges.npy").stat()
    assert stat.st_blocks * 512 >= stat.st_size > 64 * 32 * 512 * 2  # allocated, not a sparse file
    writer.close()

    def full_disk(fd, offset, length):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr("os.posix_fallocate", full_disk)
    with pytest.raises(OSError, match=r"b/ranges\.npy: cannot reserve 2\.1 MB for the scans \(No space") as error:
        RangeImageWriter(tmp_path / "b", 64, elevation, azimuth)
    assert error.value.errno == errno.ENOSPC


def test_a_runtime_sequence_that_is_not_evaluated_is_a_config_error(default_config):
    from qcsa.config import ConfigError, validate_config

    default_config["runtime"]["sequence"] = "t09"
    with pytest.raises(ConfigError, match=r"runtime\.sequence 't09' is not an evaluation sequence \(\['lib01'"):
        validate_config(default_config)
    default_config["runtime"]["sequence"] = default_config["sequences"][-1]
    validate_config(default_config)


@pytest.mark.workflow
def test_config_transfer_null_on_the_command_line_skips_table_vi(tmp_path):
    result = dry_run(tmp_path, "--config", "transfer=null", "--", "all")
    assert result.returncode == 0, result.stderr[-2000:]
    assert "claims_table" in result.stdout
    assert not any(rule in result.stdout for rule in ("helipr_fixed_table", "transfer_anchors", "transfer_scores"))


def test_a_failed_checkpoint_write_names_the_file_and_leaves_nothing(tmp_path, monkeypatch):
    from qcsa.descriptors.learned.checkpoints import save_torch, save_trained

    network = torch.nn.Linear(3, 2)
    torch.save({"state_dict": network.state_dict(), "qcsa_training": {"steps": 1}}, tmp_path / "direct.pt")
    save_trained(network, tmp_path / "out" / "direct.pt", {"steps": 1})  # the same bytes as torch.save to the path
    assert (tmp_path / "out" / "direct.pt").read_bytes() == (tmp_path / "direct.pt").read_bytes()

    def full_disk(value, target):
        open(target, "wb").write(b"partial")
        raise RuntimeError("[enforce fail at inline_container.cc:672] . unexpected pos 832 vs 726")

    monkeypatch.setattr(torch, "save", full_disk)
    with pytest.raises(OSError, match=r"cannot write .*model\.pt \([0-9.]+ MB free on its device; \[enforce fail"):
        save_trained(network, tmp_path / "full" / "model.pt", {"steps": 1})
    assert list((tmp_path / "full").iterdir()) == []
    with pytest.raises(OSError, match=r"shipped\.pt"):
        save_torch({}, tmp_path / "full" / "shipped.pt")


@pytest.mark.workflow
def test_scans_outside_the_ground_truth_are_a_console_warning_of_the_transfer_import(tmp_path):
    result, target = import_bridge01(tmp_path, 100)  # about half of the drive's scans
    assert result.returncode == 0, result.stderr[-3000:]
    warning = next(line for line in result.stderr.splitlines() if line.startswith("WARNING import_transfer_sequence"))
    assert warning.startswith("WARNING import_transfer_sequence[Bridge01]: ") and warning.endswith(
        " scans outside the reference time range dropped")
    assert int(warning.split(": ")[-1].split()[0]) > 50


def test_the_dataset_table_counts_scans_dropped_outside_the_reference(tmp_path, default_config):
    import pandas as pd

    from qcsa.config import AliasingConfig
    from qcsa.io.files import write_parquet
    from qcsa.report.dataset import DATASET_COLUMNS, dataset_caption, dataset_columns, dataset_summary, dropped_scans
    from qcsa.report.tables import write_table

    write_parquet(pd.DataFrame({"k": [0, 1]}), tmp_path / "real.parquet", {"import": {"dropped": 41, "skipped": 0}})
    write_parquet(pd.DataFrame({"k": [0, 1]}), tmp_path / "simulated.parquet")
    counts = [dropped_scans(tmp_path / "real.parquet"), dropped_scans(tmp_path / "simulated.parquet")]
    assert counts == [41, 0]
    rows = pd.DataFrame([
        {"seq": f"{i:02d}", "keyframes": 40, "length_m": 30.0, "duration_s": 30.0, "ref_loop_pairs": 5,
         "ref_segments": 1, "pos_cluster_pairs": 4, "odom_ate_m": 0.5, "odom_max_error_m": 1.0,
         "revisit_queries": 10, "alias_rate": 0.1, "recall_at_1": 0.8, "skipped_scans": 0, "dropped_scans": n}
        for i, n in enumerate(counts)
    ])  # fmt: skip
    summary = dataset_summary(rows)
    columns = dataset_columns(rows)
    assert [c.key for c in columns][:3] == ["seq", "keyframes", "dropped_scans"] and len(columns) == 12
    aliasing = AliasingConfig.model_validate(default_config["aliasing"])
    write_table(rows, columns, tmp_path / "t.tex", tmp_path / "t.csv", dataset_caption("x", aliasing, False, True),
                "tab:dataset", summary)  # fmt: skip
    assert pd.read_csv(tmp_path / "t.csv")["dropped_scans"].tolist() == [41, 0, 41]
    text = (tmp_path / "t.tex").read_text()
    assert "Dropped scans" in text and "Skipped" not in text and "time range of the reference" in text
    assert dataset_columns(rows.assign(dropped_scans=0)) == DATASET_COLUMNS


def test_a_full_disk_while_writing_point_cloud_scans_names_the_file_and_leaves_none(tmp_path, monkeypatch):
    import errno

    import numpy as np

    from qcsa.io.scans import PointCloudWriter

    writer = PointCloudWriter(tmp_path / "scans")
    writer.append(np.zeros((10, 3)))

    def full_disk(target, array):
        target.write(b"\x93NUMPY partial")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(np, "save", full_disk)
    with pytest.raises(OSError, match=r"no space left on the device writing .*scans/points\.npy"):
        writer.close()
    assert list((tmp_path / "scans").iterdir()) == []


@pytest.mark.workflow
def test_the_worlds_study_names_the_overrides_its_worlds_ignore(tmp_path):
    warned = dry_run(tmp_path, "--config", "qcsa={delta: 0.25}", "gate={fitness_min: 0.6}", "--", "claims_worlds",
                     test_overlay=False)  # fmt: skip
    assert warned.returncode == 0, warned.stderr[-2000:]
    assert warned.stderr.count("warning: the study worlds run config/config.yaml with their config/world_<name>.yaml "
                               "only: this run's settings of gate, qcsa (--configfile, --config) apply to the "
                               "default block alone") == 1  # fmt: skip
    quiet = dry_run(tmp_path, "--", "claims_worlds", test_overlay=False)
    assert quiet.returncode == 0 and "warning: the study worlds" not in quiet.stderr
    unrelated = dry_run(tmp_path, "--config", "qcsa={delta: 0.25}", "--", "all", test_overlay=False)
    assert unrelated.returncode == 0 and "warning: the study worlds" not in unrelated.stderr


# ----------------------------------------------------------------------------- second campaign (docs/fault_campaign.md)


def test_a_card_of_this_file_lacking_a_caption_key_is_named(released_file):
    path, digest = released_file
    card = {"file": {"sha256": digest}, "data": {"training": ["w1"]}, "steps": 4, "best_recall_at_1": 0.5}
    path.with_suffix(".json").write_text(json.dumps(card))  # no best_step: the caption reads it
    with pytest.raises(WeightsError, match=r"net\.json: .*'best_step'") as error:
        card_mismatch(path, digest)  # the Snakemake start's check
    assert "\n" not in str(error.value)
    with pytest.raises(WeightsError, match=r"net\.json: .*'best_step'"):
        load_strict(torch.nn.Linear(3, 2), path)


def test_a_json_beside_a_checkpoint_that_is_no_weights_card_is_named(released_file):
    path, digest = released_file
    path.with_suffix(".json").write_text(json.dumps({"name": "net", "lr": 0.001}))
    with pytest.raises(WeightsError, match=r"net\.json: not a weights card \(no file\.sha256"):
        card_mismatch(path, digest)


def test_a_checkpoint_that_is_no_torch_file_stops_the_start_naming_it(tmp_path, released_file):
    from qcsa.pipeline.startup import weights_warnings

    path, _ = released_file
    assert weights_warnings([str(path)]) == []
    (tmp_path / "junk.pt").write_bytes(bytes(range(256)) * 8)
    (tmp_path / "cut.pt").write_bytes(path.read_bytes()[: path.stat().st_size // 2])  # an interrupted download
    for name in ("junk.pt", "cut.pt"):
        with pytest.raises(WeightsError, match=rf"{name}: not a torch checkpoint \("):
            weights_warnings([str(tmp_path / name)])


@pytest.mark.parametrize("cut", ["mid_line", "empty", "ragged"])
def test_a_truncated_table_csv_is_named_not_read_as_fewer_rows(tmp_path, cut):
    import pandas as pd

    from qcsa.io.errors import QcsaFormatError
    from qcsa.report.claims import read_table_csvs

    table = pd.DataFrame({"descriptor": ["sc", "Aggregate"], "policy": ["qcsa", "top1"], "edges": [1, 486]})
    path = tmp_path / "lib_sparse.csv"
    table.to_csv(path, index=False)
    pd.testing.assert_frame_equal(read_table_csvs({"lib_sparse": path})["lib_sparse"], table)
    text = path.read_text()
    path.write_text({"mid_line": text[:-3], "empty": "", "ragged": text.replace("sc,qcsa,1", "sc,qcsa")}[cut])
    with pytest.raises(QcsaFormatError, match=r"lib_sparse\.csv: not a complete CSV table \(") as error:
        read_table_csvs({"lib_sparse": path})  # the claims would read the cut rows as absent: n.a., exit 0
    assert "\n" not in str(error.value)


def test_truncated_run_and_attribution_csvs_are_named(tmp_path):
    from qcsa.diagnostics.ate_attribution import read_attribution
    from qcsa.io.errors import QcsaFormatError
    from qcsa.pgo.robust_backends import read_run

    for name, read in (("run.csv", read_run), ("attribution.csv", lambda p: read_attribution(p, [1]))):
        (tmp_path / name).write_text("seq,descriptor,policy\nt01,sc,qcs")  # cut inside its last line
        with pytest.raises(QcsaFormatError, match=rf"{name}: not a complete CSV table"):
            read(tmp_path / name)


@pytest.mark.parametrize("store", ["ranges.npy", "beams.npz", "points.npy", "offsets.npy"])
def test_a_truncated_scan_store_is_named(tmp_path, store):
    import numpy as np

    from qcsa.io.errors import SequenceFormatError
    from qcsa.io.scans import PointCloudWriter, RangeImageWriter, open_scans

    if store in ("ranges.npy", "beams.npz"):
        writer = RangeImageWriter(tmp_path / "scans", 3, np.linspace(-0.3, 0.3, 8), np.linspace(-3, 3, 16))
        for k in range(3):
            writer.write(k, np.full((8, 16), 5.0))
    else:
        writer = PointCloudWriter(tmp_path / "scans")
        for k in range(3):
            writer.append(np.full((10, 3), float(k)))
    writer.close()
    assert len(open_scans(tmp_path / "scans")) == 3
    path = tmp_path / "scans" / store
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])  # an interrupted copy
    with pytest.raises(SequenceFormatError, match=rf"scans/{store.replace('.', '[.]')}: not a readable scan store "):
        open_scans(tmp_path / "scans")


def test_a_transfer_evaluation_listed_twice_is_a_config_error(default_config):
    from qcsa.config import ConfigError, validate_config

    default_config["transfer"]["pairs"] = [["bridge01", "bridge02"], ["bridge03", "bridge04"], ["bridge01", "bridge02"]]
    with pytest.raises(ConfigError, match=r"config key 'transfer': .*pairs: \[bridge01, bridge02\] is listed twice"):
        validate_config(default_config)  # Snakemake said "Duplicate output file pattern in rule transfer_outcome"


@pytest.mark.parametrize("args", ["--configfile config/test.yaml", "--config dataset=no_run_here"])
def test_make_report_before_a_run_hints_a_command_snakemake_parses(args):
    from snakemake.cli import get_argument_parser

    result = make("report", f"SNAKEMAKE_ARGS={args}", "DATASET=no_run_here")
    hint = result.stderr.split("(or ", 1)[1].split(") first", 1)[0]
    parsed = get_argument_parser().parse_args(hint.split()[1:])
    assert list(parsed.targets) == ["all"], hint  # not read as a config file or a config entry


def test_make_slurm_without_the_plugin_says_what_to_install():
    import importlib.util

    if importlib.util.find_spec("snakemake_executor_plugin_slurm") is not None:
        pytest.skip("the SLURM plugin is installed: make slurm would submit jobs")
    result = make("slurm")
    assert result.returncode != 0 and "usage:" not in result.stderr + result.stdout
    assert "make slurm: the SLURM executor plugin is not installed; run .venv/bin/pip install -e '.[slurm]'" in (
        result.stderr)  # fmt: skip


def test_a_broken_world_overlay_is_named_with_its_key():
    import yaml

    from qcsa.config import ConfigError
    from qcsa.pipeline.worlds import world_run_config

    base = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    overlay = yaml.safe_load((ROOT / "config" / "world_label_reverse.yaml").read_text())
    overlay["labels"]["loop_max_rotation_deg"] = -5
    with pytest.raises(ConfigError) as error:
        world_run_config(base, overlay, "label_reverse")
    assert str(error.value) == ("config/world_label_reverse.yaml (on config/config.yaml): config key "
                                "'labels.loop_max_rotation_deg': Input should be greater than 0 (got -5)")  # fmt: skip


@pytest.mark.workflow
def test_one_evaluation_sequence_is_named_at_the_start(tmp_path):
    result = dry_run(tmp_path, "--config", "sequences=[t01]", "--", "all")
    assert result.returncode == 0, result.stderr[-2000:]  # the stages before the calibration can run
    assert ("warning: config key 'sequences' lists one evaluation sequence (t01): the leave-one-sequence-out "
            "calibration needs at least two") in result.stderr  # fmt: skip


def test_calibration_maps_without_llr_evidence_are_summed_up_for_the_console():
    from qcsa.calibration import no_evidence_summary

    warnings = {
        "h5-11 fold t01": ("hard-negative map: f+: 1 scores, fewer than 10: no LLR evidence",
                           "generic map: f+: 1 scores, fewer than 10: no LLR evidence"),
        "h5-11 fold t02": ("hard-negative map: KDE bandwidth 0.01 below the floor 0.02; fitted with the floor",),
    }  # fmt: skip
    assert no_evidence_summary(warnings) == (
        "2 LLR maps without evidence (h5-11 fold t01: hard-negative map: f+: 1 scores, fewer than 10; ...): QCSA "
        "admits nothing where a fold's hard-negative map has none (too few reference loops in its calibration "
        "sequences)"
    )
    assert no_evidence_summary({"h5-11 fold t02": warnings["h5-11 fold t02"]}) is None
