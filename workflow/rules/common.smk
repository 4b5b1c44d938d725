# Config validation, paths, helpers and every policy list the stage files share (see docs/architecture.md).
# Stage files read these names and define none of their own lists that another file extends.

import functools
import os
import sys
from math import ceil

import numpy as np
import pyarrow.parquet as pq
import yaml

from qcsa.config import ConfigError, validate_config
from qcsa.cpu_kernels import job_environment
from qcsa.descriptors.learned.checkpoints import WeightsError, card_mismatch, file_sha256, read_card
from qcsa.descriptors.learned.checkpoints import resolve_weights_path
from qcsa.descriptors.learned.training_config import training_setup
from qcsa.descriptors.registry import plugin_module, resolve_kind
from qcsa.io.errors import QcsaFormatError
from qcsa.io.files import REBUILD_HINT
from qcsa.io.keyframes import minimum_keyframes
from qcsa.io.sources import parse_source, source_path
from qcsa.provenance import code_hash, module_provenance
from qcsa.report.claims_worlds import pipeline_hash, world_run_config
from qcsa.scores.compute import QUERY_BLOCK
from qcsa.scores.storage import resolve_storage
from qcsa.transfer.anchors import minimum_transfer_keyframes

# Every job runs NumPy's baseline kernels, so its results are the same bits on every x86-64 machine
# (qcsa.cpu_kernels); jobs inherit this process's environment.
os.environ.update(job_environment())


def resolve_repository_weights(raw_config):
    """``raw_config`` with each relative weights path not found in the working directory taken as a repository
    file (the shipped weights/): the main config and every study world's."""
    for entry in (raw_config or {}).get("descriptors", {}).values():
        if isinstance(entry, dict) and isinstance(entry.get("params"), dict) and "weights" in entry["params"]:
            entry["params"]["weights"] = resolve_weights_path(entry["params"]["weights"], workflow.basedir)
    return raw_config


resolve_repository_weights(config)


def parsed_nulls(value):
    """``value`` with every string "null" or "~" replaced by None: Snakemake parses --config values with YAML's base
    loader, which keeps them strings, so ``--config transfer=null`` skips Table VI as ``transfer: null`` does."""
    if isinstance(value, dict):
        return {key: parsed_nulls(item) for key, item in value.items()}
    if isinstance(value, list):
        return [parsed_nulls(item) for item in value]
    return None if isinstance(value, str) and value in ("null", "Null", "NULL", "~") else value


config.update(parsed_nulls(dict(config)))

# Validate the merged config (config.yaml + --configfile + --config) and write
# the typed values back: nested --config values arrive as strings. A bad config
# prints its message alone (no traceback lines) and exits with status 1.
try:
    VALIDATED_CONFIG = validate_config(config)
except ConfigError as error:
    print(error, file=sys.stderr)
    sys.exit(1)
config.clear()
config.update(VALIDATED_CONFIG.model_dump())


def stop(message):
    """End the Snakemake start with ``message`` alone on stderr and status 1, as a bad config does."""
    print(message, file=sys.stderr)
    sys.exit(1)


DATASET = config["dataset"]
RESULTS = f"results/{DATASET}"
LOGS = f"logs/{DATASET}"
BENCHMARKS = f"{RESULTS}/benchmarks"
# The tracked paper_tables/ holds the default dataset's tables: another dataset writes its own under its results
# folder unless an overlay or --config names paper_tables_dir.
PAPER_TABLES = config["paper_tables_dir"]
if "paper_tables_dir" not in workflow.config_settings.overwrite_config:
    with open(os.path.join(workflow.basedir, "config", "config.yaml")) as handle:
        if DATASET != yaml.safe_load(handle)["dataset"]:
            PAPER_TABLES = f"{RESULTS}/paper_tables"
SEQUENCES = config["sequences"]
TRAINING_SEQUENCES = config["training_sequences"]
DESCRIPTORS = VALIDATED_CONFIG.run_descriptor_names()
SCRIPTS = os.path.join(workflow.basedir, "workflow", "scripts")


wildcard_constraints:
    seq="|".join(SEQUENCES + TRAINING_SEQUENCES),
    descriptor="|".join(DESCRIPTORS),


def code(script):
    """Hash of the qcsa sources a script imports: a param, so code changes rerun its jobs."""
    return code_hash(os.path.join(SCRIPTS, script))


def sequence_dir(seq):
    return f"{RESULTS}/sequences/{seq}"


def horizon_name(horizon):
    """Folder and policy suffix of a horizon [n_min, n_max]: "h5-11"."""
    return f"h{horizon[0]}-{horizon[1]}"


def config_keys(section, *keys):
    """The named keys of one config section: a rule's params carry only what its job reads."""
    return {key: config[section][key] for key in keys}


def qcsa_settings(*keys, horizon=None):
    """The named keys of the qcsa config section, and ``horizon`` in place of the main one if given: a rule's
    params carry only what it reads, so that a delta override reruns admission but not calibration,
    proposals or the gate."""
    settings = {key: config["qcsa"][key] for key in keys}
    return settings if horizon is None else settings | {"horizon": horizon}


# ----------------------------------------------------------------------------- horizons (calibration)

MAIN_HORIZON = horizon_name(config["qcsa"]["horizon"])
# Every horizon the configured policies use: the main one and the sweep's.
HORIZONS = {horizon_name(h): h for h in [config["qcsa"]["horizon"], *config["sweeps"]["horizon"]]}

# ----------------------------------------------------------------------------- admission policies

# Factor policies of Top1+G-ICP and whether they apply the gate's fitness/RMSE decision.
TOP1_FACTOR_POLICIES = {"top1": True, "top1_gate_off": False}
# QCSA proposals per horizon: the representatives of every query whose best segment reaches the boundary
# of the loosest configured delta (main or sweep), so any delta up to it selects among pairs the gate has
# registered already: a delta override within that range reruns no proposal or gate job.
QCSA_PROPOSALS = {name: "qcsa" if name == MAIN_HORIZON else f"qcsa_{name}" for name in HORIZONS}
LOOSEST_DELTA = max([config["qcsa"]["delta"], *config["sweeps"]["delta"]])
# Sparse Top1+G-ICP policies (qcsa.admission.same_budget.SPARSE_TOP1_RULES): they cut Top1's gated factors
# and propose nothing, so they never reach the gate.
SPARSE_TOP1_POLICIES = ["top1_score", "top1_fitness", "top1_run_balanced"]
# Policies whose proposals the gate registers (read by gate.smk); the gate registers only pairs not cached.
PROPOSAL_POLICIES = ["top1", *QCSA_PROPOSALS.values(), "seqslam"]


def qcsa_variant(delta, horizon, gate_on):
    return {"delta": delta, "horizon": horizon, "gate_on": gate_on, "proposals": QCSA_PROPOSALS[horizon]}


# QCSA factor policies: the main operating point with the gate on and off, and the sensitivity sweep
# (one parameter at a time; a sweep value equal to the main one is the main policy).
QCSA_POLICIES = {
    "qcsa": qcsa_variant(config["qcsa"]["delta"], MAIN_HORIZON, True),
    "qcsa_gate_off": qcsa_variant(config["qcsa"]["delta"], MAIN_HORIZON, False),
}
DELTA_SWEEP = {
    delta: "qcsa" if delta == config["qcsa"]["delta"] else f"qcsa_delta{delta:g}" for delta in config["sweeps"]["delta"]
}
HORIZON_SWEEP = {name: QCSA_PROPOSALS[name] for name in map(horizon_name, config["sweeps"]["horizon"])}
QCSA_POLICIES |= {
    policy: qcsa_variant(delta, MAIN_HORIZON, True) for delta, policy in DELTA_SWEEP.items() if policy != "qcsa"
}
QCSA_POLICIES |= {
    policy: qcsa_variant(config["qcsa"]["delta"], name, True)
    for name, policy in HORIZON_SWEEP.items()
    if policy != "qcsa"
}
# LLR ablation stages of Table V (pair-level, before geometry), in stage order (qcsa.admission.llr_tests).
LLR_STAGES = ["llr_vanilla", "llr_hardneg", "llr_pair_quantile"]

# ----------------------------------------------------------------------------- tables

# Policy blocks of Table I, in column order (qcsa.report.lib_sparse.POLICY_BLOCKS names each one).
LIB_SPARSE_POLICIES = ["qcsa", "top1"]
# Rows of Table II, in row order (qcsa.report.icp_dependence.AUDIT_ROWS names each one).
ICP_DEPENDENCE_POLICIES = ["top1_gate_off", "top1", "qcsa_gate_off", "qcsa"]
# Table III rows in order: (param, value label, policy).
SENSITIVITY_ROWS = [("delta", f"{delta:.2f}", policy) for delta, policy in DELTA_SWEEP.items()] + [
    ("horizon", f"[{name[1:].replace('-', ',')}]", policy) for name, policy in HORIZON_SWEEP.items()
]
SENSITIVITY_POLICIES = [policy for _, _, policy in SENSITIVITY_ROWS]
# Rows of Table IV after the odometry-only row, in row order (qcsa.report.same_budget.METHOD_LABELS).
SAME_BUDGET_POLICIES = [*SPARSE_TOP1_POLICIES, "seqslam", "qcsa"]

# ----------------------------------------------------------------------------- studies beside the paper's tables

# Table VI (transfer_data.smk, transfer.smk): `transfer: null` runs no fixed-transfer study, and the claims of
# Table VI read "table not built".
TRANSFER_STUDY = config["transfer"] is not None
TRANSFER = f"{RESULTS}/transfer"
# Where the transfer sequences come from: None = the simulated bridge world (simulate_transfer_sequence, one per
# transfer.routes key); a reader section = recordings under its root (import_transfer_sequence, transfer.sequences).
TRANSFER_SOURCE = config["transfer"]["source"] if TRANSFER_STUDY else None
TRANSFER_SEQUENCES = VALIDATED_CONFIG.transfer.sequence_names if TRANSFER_STUDY else []
# The evaluations [query, database] (transfer.pairs), one "<query>__<database>" name each.
TRANSFER_PAIRS = config["transfer"]["pairs"] if TRANSFER_STUDY else []
TRANSFER_EVALUATIONS = [f"{query}__{database}" for query, database in TRANSFER_PAIRS]
# Keyframes a transfer sequence needs for one full segment (qcsa.transfer_anchors); a simulated route too short for
# them stops here, a recorded sequence in its import job before anything is written.
TRANSFER_MIN_KEYFRAMES = (
    minimum_transfer_keyframes(
        config["qcsa"]["horizon"][1],
        config["transfer"]["evaluation"]["segment_steps"],
        VALIDATED_CONFIG.transfer.anchors,
    )
    if TRANSFER_STUDY
    else 0
)
SIMULATED_TRANSFER_ROUTES = config["transfer"]["routes"] if TRANSFER_STUDY and TRANSFER_SOURCE is None else {}
for name, route in SIMULATED_TRANSFER_ROUTES.items():
    spacing = config["transfer"]["anchors"]["trajectory_spacing_m"]
    if route["length_m"] < (TRANSFER_MIN_KEYFRAMES - 1) * spacing:
        stop(
            f"config key 'transfer.routes.{name}.length_m': {route['length_m']:g} m, too short for one transfer "
            f"segment ({TRANSFER_MIN_KEYFRAMES} keyframes every {spacing:g} m = (qcsa.horizon[1] - 1) x the step of "
            "transfer.evaluation.segment_steps + 1)"
        )

# The study worlds and what each one is (the caption's words); the overlay of each is config/world_<name>.yaml.
WORLDS = {
    "ideal_repeats": "the former default: passes that repeat almost exactly (8 cm lateral offset, no heading jitter), "
    "2 cm range noise and 1 % dropouts, nothing moving or changing, longer routes with block laps",
    "label_reverse": "the default world with correct reverse-direction revisits counted as loops (labels rotation "
    "tolerance 180 deg: the sensor sees 360 deg)",
}
WORLD_DESCRIPTIONS = {"default": "the default world (config/config.yaml)", **WORLDS}

# The robust-back-end study (robust_backends.smk).
ROBUST_POLICIES = config["robust_backends"]["policies"]
FACTOR_POLICIES = [*TOP1_FACTOR_POLICIES, *QCSA_POLICIES, *SPARSE_TOP1_POLICIES, "seqslam"]
for policy in ROBUST_POLICIES:
    if policy not in FACTOR_POLICIES:
        stop(f"config key 'robust_backends.policies': no factor policy {policy!r} (one of {FACTOR_POLICIES})")
ROBUST_BACKENDS = config["robust_backends"]["backends"]
# The robust_backends keys each back end reads (qcsa.robust_backends): a parameter change reruns only its jobs.
ROBUST_BACKEND_KEYS = {
    "gaussian": [],
    "huber": ["huber_k"],
    "cauchy": ["cauchy_k"],
    "dcs": ["dcs_phi"],
    "gnc_tls": ["inlier_probability", "gnc_max_iterations"],
    "gnc_gm": ["inlier_probability", "gnc_max_iterations"],
    "pcm": ["inlier_probability"],
}
# The robust_backends keys the configured back ends read (a robust_backend job's params).
ROBUST_BACKEND_SETTINGS = config_keys(
    "robust_backends", *sorted({key for backend in ROBUST_BACKENDS for key in ROBUST_BACKEND_KEYS[backend]})
)

# The shipped checkpoints (train_weights.smk, outside `all`).
WEIGHTS_TRAINING = VALIDATED_CONFIG.weights_training
WEIGHTS_DIR = WEIGHTS_TRAINING.weights_dir
# Its routes by the family of their world: library (simulate_weights_sequence) or bridge (outdoor,
# simulate_weights_bridge_sequence); an overlay's null removes a route (config/weights_outdoor.yaml).
WEIGHTS_LIBRARY_ROUTES = WEIGHTS_TRAINING.route_names("library")
WEIGHTS_BRIDGE_ROUTES = WEIGHTS_TRAINING.route_names("bridge")
WEIGHTS_SEQUENCES = f"{RESULTS}/weights_training/sequences"
# Resumable training checkpoints (model, optimiser and RNG states) of train_weights_family.
WEIGHTS_RESUME = f"{RESULTS}/weights_checkpoints"

# ----------------------------------------------------------------------------- input and param functions

# Input, param and threads functions of the stage files (snakemake --lint wants functions apart from rules).
SOURCE = config["source"]


def odometry_file(wildcards):
    """The odometry trajectory of a real-data sequence: the configured pose file or KISS-ICP's output."""
    if SOURCE["odometry"]["kind"] == "kiss_icp":
        return f"{RESULTS}/odometry/{wildcards.seq}.tum"
    return str(source_path(parse_source(SOURCE), SOURCE["odometry"]["file"], wildcards.seq))


def min_keyframes(wildcards):
    """Keyframes an evaluation sequence needs for one full segment of the longest configured horizon (main
    or sweep) beyond the exclusion; a training sequence needs one."""
    if wildcards.seq not in SEQUENCES:
        return 1
    longest = max(horizon[1] for horizon in HORIZONS.values())
    return minimum_keyframes(config["retrieval"]["exclusion_frames"], longest)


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


@functools.cache
def _file_sha256(path):
    return file_sha256(path)


def configured_weights_sha256(wildcards):
    """SHA-256 of a learned family's configured checkpoint file (None without one): replacing the file reruns the
    extractions that read it."""
    weights = config["descriptors"][wildcards.descriptor]["params"].get("weights")
    return _file_sha256(weights) if is_learned(wildcards.descriptor) and weights else None


# A configured checkpoint's card (weights/<family>.json) before any job: an unreadable one stops the run naming it;
# a card of another file is a warning (the tables caption the file "modified", qcsa.descriptors.learned.checkpoints).
for name in DESCRIPTORS:
    weights = config["descriptors"][name]["params"].get("weights") if is_learned(name) else None
    try:
        mismatch = weights and read_card(weights) and card_mismatch(weights, _file_sha256(weights))
    except WeightsError as error:
        stop(error)
    if mismatch:
        print(f"warning: {weights}: {mismatch}, not this file's; its tables caption it 'modified'", file=sys.stderr)


def proposal_horizon(policy):
    """The horizon name of a QCSA proposal policy (QCSA_PROPOSALS)."""
    return next(h for h, p in QCSA_PROPOSALS.items() if p == policy)


def qcsa_budget_factors(wildcards):
    """QCSA's factors of the job's descriptor: their number is the same-budget rows' budget."""
    return f"{RESULTS}/factors/qcsa/{wildcards.descriptor}.parquet"


def gate_proposals(wildcards):
    """Proposal tables of every policy for the job's descriptor (PROPOSAL_POLICIES read at DAG time)."""
    return expand(f"{RESULTS}/proposals/{{policy}}/{wildcards.descriptor}.parquet", policy=PROPOSAL_POLICIES)


def gate_cache_dir(wildcards):
    """The gate job's cache folder, gate.cache_dir/<descriptor>/<seq> (relative to results/<dataset>/ unless
    absolute); None when gate.cache_dir is null (no cache: every proposed pair is registered)."""
    if config["gate"]["cache_dir"] is None:
        return None
    return os.path.join(RESULTS, config["gate"]["cache_dir"], wildcards.descriptor, wildcards.seq)


# The gate settings the factor, table and diagnostic jobs read: every key but cache_dir, which only says where
# the gate job keeps its registrations (so moving the cache reruns no job).
GATE_SETTINGS = {key: value for key, value in config["gate"].items() if key != "cache_dir"}

# ----------------------------------------------------------------------------- cluster resources

# mem_mb (MB) and runtime (minutes) of the non-local rules, for cluster executors (docs/cluster.md): 1.5 x the
# peak RSS and 10 x the wall time measured on the default run (results/<dataset>/benchmarks/), rounded up, at
# least 1000 MB and 10 minutes; jobs that hold N x N score matrices add the terms below.
MATRIX_BYTES_PER_PAIR = 40  # a score and a yaw matrix (float32) and their float64 working copies, per (q, t)
BLOCK_MEMORY_PER_DESCRIPTOR_BYTE = 40  # block-wise distances of a score-matrix job, per byte of its descriptors
SEQSLAM_BYTES_PER_BLOCK_PAIR = 130  # SeqSLAM's working rows of one query block (126 B measured, bench_score_scale.py)


def keyframe_count(path):
    """Keyframes of a keyframes table (its row count), a score file (rows of its top-M table) or a descriptor
    stack (its first axis), read without loading the data. A missing file raises FileNotFoundError naming it, which
    Snakemake shows as <TBD> in a dry run before the file exists; an unreadable one (truncated) raises
    QcsaFormatError naming it."""
    os.stat(path)
    try:
        if str(path).endswith(".parquet"):
            return pq.read_metadata(path).num_rows
        if str(path).endswith(".npz"):
            with np.load(path, allow_pickle=False) as arrays:
                return arrays["topm_idx"].shape[0]
        return np.load(path, mmap_mode="r", allow_pickle=False).shape[0]
    except Exception as error:  # pyarrow, zipfile and numpy raise several types for unreadable files
        reason = "not an array file" if "pickle" in str(error) else f"{type(error).__name__}: {error}"
        raise QcsaFormatError(f"{path}: not a readable file ({reason}); {REBUILD_HINT}") from None


def score_storage(n):
    """The storage, "dense" or "paths", of a within-sequence score file of n keyframes (scores.storage)."""
    return resolve_storage(config["scores"]["storage"], n, config["scores"]["dense_max_keyframes"])


def stored_score_pairs(n):
    """Pairs a within-sequence score file of n keyframes holds: n^2 when dense, the candidate-path positions
    (n top_m directions h_max) and the null sample with "paths" storage (qcsa.scores)."""
    if score_storage(n) == "dense":
        return n * n
    paths = score_paths()
    return n * config["retrieval"]["top_m"] * len(paths["directions"]) * paths["h_max"] + config["scores"]["null_pairs"]


def score_matrix_mem_mb(wildcards, input):
    """mem_mb of a (cross) score-matrix job: 1000 MB, the block distances over its descriptor stacks,
    MATRIX_BYTES_PER_PAIR per (query, database) pair it holds (a "paths" file: its stored pairs and one block of
    QUERY_BLOCK queries) and, within a sequence, SeqSLAM's rows of one block."""
    stacks = [input.queries, input.get("database", input.queries)]
    n = keyframe_count(stacks[0])
    if "database" in input.keys():
        pairs, seqslam_bytes = n * keyframe_count(stacks[1]), 0
    else:
        pairs = stored_score_pairs(n) + (QUERY_BLOCK * n if score_storage(n) == "paths" else 0)
        seqslam_bytes = SEQSLAM_BYTES_PER_BLOCK_PAIR * QUERY_BLOCK * n
    descriptor_bytes = sum(os.path.getsize(path) for path in set(stacks))
    block_bytes = BLOCK_MEMORY_PER_DESCRIPTOR_BYTE * descriptor_bytes + seqslam_bytes
    return 1000 + ceil((block_bytes + MATRIX_BYTES_PER_PAIR * pairs) / 1e6)


def score_paths():
    """What a "paths" score file covers (score_matrix): qcsa.directions and h_max, the largest n_max of
    qcsa.horizon and every sweeps.horizon."""
    horizons = [config["qcsa"]["horizon"], *config["sweeps"]["horizon"]]
    return {"directions": config["qcsa"]["directions"], "h_max": max(int(h[1]) for h in horizons)}


def score_files_mem_mb(wildcards, input):
    """mem_mb of a job that loads the within-sequence score files ``input.scores``: 1000 MB and
    MATRIX_BYTES_PER_PAIR per stored pair of every file (all held at once)."""
    pairs = sum(stored_score_pairs(keyframe_count(path)) for path in input.scores)
    return 1000 + ceil(MATRIX_BYTES_PER_PAIR * pairs / 1e6)


def gate_mem_mb(wildcards, input):
    """mem_mb of a gate job: 1000 MB and 1 MB per keyframe of its sequence (scans and registrations held)."""
    return 1000 + keyframe_count(input.keyframes)


# The files the resource functions read, where they exist, at the start: an unreadable one stops the run with one
# line naming it before any job (inside a resource function Snakemake would wrap the message in a traceback).
COUNTED_FILES = [
    *(f"{sequence_dir(seq)}/keyframes.parquet" for seq in SEQUENCES + TRAINING_SEQUENCES),
    *(f"{RESULTS}/descriptors/{d}/{seq}.npy" for d in DESCRIPTORS for seq in SEQUENCES),
    *(f"{RESULTS}/scores/{d}/{seq}.npz" for d in DESCRIPTORS for seq in SEQUENCES),
    *(f"{TRANSFER}/descriptors/{d}/{seq}.npy" for d in DESCRIPTORS for seq in TRANSFER_SEQUENCES),
]
for path in filter(os.path.exists, COUNTED_FILES):
    try:
        keyframe_count(path)
    except QcsaFormatError as error:
        stop(error)


# ----------------------------------------------------------------------------- functions of the studies


def transfer_anchors_file(query, database):
    """Anchors and anchor-pair labels of the transfer evaluation of ``query`` against ``database``."""
    return f"{TRANSFER}/anchors/{query}__{database}.npz"


def transfer_gate_cache_dir(wildcards):
    """The transfer gate job's cache folder, gate.cache_dir/transfer/<descriptor>/<query>__<database> (relative to
    results/<dataset>/ unless absolute); None when gate.cache_dir is null."""
    if config["gate"]["cache_dir"] is None:
        return None
    evaluation = f"{wildcards.query}__{wildcards.database}"
    return os.path.join(RESULTS, config["gate"]["cache_dir"], "transfer", wildcards.descriptor, evaluation)


def any_of(names):
    """A wildcard constraint matching exactly one of ``names``; none when the list is empty (an empty
    alternation would match every name)."""
    return "|".join(names) or "(?!)"


def weights_world(wildcards):
    """The world section of a weights-training route's world: simulation.world (library) or transfer.world
    (bridge), with the world's seed and layout keys in place."""
    world = WEIGHTS_TRAINING.sequences[wildcards.seq].world
    bridge = config["transfer"]["world"] if TRANSFER_STUDY else None
    return WEIGHTS_TRAINING.world_section(world, config["simulation"]["world"], bridge)


def weights_route(wildcards):
    """A weights-training route without its world: seed and length (library), a transfer.routes entry (bridge)."""
    return WEIGHTS_TRAINING.sequences[wildcards.seq].model_dump(exclude={"world"})


def weights_setup(wildcards):
    """Everything a learned family's shipped checkpoint depends on (qcsa.descriptors.learned.train_weights)."""
    return training_setup(VALIDATED_CONFIG, wildcards.descriptor).model_dump()


def weights_command(wildcards):
    """How to reproduce a checkpoint, for its card: the target and the config overlays of this run."""
    overlays = "".join(f" --configfile {path}" for path in workflow.overwrite_configfiles)
    return f"snakemake -j2{overlays} -- {WEIGHTS_DIR}/{wildcards.descriptor}.pt"


def world_config(name):
    """The full configuration of study world ``name``: config/world_<name>.yaml merged onto config/config.yaml
    (qcsa.report.claims_worlds.world_run_config; read when a job of that world is scheduled, so a broken overlay
    stops only the study)."""
    paths = [os.path.join(workflow.basedir, "config", f) for f in ("config.yaml", f"world_{name}.yaml")]
    base, overlay = (resolve_repository_weights(yaml.safe_load(open(path))) for path in paths)
    warn_world_overrides()
    return world_run_config(base, overlay, name)


@functools.cache
def warn_world_overrides():
    """Say once, when the worlds study is scheduled, which of this run's --configfile / --config keys the study
    worlds do not see (each runs config/config.yaml and its own overlay only)."""
    ignored = sorted(workflow.config_settings.overwrite_config)
    if ignored:
        print(
            f"warning: the study worlds run config/config.yaml with their config/world_<name>.yaml only: this run's "
            f"settings of {', '.join(ignored)} (--configfile, --config) apply to the default block alone",
            file=sys.stderr,
        )


def world_settings(key):
    """A config section per block of the worlds table: this run's (``default``) and each study world's."""
    return lambda wildcards: {"default": config[key], **{name: world_config(name)[key] for name in WORLDS}}
