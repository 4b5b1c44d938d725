# Global descriptors and score matrices (docs/architecture.md): training of the learned families, one
# descriptor per keyframe, within- and cross-sequence score matrices.

from qcsa.descriptors.registry import plugin_module, resolve_kind
from qcsa.provenance import module_provenance

SEQUENCE_NAMES = "|".join(SEQUENCES + TRAINING_SEQUENCES)


def is_learned(descriptor):
    """Whether a configured family is a network with weights (qcsa.descriptors.learned)."""
    return getattr(resolve_kind(config["descriptors"][descriptor]["kind"]), "learned", False)


def descriptor_code(script_hash, descriptor):
    """A rule's code param: ``script_hash`` (code() of its script), and for a plugin kind also its module's hash
    or package version (qcsa.provenance.module_provenance), so editing a plugin reruns the jobs that run it."""
    plugin = plugin_module(config["descriptors"][descriptor]["kind"])
    return script_hash if plugin is None else f"{script_hash}+{module_provenance(plugin)}"


EXTRACT_CODE = code("extract_descriptors.py")
SCORE_CODE = code("score_matrix.py")


def descriptor_threads(wildcards):
    """A learned family's configured torch threads; 1 for the others (Snakemake caps it at --cores)."""
    return config["descriptors"][wildcards.descriptor]["params"]["threads"] if is_learned(wildcards.descriptor) else 1


def descriptor_weights(wildcards):
    """{weights: checkpoint} of a learned family (the configured file, or the trained one if null); {} otherwise."""
    if not is_learned(wildcards.descriptor):
        return {}
    weights = config["descriptors"][wildcards.descriptor]["params"]["weights"]
    return {"weights": weights if weights is not None else f"{RESULTS}/models/{wildcards.descriptor}.pt"}


rule train_descriptor:
    """Train a learned family with weights: null on the training sequences (never the evaluation ones)."""
    input:
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=TRAINING_SEQUENCES),
        scans=expand(f"{RESULTS}/sequences/{{seq}}/scans", seq=TRAINING_SEQUENCES),
    output:
        model=f"{RESULTS}/models/{{descriptor}}.pt",
        losses=f"{RESULTS}/models/{{descriptor}}.training.json",
        figure=f"{RESULTS}/figures/training/{{descriptor}}.png",
    log:
        f"{LOGS}/train_descriptor/{{descriptor}}.log",
    benchmark:
        f"{BENCHMARKS}/train_descriptor/{{descriptor}}.tsv"
    threads: descriptor_threads
    params:
        entry=lambda wc: config["descriptors"][wc.descriptor],
        sequences=TRAINING_SEQUENCES,
        code=code("train_descriptor.py"),
    message:
        "--- Training {wildcards.descriptor} on {params.sequences}."
    script:
        "../scripts/train_descriptor.py"


rule extract_descriptors:
    """One descriptor per keyframe scan of one sequence, the extraction time per scan and the weights used."""
    input:
        unpack(descriptor_weights),
        keyframes=f"{RESULTS}/sequences/{{seq}}/keyframes.parquet",
        scans=f"{RESULTS}/sequences/{{seq}}/scans",
    output:
        descriptors=f"{RESULTS}/descriptors/{{descriptor}}/{{seq}}.npy",
        timing=f"{RESULTS}/descriptors/{{descriptor}}/{{seq}}.timing.json",
    log:
        f"{LOGS}/extract_descriptors/{{descriptor}}/{{seq}}.log",
    benchmark:
        f"{BENCHMARKS}/extract_descriptors/{{descriptor}}/{{seq}}.tsv"
    threads: descriptor_threads
    params:
        entry=lambda wc: config["descriptors"][wc.descriptor],
        code=lambda wc: descriptor_code(EXTRACT_CODE, wc.descriptor),
    message:
        "--- Extracting {wildcards.descriptor} descriptors of {wildcards.seq}."
    script:
        "../scripts/extract_descriptors.py"


rule score_matrix:
    """Within-sequence score matrix (valid for t <= q - exclusion) with top-M candidates and yaw."""
    input:
        queries=f"{RESULTS}/descriptors/{{descriptor}}/{{seq}}.npy",
    output:
        scores=f"{RESULTS}/scores/{{descriptor}}/{{seq}}.npz",
        timing=f"{RESULTS}/scores/{{descriptor}}/{{seq}}.timing.json",
    log:
        f"{LOGS}/score_matrix/{{descriptor}}/{{seq}}.log",
    benchmark:
        f"{BENCHMARKS}/score_matrix/{{descriptor}}/{{seq}}.tsv"
    threads: 2
    params:
        entry=lambda wc: config["descriptors"][wc.descriptor],
        retrieval=config["retrieval"],
        code=lambda wc: descriptor_code(SCORE_CODE, wc.descriptor),
    message:
        "--- Scoring {wildcards.descriptor} on {wildcards.seq}."
    script:
        "../scripts/score_matrix.py"


rule cross_score_matrix:
    """Queries of one sequence against every keyframe of another (for transfer experiments)."""
    input:
        queries=f"{RESULTS}/descriptors/{{descriptor}}/{{query_seq}}.npy",
        database=f"{RESULTS}/descriptors/{{descriptor}}/{{database_seq}}.npy",
    output:
        scores=f"{RESULTS}/scores/{{descriptor}}/cross/{{query_seq}}/{{database_seq}}.npz",
        timing=f"{RESULTS}/scores/{{descriptor}}/cross/{{query_seq}}/{{database_seq}}.timing.json",
    log:
        f"{LOGS}/cross_score_matrix/{{descriptor}}/{{query_seq}}/{{database_seq}}.log",
    benchmark:
        f"{BENCHMARKS}/cross_score_matrix/{{descriptor}}/{{query_seq}}/{{database_seq}}.tsv"
    wildcard_constraints:
        query_seq=SEQUENCE_NAMES,
        database_seq=SEQUENCE_NAMES,
    threads: 2
    params:
        entry=lambda wc: config["descriptors"][wc.descriptor],
        retrieval=config["retrieval"],
        code=lambda wc: descriptor_code(SCORE_CODE, wc.descriptor),
    message:
        "--- Scoring {wildcards.descriptor} queries of {wildcards.query_seq} against {wildcards.database_seq}."
    script:
        "../scripts/score_matrix.py"
