"""The cluster memory model (qcsa.pipeline.resources): hand-computed cases and the peaks measured on the default run."""

import csv

import numpy as np
import pytest
import yaml

from qcsa.config import validate_config
from qcsa.io.errors import QcsaFormatError
from qcsa.pipeline import resources
from qcsa.pipeline.resources import ScoreLayout, keyframe_count
from tests.conftest import ROOT

PEAKS = ROOT / "tests" / "data" / "resource_peaks.tsv"
LAYOUT = ScoreLayout(storage="auto", dense_max_keyframes=1000, top_m=10, n_directions=2, h_max=11, null_pairs=5000)


def test_a_dense_score_job_pays_its_matrices_seqslam_rows_and_block_distances():
    # 100 keyframes, dense: 100^2 pairs x 40 B, SeqSLAM 130 B x 256 x 100, 40 B per descriptor byte (1 MB).
    expected_bytes = 40 * 100**2 + 130 * 256 * 100 + 40 * 1_000_000
    assert resources.score_matrix_mem_mb(LAYOUT, 100, None, 1_000_000) == 1000 + int(np.ceil(expected_bytes / 1e6))
    # Across sequences: every (query, database) pair, no SeqSLAM.
    assert resources.score_matrix_mem_mb(LAYOUT, 300, 200, 0) == 1000 + int(np.ceil(40 * 300 * 200 / 1e6))


def test_a_paths_file_holds_its_candidate_paths_the_null_sample_and_one_query_block():
    n = 5000  # above dense_max_keyframes: "paths"
    stored = n * 10 * 2 * 11 + 5000
    assert LAYOUT.resolved_storage(n) == "paths" and LAYOUT.stored_pairs(n) == stored
    assert LAYOUT.resolved_storage(1000) == "dense" and LAYOUT.stored_pairs(1000) == 1000**2
    expected_bytes = 40 * (stored + 256 * n) + 130 * 256 * n
    assert resources.score_matrix_mem_mb(LAYOUT, n, None, 0) == 1000 + int(np.ceil(expected_bytes / 1e6))
    assert resources.score_files_mem_mb(LAYOUT, [n, 1000]) == 1000 + int(np.ceil(40 * (stored + 1000**2) / 1e6))


def test_keyframe_count_reads_sizes_and_names_an_unreadable_file(tmp_path):
    stack = tmp_path / "d.npy"
    np.save(stack, np.zeros((7, 3), np.float32))
    assert keyframe_count(stack) == 7
    stack.write_bytes(stack.read_bytes()[:100])
    with pytest.raises(QcsaFormatError, match=r"d\.npy: not a readable file"):
        keyframe_count(stack)
    with pytest.raises(FileNotFoundError):
        keyframe_count(tmp_path / "missing.npy")


def _measured() -> list[dict]:
    with PEAKS.open() as handle:
        return list(csv.DictReader(handle, delimiter="\t"))


def test_the_model_covers_every_peak_measured_on_the_default_run():
    """tests/data/resource_peaks.tsv: max_rss of the default run's jobs (tools/resource_peaks.py). The model, with
    today's config, asks for at least each measured peak."""
    layout = resources.score_layout(validate_config(yaml.safe_load((ROOT / "config" / "config.yaml").read_text()))
                                    .model_dump())  # fmt: skip
    rows = _measured()
    assert {row["rule"] for row in rows} == {"score_matrix", "transfer_scores", "gate", "calibration"}
    for row in rows:
        counts = [int(n) for n in row["keyframes"].split(",")]  # a calibration job's: one per sequence
        n, m, size = counts[0], int(row["database_keyframes"]), int(row["descriptor_bytes"])
        if row["rule"] == "calibration":
            model = resources.score_files_mem_mb(layout, counts)
        elif row["rule"] == "gate":
            model = resources.gate_mem_mb(n)
        else:
            model = resources.score_matrix_mem_mb(layout, n, m if row["rule"] == "transfer_scores" else None, size)
        assert model >= float(row["max_rss_mb"]), row
