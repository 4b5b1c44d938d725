# The input, param and resource functions of the stage files (snakemake --lint wants functions apart from rules),
# and the constants only they read. Included right after common.smk, whose names they use.

import yaml

from qcsa.descriptors.learned.training_config import training_setup
from qcsa.io.sources import source_path
from qcsa.pipeline.startup import resolve_repository_weights
from qcsa.pipeline.worlds import WORLDS, world_run_config

# ----------------------------------------------------------------------------- data.smk

SOURCE = config["source"]


def odometry_file(wildcards):
    """The odometry trajectory of a real-data sequence: the configured pose file or KISS-ICP's output."""
    if SOURCE["odometry"]["kind"] == "kiss_icp":
        return f"{RESULTS}/odometry/{wildcards.seq}.tum"
    return str(source_path(parse_source(SOURCE), SOURCE["odometry"]["file"], wildcards.seq))


# ----------------------------------------------------------------------------- admission.smk, gate.smk, transfer.smk


def one_family_score_files_mem_mb(wildcards, input):
    """mem_mb of a job that holds one family's within-sequence score files at a time (the first family's)."""
    return resources.score_files_mem_mb(
        SCORE_LAYOUT, [resources.keyframe_count(p) for p in input.scores[: len(SEQUENCES)]]
    )


def gate_proposals(wildcards):
    """Proposal tables of every policy for the job's descriptor (PLAN.proposal_policies)."""
    return expand(f"{RESULTS}/proposals/{{policy}}/{wildcards.descriptor}.parquet", policy=PLAN.proposal_policies)


def gate_cache_dir(wildcards):
    """The gate job's cache folder, gate.cache_dir/<descriptor>/<seq> (None without a cache)."""
    return gate_cache_folder(wildcards.descriptor, wildcards.seq)


def transfer_gate_cache_dir(wildcards):
    """The transfer gate job's cache folder, gate.cache_dir/transfer/<descriptor>/<query>__<database>."""
    return gate_cache_folder("transfer", wildcards.descriptor, f"{wildcards.query}__{wildcards.database}")


def transfer_anchors_file(query, database):
    """Anchors and anchor-pair labels of the transfer evaluation of ``query`` against ``database``."""
    return f"{TRANSFER}/anchors/{query}__{database}.npz"


# ----------------------------------------------------------------------------- train_weights.smk (outside `all`)

WEIGHTS_TRAINING = VALIDATED_CONFIG.weights_training
WEIGHTS_DIR = WEIGHTS_TRAINING.weights_dir
# Its routes by the family of their world: library (simulate_weights_sequence) or bridge (outdoor,
# simulate_weights_bridge_sequence); an overlay's null removes a route (config/weights_outdoor.yaml).
WEIGHTS_LIBRARY_ROUTES = WEIGHTS_TRAINING.route_names("library")
WEIGHTS_BRIDGE_ROUTES = WEIGHTS_TRAINING.route_names("bridge")
WEIGHTS_SEQUENCES = f"{RESULTS}/weights_training/sequences"
# Resumable training checkpoints (model, optimiser and RNG states) of train_weights_family.
WEIGHTS_RESUME = f"{RESULTS}/weights_checkpoints"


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


# ----------------------------------------------------------------------------- worlds.smk (outside `all`)


def world_config(name):
    """The full configuration of study world ``name``: config/world_<name>.yaml merged onto config/config.yaml
    (qcsa.pipeline.worlds.world_run_config; read when a job of that world is scheduled, so a broken overlay
    stops only the study)."""
    paths = [os.path.join(workflow.basedir, "config", f) for f in ("config.yaml", f"world_{name}.yaml")]
    base, overlay = (resolve_repository_weights(yaml.safe_load(open(path)), workflow.basedir) for path in paths)
    warn_world_overrides()
    try:
        return world_run_config(base, overlay, name)
    except ValueError as error:  # ConfigError too: one line naming the overlay, not a wrapped traceback
        stop(error)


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
