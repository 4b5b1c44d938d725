# The start of every run: config validation, paths, the experiment plan (qcsa.pipeline.plan) and the helpers
# several stage files share (docs/architecture.md). A helper one stage file uses lives in that file.

import functools
import os
import sys

from qcsa.config import ConfigError, validate_config
from qcsa.cpu_kernels import job_environment
from qcsa.descriptors.learned.checkpoints import WeightsError, file_sha256
from qcsa.descriptors.registry import plugin_module, resolve_kind
from qcsa.io.errors import QcsaFormatError
from qcsa.io.keyframes import minimum_keyframes
from qcsa.pipeline import resources
from qcsa.pipeline.plan import PlanError, experiment_plan
from qcsa.pipeline.startup import (
    check_counted_files,
    config_warnings,
    paper_tables_dir,
    parsed_nulls,
    resolve_repository_weights,
    weights_warnings,
)
from qcsa.provenance import code_hash, module_provenance

# Every job runs NumPy's baseline kernels, so its results are the same bits on every x86-64 machine
# (qcsa.cpu_kernels); jobs inherit this process's environment.
os.environ.update(job_environment())


def stop(message):
    """End the Snakemake start with ``message`` alone on stderr and status 1, as a bad config does."""
    print(message, file=sys.stderr)
    sys.exit(1)


# Validate the merged config (config.yaml + --configfile + --config) and write the typed values back: nested
# --config values arrive as strings ("null" too), relative weights paths may name the shipped weights/.
config.update(parsed_nulls(resolve_repository_weights(dict(config), workflow.basedir)))
try:
    VALIDATED_CONFIG = validate_config(config)
    PLAN = experiment_plan(VALIDATED_CONFIG)
except (ConfigError, PlanError) as error:
    stop(error)
config.clear()
config.update(VALIDATED_CONFIG.model_dump())

DATASET = config["dataset"]
RESULTS = f"results/{DATASET}"
LOGS = f"logs/{DATASET}"
BENCHMARKS = f"{RESULTS}/benchmarks"
PAPER_TABLES = paper_tables_dir(config, workflow.config_settings.overwrite_config, workflow.basedir)
SEQUENCES = config["sequences"]
TRAINING_SEQUENCES = config["training_sequences"]
DESCRIPTORS = VALIDATED_CONFIG.run_descriptor_names()
MAIN_HORIZON = PLAN.main_horizon
HORIZONS = PLAN.horizons
# Table VI (transfer_data.smk, transfer.smk): `transfer: null` skips it (its claims read "table not built").
TRANSFER_STUDY = PLAN.transfer.study
TRANSFER = f"{RESULTS}/transfer"


wildcard_constraints:
    seq="|".join(SEQUENCES + TRAINING_SEQUENCES),
    descriptor="|".join(DESCRIPTORS),


def code(script):
    """Hash of the qcsa sources a script imports: a param, so code changes rerun its jobs."""
    return code_hash(os.path.join(workflow.basedir, "workflow", "scripts", script))


# The extraction and score scripts' hashes (descriptors.smk, transfer.smk run the same scripts).
EXTRACT_CODE, SCORE_CODE = code("extract_descriptors.py"), code("score_matrix.py")


def config_keys(section, *keys):
    """The named keys of one config section: a rule's params carry only what its job reads."""
    return {key: config[section][key] for key in keys}


def qcsa_settings(*keys, horizon=None):
    """The named keys of the qcsa config section, and ``horizon`` in place of the main one if given: a rule's
    params carry only what it reads, so that a delta override reruns admission but not calibration,
    proposals or the gate."""
    settings = {key: config["qcsa"][key] for key in keys}
    return settings if horizon is None else settings | {"horizon": horizon}


# The gate settings the factor, table and diagnostic jobs read: every key but cache_dir, which only says where
# the gate job keeps its registrations (so moving the cache reruns no job).
GATE_SETTINGS = {key: value for key, value in config["gate"].items() if key != "cache_dir"}


def gate_cache_folder(*parts):
    """A gate job's cache folder, gate.cache_dir/<parts...> (relative to results/<dataset>/ unless absolute);
    None when gate.cache_dir is null (no cache: every proposed pair is registered)."""
    return None if config["gate"]["cache_dir"] is None else os.path.join(RESULTS, config["gate"]["cache_dir"], *parts)


def min_keyframes(wildcards):
    """Keyframes an evaluation sequence needs for one full segment of the longest configured horizon (main
    or sweep) beyond the exclusion; a training sequence needs one."""
    if wildcards.seq not in SEQUENCES:
        return 1
    longest = max(horizon[1] for horizon in HORIZONS.values())
    return minimum_keyframes(config["retrieval"]["exclusion_frames"], longest)


# ----------------------------------------------------------------------------- descriptor families


def is_learned(descriptor):
    """Whether a configured family is a network with weights (qcsa.descriptors.learned)."""
    return getattr(resolve_kind(config["descriptors"][descriptor]["kind"]), "learned", False)


def descriptor_code(script_hash, descriptor):
    """A rule's code param: ``script_hash`` (code() of its script), and for a plugin kind also its module's hash
    or package version (qcsa.provenance.module_provenance), so editing a plugin reruns the jobs that run it."""
    plugin = plugin_module(config["descriptors"][descriptor]["kind"])
    return script_hash if plugin is None else f"{script_hash}+{module_provenance(plugin)}"


def descriptor_threads(wildcards):
    """A learned family's configured torch threads; 1 for the others (Snakemake caps it at --cores)."""
    return config["descriptors"][wildcards.descriptor]["params"]["threads"] if is_learned(wildcards.descriptor) else 1


def descriptor_weights(wildcards):
    """{weights: the checkpoint train_descriptor writes} of a learned family with weights: null; {} otherwise. A
    configured file is no input but a param (configured_weights_sha256): as an input it would match the output of
    train_weights_family, and `all` would retrain the shipped checkpoints."""
    if not is_learned(wildcards.descriptor) or config["descriptors"][wildcards.descriptor]["params"]["weights"]:
        return {}
    return {"weights": f"{RESULTS}/models/{wildcards.descriptor}.pt"}


def configured_weights(descriptor):
    """The checkpoint file configured for a family (None for a handcrafted one or a learned one trained here)."""
    return config["descriptors"][descriptor]["params"].get("weights") if is_learned(descriptor) else None


@functools.cache
def configured_weights_sha256_of(descriptor):
    weights = configured_weights(descriptor)
    return file_sha256(weights) if weights else None


def configured_weights_sha256(wildcards):
    """SHA-256 of a learned family's configured checkpoint file (None without one): replacing the file reruns the
    extractions that read it."""
    return configured_weights_sha256_of(wildcards.descriptor)


# ----------------------------------------------------------------------------- cluster resources (docs/cluster.md)
# mem_mb of the heavy jobs from their inputs' sizes (qcsa.pipeline.resources); runtime is set per rule.
SCORE_LAYOUT = resources.score_layout(config)


def score_matrix_mem_mb(wildcards, input):
    """mem_mb of a (cross) score-matrix job over ``input.queries`` (and ``input.database``)."""
    stacks = [input.queries, input.get("database", input.queries)]
    database = resources.keyframe_count(stacks[1]) if "database" in input.keys() else None
    descriptor_bytes = sum(os.path.getsize(path) for path in set(stacks))
    return resources.score_matrix_mem_mb(SCORE_LAYOUT, resources.keyframe_count(stacks[0]), database, descriptor_bytes)


def score_files_mem_mb(wildcards, input):
    """mem_mb of a job that holds the within-sequence score files ``input.scores`` at once."""
    return resources.score_files_mem_mb(SCORE_LAYOUT, [resources.keyframe_count(path) for path in input.scores])


def gate_mem_mb(wildcards, input):
    """mem_mb of a gate job on the sequence of ``input.keyframes``."""
    return resources.gate_mem_mb(resources.keyframe_count(input.keyframes))


# ----------------------------------------------------------------------------- checks before any job

# A configured checkpoint's card (weights/<family>.json) and every file the resource functions count, where it
# exists: an unreadable one stops the run with one line naming it; a card of another file is a warning.
try:
    for warning in weights_warnings(filter(None, map(configured_weights, DESCRIPTORS))) + config_warnings(config):
        print(warning, file=sys.stderr)
    check_counted_files(
        [
            *(f"{RESULTS}/sequences/{seq}/keyframes.parquet" for seq in SEQUENCES + TRAINING_SEQUENCES),
            *(f"{RESULTS}/descriptors/{d}/{seq}.npy" for d in DESCRIPTORS for seq in SEQUENCES),
            *(f"{RESULTS}/scores/{d}/{seq}.npz" for d in DESCRIPTORS for seq in SEQUENCES),
            *(f"{TRANSFER}/descriptors/{d}/{seq}.npy" for d in DESCRIPTORS for seq in PLAN.transfer.sequences),
        ]
    )
except (WeightsError, QcsaFormatError) as error:
    stop(error)
