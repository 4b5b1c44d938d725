# Figures (docs/architecture.md): the dataset, score distributions, LLR maps and optimised trajectories.


rule dataset_figures:
    """Reference trajectories with reference loop segments, and a top view of the world."""
    input:
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=SEQUENCES),
        labels=expand(f"{RESULTS}/labels/{{seq}}.npz", seq=SEQUENCES),
    output:
        trajectories=f"{RESULTS}/figures/reference_trajectories.png",
        world=f"{RESULTS}/figures/world_top_view.png",
    log:
        f"{LOGS}/dataset_figures.log",
    params:
        sequences=SEQUENCES,
        world=config["simulation"]["world"],
        code=code("dataset_figures.py"),
    message:
        "--- Drawing the dataset figures."
    script:
        "../scripts/dataset_figures.py"


rule score_distributions:
    """Top-M scores at reference-positive vs hard-negative cluster pairs, and at all reference loops."""
    input:
        scores=expand(f"{RESULTS}/scores/{{descriptor}}/{{seq}}.npz", seq=SEQUENCES, allow_missing=True),
        labels=expand(f"{RESULTS}/labels/{{seq}}.npz", seq=SEQUENCES),
    output:
        f"{RESULTS}/figures/score_distributions/{{descriptor}}.png",
    log:
        f"{LOGS}/score_distributions/{{descriptor}}.log",
    params:
        sequences=SEQUENCES,
        min_cluster_gap=config["labels"]["hard_negative_min_cluster_gap"],
        code=code("score_distributions.py"),
    message:
        "--- Drawing the score distributions of {wildcards.descriptor}."
    script:
        "../scripts/score_distributions.py"


rule llr_figure:
    """Per descriptor: f+, f_HN and the clipped LLR map of every fold at the main horizon."""
    input:
        expand(
            f"{RESULTS}/calibration/{{descriptor}}/{MAIN_HORIZON}/fold-{{seq}}.npz", seq=SEQUENCES, allow_missing=True
        ),
    output:
        f"{RESULTS}/figures/llr/{{descriptor}}.png",
    log:
        f"{LOGS}/llr_figure/{{descriptor}}.log",
    params:
        sequences=SEQUENCES,
        code=code("llr_figure.py"),
    message:
        "--- Drawing the LLR maps of {wildcards.descriptor}."
    script:
        "../scripts/llr_figure.py"


rule trajectory_figures:
    """Per sequence: reference, odometry-only and optimised trajectories of one policy, false factors in red."""
    input:
        # Descriptor order is params.descriptors, sequence order params.sequences.
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=SEQUENCES),
        odometry=f"{RESULTS}/pgo/odometry.parquet",
        trajectories=expand(
            f"{RESULTS}/pgo/{{policy}}/{{descriptor}}.parquet", descriptor=DESCRIPTORS, allow_missing=True
        ),
        factors=expand(
            f"{RESULTS}/factors/{{policy}}/{{descriptor}}.parquet", descriptor=DESCRIPTORS, allow_missing=True
        ),
    output:
        expand(f"{RESULTS}/figures/trajectories/{{policy}}/{{seq}}.png", seq=SEQUENCES, allow_missing=True),
    log:
        f"{LOGS}/trajectory_figures/{{policy}}.log",
    wildcard_constraints:
        policy="[A-Za-z0-9][A-Za-z0-9_.-]*",
    params:
        sequences=SEQUENCES,
        descriptors=DESCRIPTORS,
        labels=config["labels"],
        code=code("trajectory_figures.py"),
    message:
        "--- Drawing the {wildcards.policy} trajectories."
    script:
        "../scripts/trajectory_figures.py"


localrules:
    dataset_figures,
    score_distributions,
    llr_figure,
