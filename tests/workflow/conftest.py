"""The end-to-end tests' helpers: Snakemake on config/test.yaml and the run they share (tests/conftest.py orders
them first and groups the tests of that run for pytest-xdist)."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import ROOT


def run_snakemake(workdir, *args, snakefile=ROOT / "Snakefile", timeout=2400, env=None):
    """``snakemake -j2`` in ``workdir`` on config/test.yaml (given last: --configfile takes several values);
    ``env``: the environment variables to add to this process's."""
    command = [
        sys.executable, "-m", "snakemake", "-j2",
        "--snakefile", str(snakefile),
        "--directory", str(workdir),
        *args,
        "--configfile", str(ROOT / "config" / "test.yaml"),
    ]  # fmt: skip
    environment = None if env is None else {**os.environ, **env}
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout, env=environment)


@pytest.fixture(scope="session")
def finished_workflow(tmp_path_factory) -> Path:
    """A working directory in which `snakemake all` on config/test.yaml has completed (run once per session).

    Tests that change it must work on a copy (:func:`copy_workdir`).
    """
    workdir = tmp_path_factory.mktemp("workflow")
    result = run_snakemake(workdir, "all")
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return workdir


def copy_workdir(source: Path, destination: Path) -> Path:
    """A copy of a finished working directory, timestamps and Snakemake metadata included."""
    shutil.copytree(source, destination, symlinks=True, copy_function=shutil.copy2)
    return destination
