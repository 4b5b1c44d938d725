"""What a Snakemake start does with the config before any job (``workflow/rules/common.smk``).

Each function is a conversion or a check whose failure must stop the start with one line naming the culprit,
before Snakemake builds the DAG.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import yaml

from qcsa.descriptors.learned.checkpoints import (
    card_mismatch,
    check_checkpoint_container,
    file_sha256,
    read_card,
    resolve_weights_path,
)
from qcsa.pipeline.resources import keyframe_count

_NULLS = ("null", "Null", "NULL", "~")


def parsed_nulls(value: Any) -> Any:
    """``value`` with every string "null" or "~" replaced by None: Snakemake parses --config values with YAML's base
    loader, which keeps them strings, so ``--config transfer=null`` skips Table VI as ``transfer: null`` does."""
    if isinstance(value, dict):
        return {key: parsed_nulls(item) for key, item in value.items()}
    if isinstance(value, list):
        return [parsed_nulls(item) for item in value]
    return None if isinstance(value, str) and value in _NULLS else value


def resolve_repository_weights(raw_config: dict | None, root: str | Path) -> dict | None:
    """``raw_config`` with each relative weights path not found in the working directory taken as a file of
    repository ``root`` (the shipped weights/): the main config's and every study world's."""
    for entry in (raw_config or {}).get("descriptors", {}).values():
        if isinstance(entry, dict) and isinstance(entry.get("params"), dict) and "weights" in entry["params"]:
            entry["params"]["weights"] = resolve_weights_path(entry["params"]["weights"], root)
    return raw_config


def paper_tables_dir(config: dict, overridden_keys: Iterable[str], root: str | Path) -> str:
    """Where the LaTeX tables go: ``paper_tables_dir``. The tracked paper_tables/ holds the default dataset's
    tables: another dataset writes its own under results/<dataset>/paper_tables unless an overlay or --config
    names paper_tables_dir (``overridden_keys``: the keys of Snakemake's overwrite_config)."""
    if "paper_tables_dir" in overridden_keys:
        return config["paper_tables_dir"]
    default_dataset = yaml.safe_load((Path(root) / "config" / "config.yaml").read_text())["dataset"]
    if config["dataset"] != default_dataset:
        return f"results/{config['dataset']}/paper_tables"
    return config["paper_tables_dir"]


def weights_warnings(weights_files: Iterable[str]) -> list[str]:
    """One warning per configured checkpoint whose card (weights/<family>.json) describes another file (the tables
    caption it "modified"). A file that is no torch checkpoint, an unreadable card or one without the keys its
    caption reads raises WeightsError naming it."""
    warnings = []
    for weights in weights_files:
        check_checkpoint_container(weights)
        mismatch = read_card(weights) and card_mismatch(weights, file_sha256(weights))
        if mismatch:
            warnings.append(f"warning: {weights}: {mismatch}, not this file's; its tables caption it 'modified'")
    return warnings


def config_warnings(config: dict) -> list[str]:
    """Warnings about a valid configuration that cannot run every stage: one evaluation sequence leaves the
    leave-one-sequence-out calibration without calibration sequences (the stages before it still run)."""
    if len(config["sequences"]) < 2:
        return [f"warning: config key 'sequences' lists one evaluation sequence ({config['sequences'][0]}): the "
                "leave-one-sequence-out calibration needs at least two, so no stage from the calibration on can "
                "run (data, labels, descriptors and scores can)"]  # fmt: skip
    return []


def check_counted_files(paths: Iterable[str]) -> None:
    """Read the size of every existing file the resource functions count (:func:`keyframe_count`): an unreadable
    one raises QcsaFormatError naming it here, not inside a resource function (where Snakemake would wrap the
    message in a traceback)."""
    for path in filter(os.path.exists, paths):
        keyframe_count(path)
