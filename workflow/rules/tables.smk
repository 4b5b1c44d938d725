# Tables (LaTeX for the paper, tidy CSV) and figures.


rule dataset_table:
    """Per-sequence statistics of the evaluation dataset."""
    input:
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=SEQUENCES),
        labels=expand(f"{RESULTS}/labels/{{seq}}.npz", seq=SEQUENCES),
        scores=expand(
            f"{RESULTS}/scores/{config['aliasing']['descriptor']}/{{seq}}.npz", seq=SEQUENCES
        ),
    output:
        tex=f"{PAPER_TABLES}/dataset.tex",
        csv=f"{RESULTS}/tables/dataset.csv",
    params:
        sequences=SEQUENCES,
        dataset=DATASET,
        aliasing=config["aliasing"],
        code=code("dataset_table.py"),
    log:
        f"{LOGS}/dataset_table.log",
    message:
        "--- Writing the dataset table."
    script:
        "../scripts/dataset_table.py"


rule dataset_figures:
    """Reference trajectories with reference loop segments, and a top view of the world."""
    input:
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=SEQUENCES),
        labels=expand(f"{RESULTS}/labels/{{seq}}.npz", seq=SEQUENCES),
    output:
        trajectories=f"{RESULTS}/figures/reference_trajectories.png",
        world=f"{RESULTS}/figures/world_top_view.png",
    params:
        sequences=SEQUENCES,
        world=config["simulation"]["world"],
        code=code("dataset_figures.py"),
    log:
        f"{LOGS}/dataset_figures.log",
    message:
        "--- Drawing the dataset figures."
    script:
        "../scripts/dataset_figures.py"


localrules:
    all,
    dataset_table,
    dataset_figures,
