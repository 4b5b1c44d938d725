# QCSA sensitivity (Table III) and the delta-sweep figure, and the LLR ablation (Table V).
# Needs admission.smk (DELTA_SWEEP, HORIZON_SWEEP, LLR_STAGES) and calibration.smk (horizon_name).

# Table III rows in order: (param, value label, policy).
SENSITIVITY_ROWS = [("delta", f"{delta:.2f}", policy) for delta, policy in DELTA_SWEEP.items()] + [
    ("horizon", f"[{name[1:].replace('-', ',')}]", policy) for name, policy in HORIZON_SWEEP.items()
]
SENSITIVITY_POLICIES = [policy for _, _, policy in SENSITIVITY_ROWS]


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
    params:
        rows=SENSITIVITY_ROWS,
        descriptors=DESCRIPTORS,
        code=code("qcs_sensitivity_table.py"),
    log:
        f"{LOGS}/qcs_sensitivity_table.log",
    message:
        "--- Writing the QCSA sensitivity table (Table III)."
    script:
        "../scripts/qcs_sensitivity_table.py"


rule qcs_ablation_table:
    """Table V: the LLR stages (pair-level, before geometry) and QCSA, pooled over descriptors."""
    input:
        # Stage outermost, then descriptor: the script relies on this order.
        stages=expand(f"{RESULTS}/llr_stages/{{stage}}/{{descriptor}}.json", stage=LLR_STAGES, descriptor=DESCRIPTORS),
        qcsa=expand(f"{RESULTS}/metrics/qcsa/{{descriptor}}.json", descriptor=DESCRIPTORS),
    output:
        tex=f"{PAPER_TABLES}/qcs_ablation.tex",
        csv=f"{RESULTS}/tables/qcs_ablation.csv",
    params:
        stages=LLR_STAGES,
        descriptors=DESCRIPTORS,
        llr_tests=config["llr_tests"],
        qcsa=config["qcsa"],
        code=code("qcs_ablation_table.py"),
    log:
        f"{LOGS}/qcs_ablation_table.log",
    message:
        "--- Writing the LLR ablation table (Table V)."
    script:
        "../scripts/qcs_ablation_table.py"


localrules:
    qcs_sensitivity_table,
    qcs_ablation_table,
