"""End to end: the whole DAG on config/test.yaml in a temporary working directory."""

import subprocess
import sys

import pandas as pd
import pytest

from tests.conftest import ROOT

pytestmark = pytest.mark.workflow


def snakemake(workdir, *args):
    command = [
        sys.executable, "-m", "snakemake", "-j2",
        "--snakefile", str(ROOT / "Snakefile"),
        "--directory", str(workdir),
        *args,
        "--configfile", str(ROOT / "config" / "test.yaml"),  # last: it takes several values
    ]  # fmt: skip
    return subprocess.run(command, capture_output=True, text=True, timeout=900)


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    workdir = tmp_path_factory.mktemp("workflow")
    result = snakemake(workdir, "all")
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return workdir


def test_all_produces_the_dataset_table_and_figures(finished_run):
    table = pd.read_csv(finished_run / "results" / "library_test" / "tables" / "dataset.csv")
    assert list(table["seq"][:2]) == ["t01", "t02"]
    assert (table["keyframes"][:2] > 50).all()
    tex = (finished_run / "paper_tables" / "dataset.tex").read_text()
    assert r"\toprule" in tex and "t01" in tex
    figures = finished_run / "results" / "library_test" / "figures"
    assert (figures / "reference_trajectories.png").stat().st_size > 10_000
    assert (figures / "world_top_view.png").stat().st_size > 10_000
    assert (finished_run / "logs" / "library_test" / "simulate_sequence" / "t01.log").is_file()


def test_second_run_has_nothing_to_do(finished_run):
    result = snakemake(finished_run, "-n", "all")
    assert result.returncode == 0
    assert "Nothing to be done" in result.stdout + result.stderr


def test_typed_override_does_not_rerun_finished_jobs(finished_run):
    # qcsa.delta is validated and typed, and no job up to the dataset table depends on it.
    result = snakemake(finished_run, "-n", "all", "--config", "qcsa={delta: 0.25}")
    assert result.returncode == 0
    assert "Nothing to be done" in result.stdout + result.stderr


def test_bad_config_fails_before_any_job(tmp_path):
    result = snakemake(tmp_path, "all", "--config", "qcsa={delta: high}")
    assert result.returncode != 0
    output = result.stdout + result.stderr
    assert "config key 'qcsa.delta': Input should be a valid number" in output
    assert not (tmp_path / "results").exists()
