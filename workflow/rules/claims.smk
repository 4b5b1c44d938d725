# The claims table: each claim of the paper's Sec. V tested on the other tables' CSVs (qcsa.report.claims).
# Include it after every table's stage file: it reads their rules' outputs.

# The tables the claims read, by name (qcsa.report.claims.TABLE_SOURCES): the CSV of the rule that writes
# each. A table left out here gives its claims "table not built"; adding one (Table VI `helipr_fixed`,
# `runtime`) is one entry.
CLAIM_TABLES = {
    "lib_sparse": rules.lib_sparse_table.output.csv,
    "icp_dependence": rules.icp_dependence_table.output.csv,
    "qcs_sensitivity": rules.qcs_sensitivity_table.output.csv,
    "same_budget": rules.same_budget.output.csv,
    "qcs_ablation": rules.qcs_ablation_table.output.csv,
    "calibration_validity": rules.calibration_validity.output.csv,
    "runtime": rules.runtime_table.output.csv,
}


rule claims_table:
    """Which of the paper's Sec. V claims hold on this run: paper vs ours, and the verdict."""
    input:
        **CLAIM_TABLES,
    output:
        tex=f"{PAPER_TABLES}/claims.tex",
        csv=f"{RESULTS}/tables/claims.csv",
    log:
        f"{LOGS}/claims_table.log",
    params:
        dataset=DATASET,
        qcsa=config["qcsa"],
        descriptors=DESCRIPTORS,
        sequences=SEQUENCES,
        code=code("claims_table.py"),
    message:
        "--- Testing the paper's claims on this run's tables."
    script:
        "../scripts/claims_table.py"


localrules:
    claims_table,
