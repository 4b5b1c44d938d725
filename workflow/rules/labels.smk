# Reference labels (paper Sec. IV-B).


rule reference_labels:
    """Reference loop pairs, motion clusters and reference segments of one sequence."""
    input:
        keyframes=f"{RESULTS}/sequences/{{seq}}/keyframes.parquet",
    output:
        f"{RESULTS}/labels/{{seq}}.npz",
    log:
        f"{LOGS}/reference_labels/{{seq}}.log",
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        labels=config["labels"],
        code=code("reference_labels.py"),
    script:
        "../scripts/reference_labels.py"
