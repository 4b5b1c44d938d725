# Where the worst ATE comes from (issue 13, Sec. 5): each run's graph rebuilt without its worst-measured factors,
# without its harmful factors and optimised to convergence, and the summary table.
# Needs pgo.smk (odometry_pgo); its policies are PLAN.ate_attribution_policies (those of Tables I and IV).


rule ate_attribution:
    """ATE attribution of one policy for every descriptor: one CSV per descriptor, one row per sequence."""
    input:
        # Descriptor order is params.descriptors; sequence order params.sequences.
        factors=expand(
            f"{RESULTS}/factors/{{policy}}/{{descriptor}}.parquet", descriptor=DESCRIPTORS, allow_missing=True
        ),
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=SEQUENCES),
    output:
        expand(
            f"{RESULTS}/diagnostics/ate_attribution/{{policy}}/{{descriptor}}.csv",
            descriptor=DESCRIPTORS,
            allow_missing=True,
        ),
    log:
        f"{LOGS}/ate_attribution/{{policy}}.log",
    benchmark:
        f"{BENCHMARKS}/ate_attribution/{{policy}}.tsv"
    wildcard_constraints:
        policy="|".join(PLAN.ate_attribution_policies),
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
        diagnostics=config["diagnostics"],
        labels=config["labels"],
        code=code("ate_attribution.py"),
    script:
        "../scripts/ate_attribution.py"


rule ate_attribution_table:
    """Per policy and family the worst sequence: ATE all, minus the worst factors, harmful removed, converged."""
    input:
        # Policy outermost, then descriptor (params.policies, params.descriptors).
        runs=expand(
            f"{RESULTS}/diagnostics/ate_attribution/{{policy}}/{{descriptor}}.csv",
            policy=PLAN.ate_attribution_policies,
            descriptor=DESCRIPTORS,
        ),
        odometry=f"{RESULTS}/metrics/odometry.json",
    output:
        tex=f"{PAPER_TABLES}/ate_attribution.tex",
        csv=report(
            f"{RESULTS}/tables/ate_attribution.csv",
            caption="../../report/ate_attribution.rst",
            category="Diagnostics",
            subcategory="ATE attribution",
            labels={"item": "table"},
        ),
    log:
        f"{LOGS}/ate_attribution_table.log",
    conda:
        "../envs/qcsa.yaml"
    params:
        dataset=config["dataset"],
        policies=PLAN.ate_attribution_policies,
        descriptors=DESCRIPTORS,
        pgo=config["pgo"],
        diagnostics=config["diagnostics"],
        code=code("ate_attribution_table.py"),
    script:
        "../scripts/ate_attribution_table.py"


localrules:
    ate_attribution_table,
