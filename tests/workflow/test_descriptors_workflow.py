"""A descriptor defined in the tests runs through the workflow from a config entry only."""

import os
import subprocess
import sys

import numpy as np
import pytest

from qcsa.scores.storage import ScoreFile
from tests.conftest import ROOT

pytestmark = pytest.mark.workflow

PLUGIN = '{toy: {kind: "tests.plugin_descriptor:RangeHistogram", params: {bins: 16, max_range_m: 20}}}'


def snakemake(workdir, *args):
    command = [
        sys.executable, "-m", "snakemake", "-j2",
        "--snakefile", str(ROOT / "Snakefile"),
        "--directory", str(workdir),
        "--configfile", str(ROOT / "config" / "test.yaml"),
        "--config", f"descriptors={PLUGIN}", "run_descriptors=[scan_context_pp, toy]",
        "--", *args,
    ]  # fmt: skip
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    return subprocess.run(command, capture_output=True, text=True, timeout=900, env=env)


def test_plugin_descriptor_scores_and_figure(tmp_path):
    targets = [
        "results/library_test/scores/toy/t01.npz",
        "results/library_test/scores/toy/cross/t02/t01.npz",
        "results/library_test/figures/score_distributions/toy.png",
    ]
    result = snakemake(tmp_path, *targets)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    results = tmp_path / "results" / "library_test"
    within = ScoreFile.load(tmp_path / targets[0])
    n = len(within.scores)
    assert within.descriptor == "toy" and within.exclusion == 25 and within.topm_idx.shape == (n, 4)
    assert np.isnan(within.scores[24]).all() and np.isfinite(within.scores[n - 1, : n - 25]).all()
    cross = ScoreFile.load(tmp_path / targets[1])
    assert (cross.query_seq, cross.database_seq, cross.exclusion) == ("t02", "t01", -1)
    assert cross.scores.shape[1] == n and np.isfinite(cross.scores).all()
    assert (results / "figures" / "score_distributions" / "toy.png").stat().st_size > 10_000
    # The built-ins are configured too but were not needed for these targets.
    assert not (results / "descriptors" / "ring_pp").exists()
