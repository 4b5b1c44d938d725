# Beyond the paper: the factors of the studied policies under robust back ends (qcsa.pgo.robust_backends), and the
# robust_backends table and figure. Needs pgo.smk (odometry_pgo) and the factor files of admission.smk; the
# policy and back-end lists are PLAN.robust_policies / PLAN.robust_backends of common.smk.


rule robust_backend:
    """Every back end on one policy's factors for every descriptor and sequence: one run file per back end.

    One job per policy, not per (policy, back end): a back end takes seconds, a job's start-up as long.
    """
    input:
        # Descriptor order is params.descriptors; sequence order params.sequences.
        factors=expand(
            f"{RESULTS}/factors/{{policy}}/{{descriptor}}.parquet", descriptor=DESCRIPTORS, allow_missing=True
        ),
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=SEQUENCES),
    output:
        # Back-end order is params.backends.
        expand(
            f"{RESULTS}/robust_backends/{{policy}}/{{backend}}.csv", backend=PLAN.robust_backends, allow_missing=True
        ),
    log:
        f"{LOGS}/robust_backend/{{policy}}.log",
    benchmark:
        f"{BENCHMARKS}/robust_backend/{{policy}}.tsv"
    wildcard_constraints:
        policy="|".join(PLAN.robust_family_policies),
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=20,
    params:
        sequences=SEQUENCES,
        descriptors=DESCRIPTORS,
        backends=PLAN.robust_backends,
        pgo=config["pgo"],
        robust_backends=PLAN.robust_backend_settings,
        diagnostics=config_keys("diagnostics", "harmful_error_m", "harmful_error_deg"),
        code=code("robust_backend.py"),
    script:
        "../scripts/robust_backend.py"


rule robust_backends_table:
    """Policy x back end: factors kept, ATE mean/worst, GNC/PCM rejection shares; and the worst-ATE figure."""
    input:
        # Policy outermost, then back end (params.policies, params.backends).
        runs=expand(
            f"{RESULTS}/robust_backends/{{policy}}/{{backend}}.csv",
            policy=PLAN.robust_policies,
            backend=PLAN.robust_backends,
        ),
        odometry=f"{RESULTS}/metrics/odometry.json",
    output:
        tex=f"{PAPER_TABLES}/robust_backends.tex",
        csv=report(
            f"{RESULTS}/tables/robust_backends.csv",
            caption="../../report/robust_backends.rst",
            category="Beyond the paper: robust back ends",
            subcategory="Table",
            labels={"item": "table"},
        ),
        figure=report(
            f"{RESULTS}/figures/robust_backends_ate_max.png",
            caption="../../report/robust_backends_ate_max.rst",
            category="Beyond the paper: robust back ends",
            subcategory="Figures",
            labels={"item": "worst ATE per policy and back end"},
        ),
    log:
        f"{LOGS}/robust_backends_table.log",
    conda:
        "../envs/qcsa.yaml"
    params:
        dataset=DATASET,
        policies=PLAN.robust_policies,
        map_closures_policies=PLAN.robust_map_closures_policies,
        backends=PLAN.robust_backends,
        descriptors=DESCRIPTORS,
        sequences=SEQUENCES,
        robust_backends=config_keys("robust_backends", "huber_k", "cauchy_k", "dcs_phi", "inlier_probability"),
        code=code("robust_backends_table.py"),
    script:
        "../scripts/robust_backends_table.py"


localrules:
    robust_backends_table,
