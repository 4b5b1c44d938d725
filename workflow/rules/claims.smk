# The claims table: each claim of the paper's Sec. V tested on the other tables' CSVs (qcsa.report.claims).
# Include it after every table's stage file: it reads their rules' outputs.

# The tables the claims read, by name (qcsa.report.claims.TABLE_SOURCES): the CSV of the rule that writes
# each. A table left out here (Table VI when `transfer: null`) gives its claims "table not built"; adding one
# is one entry.
CLAIM_TABLES = {
    "lib_sparse": rules.lib_sparse_table.output.csv,
    "icp_dependence": rules.icp_dependence_table.output.csv,
    "qcs_sensitivity": rules.qcs_sensitivity_table.output.csv,
    "same_budget": rules.same_budget.output.csv,
    "qcs_ablation": rules.qcs_ablation_table.output.csv,
    "calibration_validity": rules.calibration_validity.output.csv,
    "runtime": rules.runtime_table.output.csv,
    "robust_backends": rules.robust_backends_table.output.csv,
    "map_closures": rules.map_closures_table.output.csv,
    **({"helipr_fixed": rules.helipr_fixed_table.output.csv} if TRANSFER_STUDY else {}),
}


rule claims_table:
    """Which of the paper's Sec. V claims hold on this run: paper vs ours, and the verdict."""
    input:
        **CLAIM_TABLES,
    output:
        tex=f"{PAPER_TABLES}/claims.tex",
        csv=report(
            f"{RESULTS}/tables/claims.csv",
            caption="../../report/claims.rst",
            category="Claims (Sec. V)",
            subcategory="Table",
            labels={"item": "table"},
        ),
    log:
        f"{LOGS}/claims_table.log",
    conda:
        "../envs/qcsa.yaml"
    params:
        dataset=DATASET,
        qcsa=config["qcsa"],
        descriptors=DESCRIPTORS,
        sequences=SEQUENCES,
        code=code("claims_table.py"),
    script:
        "../scripts/claims_table.py"


localrules:
    claims_table,
