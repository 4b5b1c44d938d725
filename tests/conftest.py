from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture()
def default_config() -> dict:
    """The merged default configuration as Snakemake would see it (plain dict)."""
    return yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
