# The shipped checkpoints (weights/README.md): `snakemake -j2 train_weights` simulates the weights_training routes
# and trains every learned family to early stopping on the held-out ones. Not an input of `all`. With
# --configfile config/weights_outdoor.yaml: the outdoor protocol (bridge worlds, weights/outdoor/).

# WEIGHTS_* and the weights_* functions are in inputs.smk.
LEARNED_DESCRIPTORS = [name for name in DESCRIPTORS if is_learned(name)]


rule simulate_weights_sequence:
    """Ray-cast one weights-training route in its world (never the evaluation world)."""
    output:
        keyframes=f"{WEIGHTS_SEQUENCES}/{{seq}}/keyframes.parquet",
        scans=directory(f"{WEIGHTS_SEQUENCES}/{{seq}}/scans"),
    log:
        f"{LOGS}/simulate_weights_sequence/{{seq}}.log",
    benchmark:
        f"{BENCHMARKS}/simulate_weights_sequence/{{seq}}.tsv"
    wildcard_constraints:
        seq=any_of(WEIGHTS_LIBRARY_ROUTES),
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=1500,
        runtime=10,
    params:
        world=weights_world,
        world_seed=lambda wc: weights_world(wc)["seed"],
        lidar=config["simulation"]["lidar"],
        route=config["simulation"]["route"],
        route_spec=weights_route,
        odometry=config["simulation"]["odometry"],
        keyframes=config["keyframes"],
        min_keyframes=1,
        code=code("simulate_sequence.py"),
    script:
        "../scripts/simulate_sequence.py"


rule simulate_weights_bridge_sequence:
    """Ray-cast one weights-training drive in its outdoor bridge world (never the Table VI bridge), keyframed as
    the transfer sequences are."""
    output:
        keyframes=f"{WEIGHTS_SEQUENCES}/{{seq}}/keyframes.parquet",
        scans=directory(f"{WEIGHTS_SEQUENCES}/{{seq}}/scans"),
    log:
        f"{LOGS}/simulate_weights_bridge_sequence/{{seq}}.log",
    benchmark:
        f"{BENCHMARKS}/simulate_weights_bridge_sequence/{{seq}}.tsv"
    wildcard_constraints:
        seq=any_of(WEIGHTS_BRIDGE_ROUTES),
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=1500,
        runtime=10,
    params:
        world=weights_world,
        drive=config["transfer"]["drive"] if TRANSFER_STUDY else None,
        route_spec=weights_route,
        trajectory_spacing_m=config["transfer"]["anchors"]["trajectory_spacing_m"] if TRANSFER_STUDY else None,
        lidar=config["simulation"]["lidar"],
        odometry=config["simulation"]["odometry"],
        code=code("simulate_transfer_sequence.py"),
    script:
        "../scripts/simulate_transfer_sequence.py"


rule train_weights_family:
    """Train one learned family to early stopping on held-out recall@1: checkpoint, card and curves (resumable)."""
    input:
        sequences=expand(f"{WEIGHTS_SEQUENCES}/{{seq}}/keyframes.parquet", seq=WEIGHTS_TRAINING.sequences),
    output:
        weights=f"{WEIGHTS_DIR}/{{descriptor}}.pt",
        card=f"{WEIGHTS_DIR}/{{descriptor}}.json",
        figure=f"{WEIGHTS_DIR}/{{descriptor}}.png",
    log:
        f"{LOGS}/train_weights/{{descriptor}}.log",
    benchmark:
        f"{BENCHMARKS}/train_weights/{{descriptor}}.tsv"
    wildcard_constraints:
        descriptor="|".join(LEARNED_DESCRIPTORS),
    conda:
        "../envs/qcsa.yaml"
    threads: descriptor_threads
    resources:
        mem_mb=8000,
        runtime=24 * 60,
    params:
        setup=weights_setup,
        resume_dir=WEIGHTS_RESUME,
        command=weights_command,
        code=code("train_weights.py"),
    script:
        "../scripts/train_weights.py"


rule train_weights:
    """Every learned family's shipped checkpoint and card."""
    input:
        expand(rules.train_weights_family.output, descriptor=LEARNED_DESCRIPTORS),


localrules:
    train_weights,
