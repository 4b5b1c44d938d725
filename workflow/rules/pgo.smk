# SE(2) pose graphs of every factor policy and their metrics records (paper Sec. IV-B; docs/architecture.md),
# and the odometry-only reference.


rule pgo:
    """Pose graphs of one policy for every descriptor on every evaluation sequence, and their metrics.

    One job per policy, not per (policy, descriptor): a graph takes milliseconds, the job's start-up seconds.
    """
    input:
        # Descriptor order is params.descriptors; sequence order params.sequences.
        factors=expand(
            f"{RESULTS}/factors/{{policy}}/{{descriptor}}.parquet", descriptor=DESCRIPTORS, allow_missing=True
        ),
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=SEQUENCES),
        labels=expand(f"{RESULTS}/labels/{{seq}}.npz", seq=SEQUENCES),
    output:
        trajectories=expand(
            f"{RESULTS}/pgo/{{policy}}/{{descriptor}}.parquet", descriptor=DESCRIPTORS, allow_missing=True
        ),
        metrics=expand(f"{RESULTS}/metrics/{{policy}}/{{descriptor}}.json", descriptor=DESCRIPTORS, allow_missing=True),
    log:
        f"{LOGS}/pgo/{{policy}}.log",
    benchmark:
        f"{BENCHMARKS}/pgo/{{policy}}.tsv"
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
        pgo=config["pgo"],
        labels=config["labels"],
        diagnostics=config_keys("diagnostics", "harmful_error_m", "harmful_error_deg"),
        code=code("pgo.py"),
    script:
        "../scripts/pgo.py"


rule odometry_pgo:
    """The odometry-only reference: pose graphs without loop factors, and their ATE."""
    input:
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=SEQUENCES),
    output:
        trajectories=f"{RESULTS}/pgo/odometry.parquet",
        metrics=f"{RESULTS}/metrics/odometry.json",
    log:
        f"{LOGS}/odometry_pgo.log",
    conda:
        "../envs/qcsa.yaml"
    params:
        sequences=SEQUENCES,
        pgo=config["pgo"],
        code=code("odometry_pgo.py"),
    script:
        "../scripts/odometry_pgo.py"


localrules:
    odometry_pgo,
