"""The study worlds: config overlays of the default world, and how a world's run is configured.

A world overlay ``config/world_<name>.yaml`` is merged onto ``config/config.yaml`` by :func:`world_run_config`
the way Snakemake merges a ``--configfile`` (mappings merge, lists are replaced), with one addition: a key whose
overlay value is ``null`` is removed, which is how an overlay keeps only some descriptor families. The worlds
study (``workflow/rules/worlds.smk``) runs each merged configuration under ``results/world_<name>/``.
"""

from __future__ import annotations

import copy
import hashlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from qcsa.config import ConfigError, validate_config

#: The study worlds and what each one is (the claims_worlds caption's words).
WORLDS = {
    "ideal_repeats": "the former default: passes that repeat almost exactly (8 cm lateral offset, no heading jitter), "
    "2 cm range noise and 1 % dropouts, nothing moving or changing, longer routes with block laps",
    "label_reverse": "the default world with correct reverse-direction revisits counted as loops (labels rotation "
    "tolerance 180 deg: the sensor sees 360 deg)",
}
#: Every block of the worlds table, the default first.
WORLD_DESCRIPTIONS = {"default": "the default world (config/config.yaml)", **WORLDS}
#: The files whose change can change a nested run's outputs (:func:`pipeline_hash`), as globs under the root.
PIPELINE_SOURCES = ("Snakefile", "workflow/rules/*.smk", "workflow/scripts/*.py", "src/qcsa/**/*.py")


def merge_overlay(base: Mapping[str, Any], overlay: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` updated by ``overlay``: mappings merge key by key, other values replace, ``None`` removes the key."""
    merged = copy.deepcopy(dict(base))
    for key, value in overlay.items():
        if value is None:
            merged.pop(key, None)
        elif isinstance(value, Mapping) and isinstance(merged.get(key), Mapping):
            merged[key] = merge_overlay(merged[key], value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


def world_run_config(base: Mapping[str, Any], overlay: Mapping[str, Any], name: str) -> dict[str, Any]:
    """The full configuration of world ``name``: ``overlay`` merged onto ``base`` (:func:`merge_overlay`).

    The world must write under its own folders, ``dataset: world_<name>`` and ``paper_tables_dir:
    results/world_<name>/paper_tables``, so it never touches the default run's results or tracked tables.
    Raises ValueError for other names and :class:`qcsa.config.ConfigError` for an invalid merged config, one line
    naming the overlay ``config/world_<name>.yaml`` and the keys.
    """
    merged = merge_overlay(base, overlay)
    dataset, tables = f"world_{name}", f"results/world_{name}/paper_tables"
    if merged.get("dataset") != dataset or merged.get("paper_tables_dir") != tables:
        raise ValueError(f"world {name!r}: the overlay must set dataset: {dataset} and paper_tables_dir: {tables}")
    try:
        validate_config(merged)
    except ConfigError as error:
        problems = [line.strip() for line in str(error).splitlines()[1:]]
        raise ConfigError(f"config/world_{name}.yaml (on config/config.yaml): {'; '.join(problems)}") from None
    return merged


def pipeline_hash(root: str | Path) -> str:
    """Short SHA-256 of the pipeline's rule files, scripts and library (:data:`PIPELINE_SOURCES` under ``root``):
    a param of the nested runs, so any code change lets each world's pipeline decide what to redo."""
    root = Path(root)
    digest = hashlib.sha256()
    for path in sorted({p for pattern in PIPELINE_SOURCES for p in root.glob(pattern)}):
        digest.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:16]


def merged_config(root: str | Path, overlays: list[str | Path]) -> dict[str, Any]:
    """``config/config.yaml`` of repository ``root`` with each overlay file merged on top (:func:`merge_overlay`),
    as Snakemake merges ``--configfile`` overlays (plus null removing a key)."""
    config = yaml.safe_load((Path(root) / "config" / "config.yaml").read_text())
    for overlay in overlays:
        config = merge_overlay(config, yaml.safe_load(Path(overlay).read_text()))
    return config
