"""Software environments: workflow/envs/*.yaml pin what pyproject.toml pins, and every rule runs in one."""

import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
import yaml

from tests.conftest import ROOT

ENV_FILES = sorted((ROOT / "workflow" / "envs").glob("*.yaml"))
# A stand-in for conda (not installable here) that answers the three queries of a Snakemake dry run.
FAKE_CONDA = """#!/usr/bin/env bash
case "$*" in
  "info --json") echo '{"conda_prefix": "%s", "platform": "linux-64"}';;
  "--version") echo "conda 25.1.1";;
  "config --get channel_priority --json") echo '{"get": {"channel_priority": "strict"}}';;
  *) echo "fake conda cannot: $*" >&2; exit 1;;
esac
"""


def project_pins() -> set[str]:
    return set(tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"])


def snakemake(workdir, *args, env=None):
    command = [sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"), "--directory", str(workdir),
               *args, "--configfile", str(ROOT / "config" / "test.yaml")]  # fmt: skip
    return subprocess.run(command, capture_output=True, text=True, timeout=600, env=env)


@pytest.mark.parametrize("path", ENV_FILES, ids=lambda p: p.name)
def test_env_file_pins_the_project_dependencies_and_installs_the_package(path):
    env = yaml.safe_load(path.read_text())
    conda = [d for d in env["dependencies"] if isinstance(d, str)]
    pip = next(d["pip"] for d in env["dependencies"] if isinstance(d, dict))
    assert "python=3.11" in conda and "pip" in conda
    pins = {line for line in pip if not line.startswith("-")}
    assert pins == project_pins()
    editable = [line.split(maxsplit=1)[1] for line in pip if line.startswith("--editable ")]
    assert len(editable) == 1 and (path.parent / editable[0]).resolve() == ROOT  # the package, from this repo


def test_there_is_an_env_file():
    assert [p.name for p in ENV_FILES] == ["qcsa.yaml"]


def test_lint_is_clean(tmp_path):
    result = snakemake(tmp_path, "--lint")
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert "Congratulations, your workflow is in a good condition!" in result.stdout + result.stderr
    assert "Lints for" not in result.stdout + result.stderr


def test_conda_dry_run_plans_every_rule_in_the_env(tmp_path):
    fake = tmp_path / "bin" / "conda"
    fake.parent.mkdir()
    fake.write_text(FAKE_CONDA % (tmp_path / "conda"))
    fake.chmod(0o755)
    env = os.environ | {"PATH": f"{fake.parent}{os.pathsep}{os.environ['PATH']}"}
    workdir = tmp_path / "work"
    result = snakemake(workdir, "--software-deployment-method", "conda", "-n", "all", env=env)
    output = result.stdout + result.stderr
    assert result.returncode == 0, output[-3000:]
    assert f"Conda environment {ROOT}/workflow/rules/../envs/qcsa.yaml will be created." in output
    listed = snakemake(workdir, "--list-conda-envs", "--software-deployment-method", "conda", env=env)
    assert listed.returncode == 0, listed.stderr[-3000:]
    rows = [line.split("\t") for line in listed.stdout.splitlines()[1:] if line.strip()]
    assert [Path(row[0]).resolve() for row in rows] == [ROOT / "workflow" / "envs" / "qcsa.yaml"]
