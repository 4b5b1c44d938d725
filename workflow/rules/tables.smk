# Tables (docs/architecture.md): booktabs LaTeX for the paper in PAPER_TABLES, tidy CSV in results/<dataset>/tables.
# The policy and row lists are in common.smk; figures that belong to a table are written by its rule.


rule dataset_table:
    """Per-sequence statistics of the evaluation dataset."""
    input:
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=SEQUENCES),
        labels=expand(f"{RESULTS}/labels/{{seq}}.npz", seq=SEQUENCES),
        scores=expand(f"{RESULTS}/scores/{config['aliasing']['descriptor']}/{{seq}}.npz", seq=SEQUENCES),
    output:
        tex=f"{PAPER_TABLES}/dataset.tex",
        csv=report(
            f"{RESULTS}/tables/dataset.csv",
            caption="../../report/dataset.rst",
            category="Dataset",
            subcategory="Table",
            labels={"item": "table"},
        ),
    log:
        f"{LOGS}/dataset_table.log",
    conda:
        "../envs/qcsa.yaml"
    params:
        sequences=SEQUENCES,
        dataset=DATASET,
        aliasing=config["aliasing"],
        code=code("dataset_table.py"),
    script:
        "../scripts/dataset_table.py"


rule retrieval_table:
    """Recall@1, wrong-far top-1 rate and cost per descriptor and evaluation sequence."""
    input:
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=SEQUENCES),
        # Descriptor outermost, then sequence: the script relies on this order.
        scores=expand(f"{RESULTS}/scores/{{descriptor}}/{{seq}}.npz", descriptor=DESCRIPTORS, seq=SEQUENCES),
        score_timing=expand(
            f"{RESULTS}/scores/{{descriptor}}/{{seq}}.timing.json", descriptor=DESCRIPTORS, seq=SEQUENCES
        ),
        extract_timing=expand(
            f"{RESULTS}/descriptors/{{descriptor}}/{{seq}}.timing.json", descriptor=DESCRIPTORS, seq=SEQUENCES
        ),
    output:
        tex=f"{PAPER_TABLES}/retrieval.tex",
        csv=report(
            f"{RESULTS}/tables/retrieval.csv",
            caption="../../report/retrieval.rst",
            category="Retrieval",
            subcategory="All descriptors",
            labels={"item": "table"},
        ),
    log:
        f"{LOGS}/retrieval_table.log",
    conda:
        "../envs/qcsa.yaml"
    params:
        descriptors=DESCRIPTORS,
        sequences=SEQUENCES,
        retrieval=config["retrieval"],
        aliasing={key: config["aliasing"][key] for key in ("revisit_radius_m", "wrong_far_m")},
        code=code("retrieval_table.py"),
    script:
        "../scripts/retrieval_table.py"


rule lib_sparse_table:
    """Table I: loop-factor admission and PGO outcome per descriptor, aggregate and odometry only."""
    input:
        # Policy outermost, then descriptor: the script relies on this order.
        metrics=expand(
            f"{RESULTS}/metrics/{{policy}}/{{descriptor}}.json",
            policy=PLAN.lib_sparse_policies,
            descriptor=DESCRIPTORS,
        ),
        odometry=f"{RESULTS}/metrics/odometry.json",
    output:
        tex=f"{PAPER_TABLES}/lib_sparse.tex",
        csv=report(
            f"{RESULTS}/tables/lib_sparse.csv",
            caption="../../report/lib_sparse.rst",
            category="Table I: loop admission",
            subcategory="Table",
            labels={"item": "table"},
        ),
    log:
        f"{LOGS}/lib_sparse_table.log",
    conda:
        "../envs/qcsa.yaml"
    params:
        policies=PLAN.lib_sparse_policies,
        descriptors=DESCRIPTORS,
        gate=GATE_SETTINGS,
        labels=config["labels"],
        diagnostics=config_keys("diagnostics", "harmful_error_m", "harmful_error_deg"),
        code=code("lib_sparse_table.py"),
    script:
        "../scripts/lib_sparse_table.py"


rule icp_dependence_table:
    """Table II: admissions with the G-ICP gate off and on, aggregated over descriptors."""
    input:
        # Policy outermost, then descriptor: the script relies on this order.
        metrics=expand(
            f"{RESULTS}/metrics/{{policy}}/{{descriptor}}.json",
            policy=PLAN.icp_dependence_policies,
            descriptor=DESCRIPTORS,
        ),
    output:
        tex=f"{PAPER_TABLES}/icp_dependence.tex",
        csv=report(
            f"{RESULTS}/tables/icp_dependence.csv",
            caption="../../report/icp_dependence.rst",
            category="Table II: ICP dependence",
            subcategory="Table",
            labels={"item": "table"},
        ),
    log:
        f"{LOGS}/icp_dependence_table.log",
    conda:
        "../envs/qcsa.yaml"
    params:
        policies=PLAN.icp_dependence_policies,
        descriptors=DESCRIPTORS,
        gate=GATE_SETTINGS,
        labels=config["labels"],
        diagnostics=config_keys("diagnostics", "harmful_error_m", "harmful_error_deg"),
        code=code("icp_dependence_table.py"),
    script:
        "../scripts/icp_dependence_table.py"


rule qcs_sensitivity_table:
    """Table III: QCSA aggregates around the operating point (delta, then horizon), and the delta plot."""
    input:
        # Rows outermost (PLAN.sensitivity_rows order), then descriptor: the script relies on this order.
        metrics=[f"{RESULTS}/metrics/{policy}/{d}.json" for policy in PLAN.sensitivity_policies for d in DESCRIPTORS],
        odometry=f"{RESULTS}/metrics/odometry.json",
    output:
        tex=f"{PAPER_TABLES}/qcs_sensitivity.tex",
        csv=report(
            f"{RESULTS}/tables/qcs_sensitivity.csv",
            caption="../../report/qcs_sensitivity.rst",
            category="Table III: sensitivity",
            subcategory="Table",
            labels={"item": "table"},
        ),
        figure=report(
            f"{RESULTS}/figures/delta_sweep.png",
            caption="../../report/delta_sweep.rst",
            category="Table III: sensitivity",
            subcategory="Table",
            labels={"item": "delta sweep"},
        ),
    log:
        f"{LOGS}/qcs_sensitivity_table.log",
    conda:
        "../envs/qcsa.yaml"
    params:
        rows=[tuple(row) for row in PLAN.sensitivity_rows],
        descriptors=DESCRIPTORS,
        code=code("qcs_sensitivity_table.py"),
    script:
        "../scripts/qcs_sensitivity_table.py"


rule same_budget:
    """Table IV: odometry only, the sparse Top1+G-ICP rows, SeqSLAM and QCSA at the same factor budget."""
    input:
        # Policy outermost, then descriptor: the script relies on this order.
        metrics=expand(
            f"{RESULTS}/metrics/{{policy}}/{{descriptor}}.json",
            policy=PLAN.same_budget_policies,
            descriptor=DESCRIPTORS,
        ),
        odometry=f"{RESULTS}/metrics/odometry.json",
    output:
        tex=f"{PAPER_TABLES}/same_budget.tex",
        csv=report(
            f"{RESULTS}/tables/same_budget.csv",
            caption="../../report/same_budget.rst",
            category="Table IV: same budget",
            subcategory="Table",
            labels={"item": "table"},
        ),
        figure=report(
            f"{RESULTS}/figures/same_budget_ate_max.png",
            caption="../../report/same_budget_ate_max.rst",
            category="Table IV: same budget",
            subcategory="Table",
            labels={"item": "worst ATE"},
        ),
    log:
        f"{LOGS}/same_budget.log",
    conda:
        "../envs/qcsa.yaml"
    params:
        policies=PLAN.same_budget_policies,
        descriptors=DESCRIPTORS,
        delta=config["qcsa"]["delta"],
        diagnostics=config_keys("diagnostics", "harmful_error_m", "harmful_error_deg"),
        code=code("same_budget_table.py"),
    script:
        "../scripts/same_budget_table.py"


rule qcs_ablation_table:
    """Table V: the LLR stages (pair-level, before geometry) and QCSA, pooled over descriptors."""
    input:
        # Stage outermost, then descriptor: the script relies on this order.
        stages=expand(
            f"{RESULTS}/llr_stages/{{stage}}/{{descriptor}}.json", stage=PLAN.llr_stages, descriptor=DESCRIPTORS
        ),
        qcsa=expand(f"{RESULTS}/metrics/qcsa/{{descriptor}}.json", descriptor=DESCRIPTORS),
    output:
        tex=f"{PAPER_TABLES}/qcs_ablation.tex",
        csv=report(
            f"{RESULTS}/tables/qcs_ablation.csv",
            caption="../../report/qcs_ablation.rst",
            category="Table V: LLR ablation",
            subcategory="Table",
            labels={"item": "table"},
        ),
    log:
        f"{LOGS}/qcs_ablation_table.log",
    conda:
        "../envs/qcsa.yaml"
    params:
        stages=PLAN.llr_stages,
        descriptors=DESCRIPTORS,
        llr_tests=config["llr_tests"],
        qcsa=qcsa_settings("delta"),
        code=code("qcs_ablation_table.py"),
    script:
        "../scripts/qcs_ablation_table.py"


localrules:
    dataset_table,
    retrieval_table,
    lib_sparse_table,
    icp_dependence_table,
    qcs_sensitivity_table,
    same_budget,
    qcs_ablation_table,
