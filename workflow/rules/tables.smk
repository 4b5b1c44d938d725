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
        csv=f"{RESULTS}/tables/dataset.csv",
    log:
        f"{LOGS}/dataset_table.log",
    params:
        sequences=SEQUENCES,
        dataset=DATASET,
        aliasing=config["aliasing"],
        code=code("dataset_table.py"),
    message:
        "--- Writing the dataset table."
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
        csv=f"{RESULTS}/tables/retrieval.csv",
    log:
        f"{LOGS}/retrieval_table.log",
    params:
        descriptors=DESCRIPTORS,
        sequences=SEQUENCES,
        retrieval=config["retrieval"],
        aliasing={key: config["aliasing"][key] for key in ("revisit_radius_m", "wrong_far_m")},
        code=code("retrieval_table.py"),
    message:
        "--- Writing the retrieval table."
    script:
        "../scripts/retrieval_table.py"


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
    log:
        f"{LOGS}/lib_sparse_table.log",
    params:
        policies=LIB_SPARSE_POLICIES,
        descriptors=DESCRIPTORS,
        gate=config["gate"],
        labels=config["labels"],
        diagnostics=config_keys("diagnostics", "harmful_error_m", "harmful_error_deg"),
        code=code("lib_sparse_table.py"),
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
    log:
        f"{LOGS}/icp_dependence_table.log",
    params:
        policies=ICP_DEPENDENCE_POLICIES,
        descriptors=DESCRIPTORS,
        gate=config["gate"],
        labels=config["labels"],
        diagnostics=config_keys("diagnostics", "harmful_error_m", "harmful_error_deg"),
        code=code("icp_dependence_table.py"),
    message:
        "--- Writing the ICP-dependence audit (Table II)."
    script:
        "../scripts/icp_dependence_table.py"


rule qcs_sensitivity_table:
    """Table III: QCSA aggregates around the operating point (delta, then horizon), and the delta plot."""
    input:
        # Rows outermost (SENSITIVITY_ROWS order), then descriptor: the script relies on this order.
        metrics=[f"{RESULTS}/metrics/{policy}/{d}.json" for policy in SENSITIVITY_POLICIES for d in DESCRIPTORS],
        odometry=f"{RESULTS}/metrics/odometry.json",
    output:
        tex=f"{PAPER_TABLES}/qcs_sensitivity.tex",
        csv=f"{RESULTS}/tables/qcs_sensitivity.csv",
        figure=f"{RESULTS}/figures/delta_sweep.png",
    log:
        f"{LOGS}/qcs_sensitivity_table.log",
    params:
        rows=SENSITIVITY_ROWS,
        descriptors=DESCRIPTORS,
        code=code("qcs_sensitivity_table.py"),
    message:
        "--- Writing the QCSA sensitivity table (Table III)."
    script:
        "../scripts/qcs_sensitivity_table.py"


rule same_budget:
    """Table IV: odometry only, the sparse Top1+G-ICP rows, SeqSLAM and QCSA at the same factor budget."""
    input:
        # Policy outermost, then descriptor: the script relies on this order.
        metrics=expand(
            f"{RESULTS}/metrics/{{policy}}/{{descriptor}}.json", policy=SAME_BUDGET_POLICIES, descriptor=DESCRIPTORS
        ),
        odometry=f"{RESULTS}/metrics/odometry.json",
    output:
        tex=f"{PAPER_TABLES}/same_budget.tex",
        csv=f"{RESULTS}/tables/same_budget.csv",
        figure=f"{RESULTS}/figures/same_budget_ate_max.png",
    log:
        f"{LOGS}/same_budget.log",
    params:
        policies=SAME_BUDGET_POLICIES,
        descriptors=DESCRIPTORS,
        delta=config["qcsa"]["delta"],
        diagnostics=config_keys("diagnostics", "harmful_error_m", "harmful_error_deg"),
        code=code("same_budget_table.py"),
    message:
        "--- Writing the same-budget comparison (Table IV)."
    script:
        "../scripts/same_budget_table.py"


rule qcs_ablation_table:
    """Table V: the LLR stages (pair-level, before geometry) and QCSA, pooled over descriptors."""
    input:
        # Stage outermost, then descriptor: the script relies on this order.
        stages=expand(f"{RESULTS}/llr_stages/{{stage}}/{{descriptor}}.json", stage=LLR_STAGES, descriptor=DESCRIPTORS),
        qcsa=expand(f"{RESULTS}/metrics/qcsa/{{descriptor}}.json", descriptor=DESCRIPTORS),
    output:
        tex=f"{PAPER_TABLES}/qcs_ablation.tex",
        csv=f"{RESULTS}/tables/qcs_ablation.csv",
    log:
        f"{LOGS}/qcs_ablation_table.log",
    params:
        stages=LLR_STAGES,
        descriptors=DESCRIPTORS,
        llr_tests=config["llr_tests"],
        qcsa=qcsa_settings("delta"),
        code=code("qcs_ablation_table.py"),
    message:
        "--- Writing the LLR ablation table (Table V)."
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
