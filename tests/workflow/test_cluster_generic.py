"""The DAG runs when every job is a separate submission: one sequence and its labels through the cluster-generic
executor with the fake scheduler of profiles/cluster-generic (submit = run the job script in the background)."""

import numpy as np
import pytest

from tests.conftest import ROOT
from tests.workflow.conftest import run_snakemake

pytestmark = pytest.mark.workflow


def test_a_small_target_runs_through_the_cluster_generic_executor(tmp_path):
    spool = tmp_path / ".snakemake" / "fake-scheduler"  # submit.sh's default job folder, in the working directory
    target = "results/library_test/labels/t01.npz"
    # One status round a second (the profile keeps Snakemake's 10 s, kind to a real scheduler).
    result = run_snakemake(tmp_path, "--profile", str(ROOT / "profiles" / "cluster-generic"),
                           "--seconds-between-status-checks", "1", target, timeout=900)  # fmt: skip
    output = result.stdout + result.stderr
    assert result.returncode == 0, output[-4000:]
    # Two jobs (simulate_sequence, reference_labels), each submitted: a process id, its log and exit status 0.
    exits = sorted(spool.glob("*.exit"))
    assert len(exits) == 2, output[-4000:]
    assert all(path.read_text().strip() == "0" for path in exits)
    assert "Submitted job" in output and "external jobid" in output
    with np.load(tmp_path / target) as labels:
        assert len(labels["cluster_id"]) > 50  # one motion cluster per keyframe of t01 (> 50 keyframes)
