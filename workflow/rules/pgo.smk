# SE(2) pose graphs, metrics (paper Sec. IV-B), the Top1 half of Table I, Table II and trajectory figures.
# Needs admission.smk (TOP1_FACTOR_POLICIES).

# Policy blocks of Table I, in column order (qcsa.report.lib_sparse.POLICY_BLOCKS names each one).
LIB_SPARSE_POLICIES = ["qcsa", "top1"]
# Rows of Table II, in row order (qcsa.report.icp_dependence.AUDIT_ROWS names each one).
ICP_DEPENDENCE_POLICIES = ["top1_gate_off", "top1", "qcsa_gate_off", "qcsa"]


rule pgo:
    """Pose graphs of one policy for every descriptor on every evaluation sequence, and their metrics.

    One job per policy, not per (policy, descriptor): a graph takes milliseconds, the job's start-up seconds.
    """
    input:
        # Descriptor order is params.descriptors; sequence order params.sequences.
        factors=expand(f"{RESULTS}/factors/{{policy}}/{{descriptor}}.parquet", descriptor=DESCRIPTORS, allow_missing=True),
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=SEQUENCES),
        labels=expand(f"{RESULTS}/labels/{{seq}}.npz", seq=SEQUENCES),
    output:
        trajectories=expand(f"{RESULTS}/pgo/{{policy}}/{{descriptor}}.parquet", descriptor=DESCRIPTORS, allow_missing=True),
        metrics=expand(f"{RESULTS}/metrics/{{policy}}/{{descriptor}}.json", descriptor=DESCRIPTORS, allow_missing=True),
    wildcard_constraints:
        policy="[A-Za-z0-9][A-Za-z0-9_.-]*",
    params:
        sequences=SEQUENCES,
        descriptors=DESCRIPTORS,
        pgo=config["pgo"],
        labels=config["labels"],
        code=code("pgo.py"),
    log:
        f"{LOGS}/pgo/{{policy}}.log",
    benchmark:
        f"{BENCHMARKS}/pgo/{{policy}}.tsv"
    message:
        "--- Optimising the {wildcards.policy} pose graphs."
    script:
        "../scripts/pgo.py"


rule odometry_pgo:
    """The odometry-only reference: pose graphs without loop factors, and their ATE."""
    input:
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=SEQUENCES),
    output:
        trajectories=f"{RESULTS}/pgo/odometry.parquet",
        metrics=f"{RESULTS}/metrics/odometry.json",
    params:
        sequences=SEQUENCES,
        pgo=config["pgo"],
        code=code("odometry_pgo.py"),
    log:
        f"{LOGS}/odometry_pgo.log",
    message:
        "--- Optimising the odometry-only pose graphs."
    script:
        "../scripts/odometry_pgo.py"


rule lib_sparse_table:
    """Table I: loop-factor admission and PGO outcome per descriptor, aggregate and odometry only."""
    input:
        # Policy outermost, then descriptor: the script relies on this order.
        metrics=expand(
            f"{RESULTS}/metrics/{{policy}}/{{descriptor}}.json", policy=LIB_SPARSE_POLICIES, descriptor=DESCRIPTORS
        ),
        odometry=f"{RESULTS}/metrics/odometry.json",
    output:
        tex=f"{PAPER_TABLES}/lib_sparse.tex",
        csv=f"{RESULTS}/tables/lib_sparse.csv",
    params:
        policies=LIB_SPARSE_POLICIES,
        descriptors=DESCRIPTORS,
        gate=config["gate"],
        labels=config["labels"],
        code=code("lib_sparse_table.py"),
    log:
        f"{LOGS}/lib_sparse_table.log",
    message:
        "--- Writing the loop-admission table (Table I)."
    script:
        "../scripts/lib_sparse_table.py"


rule icp_dependence_table:
    """Table II: admissions with the G-ICP gate off and on, aggregated over descriptors."""
    input:
        # Policy outermost, then descriptor: the script relies on this order.
        metrics=expand(
            f"{RESULTS}/metrics/{{policy}}/{{descriptor}}.json",
            policy=ICP_DEPENDENCE_POLICIES,
            descriptor=DESCRIPTORS,
        ),
    output:
        tex=f"{PAPER_TABLES}/icp_dependence.tex",
        csv=f"{RESULTS}/tables/icp_dependence.csv",
    params:
        policies=ICP_DEPENDENCE_POLICIES,
        descriptors=DESCRIPTORS,
        gate=config["gate"],
        labels=config["labels"],
        code=code("icp_dependence_table.py"),
    log:
        f"{LOGS}/icp_dependence_table.log",
    message:
        "--- Writing the ICP-dependence audit (Table II)."
    script:
        "../scripts/icp_dependence_table.py"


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
    wildcard_constraints:
        policy="[A-Za-z0-9][A-Za-z0-9_.-]*",
    params:
        sequences=SEQUENCES,
        descriptors=DESCRIPTORS,
        code=code("trajectory_figures.py"),
    log:
        f"{LOGS}/trajectory_figures/{{policy}}.log",
    message:
        "--- Drawing the {wildcards.policy} trajectories."
    script:
        "../scripts/trajectory_figures.py"


localrules:
    odometry_pgo,
    lib_sparse_table,
    icp_dependence_table,
