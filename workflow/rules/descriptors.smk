# Global descriptors and score matrices (docs/architecture.md): training of the learned families, one
# descriptor per keyframe, within- and cross-sequence score matrices.

# is_learned, descriptor_code, descriptor_threads and descriptor_weights are in common.smk.

SEQUENCE_NAMES = "|".join(SEQUENCES + TRAINING_SEQUENCES)


rule train_descriptor:
    """Train a learned family with weights: null on the training sequences (never the evaluation ones)."""
    input:
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=TRAINING_SEQUENCES),
        scans=expand(f"{RESULTS}/sequences/{{seq}}/scans", seq=TRAINING_SEQUENCES),
    output:
        model=f"{RESULTS}/models/{{descriptor}}.pt",
        losses=f"{RESULTS}/models/{{descriptor}}.training.json",
        figure=report(
            f"{RESULTS}/figures/training/{{descriptor}}.png",
            caption="../../report/training.rst",
            category="Retrieval",
            subcategory="{descriptor}",
            labels={"item": "training loss"},
        ),
    log:
        f"{LOGS}/train_descriptor/{{descriptor}}.log",
    benchmark:
        f"{BENCHMARKS}/train_descriptor/{{descriptor}}.tsv"
    conda:
        "../envs/qcsa.yaml"
    threads: descriptor_threads
    resources:
        mem_mb=2500,
        runtime=40,
    params:
        entry=lambda wc: config["descriptors"][wc.descriptor],
        sequences=TRAINING_SEQUENCES,
        code=code("train_descriptor.py"),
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
    conda:
        "../envs/qcsa.yaml"
    threads: descriptor_threads
    resources:
        mem_mb=1800,
        runtime=20,
    params:
        entry=lambda wc: config["descriptors"][wc.descriptor],
        weights_sha256=configured_weights_sha256,
        code=lambda wc: descriptor_code(EXTRACT_CODE, wc.descriptor),
    script:
        "../scripts/extract_descriptors.py"


rule score_matrix:
    """Within-sequence scores (valid for t <= q - exclusion) with top-M candidates and yaw: the dense matrices,
    or with scores.storage "paths" only the top-M, candidate-path and null-sample pairs; and SeqSLAM's match per
    query on the same scores (its search reads every pair, so it runs here for either storage)."""
    input:
        queries=f"{RESULTS}/descriptors/{{descriptor}}/{{seq}}.npy",
    output:
        scores=f"{RESULTS}/scores/{{descriptor}}/{{seq}}.npz",
        seqslam=f"{RESULTS}/scores/{{descriptor}}/{{seq}}.seqslam.parquet",
        timing=f"{RESULTS}/scores/{{descriptor}}/{{seq}}.timing.json",
    log:
        f"{LOGS}/score_matrix/{{descriptor}}/{{seq}}.log",
    benchmark:
        f"{BENCHMARKS}/score_matrix/{{descriptor}}/{{seq}}.tsv"
    conda:
        "../envs/qcsa.yaml"
    # One thread: a score job is mostly process start and one-thread scoring (LiDAR Iris alone gains from a
    # second thread), so -j2 runs two side by side; `snakemake --set-threads <rule>=N` raises it.
    threads: 1
    resources:
        mem_mb=score_matrix_mem_mb,
        runtime=10,
    params:
        entry=lambda wc: config["descriptors"][wc.descriptor],
        retrieval=config["retrieval"],
        scores=config["scores"],
        paths={"directions": config["qcsa"]["directions"], "h_max": SCORE_LAYOUT.h_max},
        seqslam=config["seqslam"],
        code=lambda wc: descriptor_code(SCORE_CODE, wc.descriptor),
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
    conda:
        "../envs/qcsa.yaml"
    # One thread: a score job is mostly process start and one-thread scoring (LiDAR Iris alone gains from a
    # second thread), so -j2 runs two side by side; `snakemake --set-threads <rule>=N` raises it.
    threads: 1
    resources:
        mem_mb=score_matrix_mem_mb,
        runtime=10,
    params:
        entry=lambda wc: config["descriptors"][wc.descriptor],
        retrieval=config["retrieval"],
        code=lambda wc: descriptor_code(SCORE_CODE, wc.descriptor),
    script:
        "../scripts/score_matrix.py"
