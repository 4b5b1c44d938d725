# Figures (docs/architecture.md): the dataset, score distributions, LLR maps and optimised trajectories.


rule dataset_figures:
    """Reference trajectories with reference loop segments, and a top view of the world."""
    input:
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=SEQUENCES),
        labels=expand(f"{RESULTS}/labels/{{seq}}.npz", seq=SEQUENCES),
    output:
        trajectories=report(
            f"{RESULTS}/figures/reference_trajectories.png",
            caption="../../report/reference_trajectories.rst",
            category="Dataset",
            subcategory="Table",
            labels={"item": "reference trajectories"},
        ),
        world=report(
            f"{RESULTS}/figures/world_top_view.png",
            caption="../../report/world_top_view.rst",
            category="Dataset",
            subcategory="Table",
            labels={"item": "world top view"},
        ),
    log:
        f"{LOGS}/dataset_figures.log",
    conda:
        "../envs/qcsa.yaml"
    params:
        sequences=SEQUENCES,
        world=config["simulation"]["world"],
        code=code("dataset_figures.py"),
    script:
        "../scripts/dataset_figures.py"


rule score_distributions:
    """Top-M scores at reference-positive vs hard-negative cluster pairs, and at all reference loops."""
    input:
        scores=expand(f"{RESULTS}/scores/{{descriptor}}/{{seq}}.npz", seq=SEQUENCES, allow_missing=True),
        labels=expand(f"{RESULTS}/labels/{{seq}}.npz", seq=SEQUENCES),
    output:
        report(
            f"{RESULTS}/figures/score_distributions/{{descriptor}}.png",
            caption="../../report/score_distributions.rst",
            category="Retrieval",
            subcategory="{descriptor}",
            labels={"item": "score distributions"},
        ),
    log:
        f"{LOGS}/score_distributions/{{descriptor}}.log",
    conda:
        "../envs/qcsa.yaml"
    params:
        sequences=SEQUENCES,
        min_cluster_gap=config["labels"]["hard_negative_min_cluster_gap"],
        code=code("score_distributions.py"),
    script:
        "../scripts/score_distributions.py"


rule llr_figure:
    """Per descriptor: f+, f_HN and the clipped LLR map of every fold at the main horizon."""
    input:
        expand(
            f"{RESULTS}/calibration/{{descriptor}}/{MAIN_HORIZON}/fold-{{seq}}.npz", seq=SEQUENCES, allow_missing=True
        ),
    output:
        report(
            f"{RESULTS}/figures/llr/{{descriptor}}.png",
            caption="../../report/llr.rst",
            category="Calibration",
            subcategory="{descriptor}",
            labels={"item": "LLR maps"},
        ),
    log:
        f"{LOGS}/llr_figure/{{descriptor}}.log",
    conda:
        "../envs/qcsa.yaml"
    params:
        sequences=SEQUENCES,
        code=code("llr_figure.py"),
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
        [
            report(
                f"{RESULTS}/figures/trajectories/{{policy}}/{seq}.png",
                caption="../../report/trajectories.rst",
                category="Table I: loop admission",
                subcategory="Trajectories {policy}",
                labels={"item": "trajectories", "sequence": seq},
            )
            for seq in SEQUENCES
        ],
    log:
        f"{LOGS}/trajectory_figures/{{policy}}.log",
    wildcard_constraints:
        policy="[A-Za-z0-9][A-Za-z0-9_.-]*",
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        sequences=SEQUENCES,
        descriptors=DESCRIPTORS,
        labels=config["labels"],
        code=code("trajectory_figures.py"),
    script:
        "../scripts/trajectory_figures.py"


localrules:
    dataset_figures,
    score_distributions,
    llr_figure,
