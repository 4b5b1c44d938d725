# The same-budget comparison (paper Sec. V-B, Table IV): sparse Top1+G-ICP selections and SeqSLAM cut to
# QCSA's number of inserted factors per descriptor family; the generic `pgo` rule optimises each policy.
# Needs admission.smk (PROPOSAL_POLICIES), gate.smk and pgo.smk; the QCSA factors come from its own rule.

# SeqSLAM asks the shared gate for its matches; pairs Top1 already proposed are reused from the cache.
PROPOSAL_POLICIES.append("seqslam")
# Sparse Top1+G-ICP policies (qcsa.admission.same_budget.SPARSE_TOP1_RULES): they cut Top1's gated factors
# and propose nothing, so they never reach the gate.
SPARSE_TOP1_POLICIES = ["top1_score", "top1_fitness", "top1_run_balanced"]
# Rows of Table IV after the odometry-only row, in row order (qcsa.report.same_budget.METHOD_LABELS).
SAME_BUDGET_POLICIES = [*SPARSE_TOP1_POLICIES, "seqslam", "qcsa"]


def qcsa_budget_factors(wildcards):
    """QCSA's factors of the job's descriptor: their number is the budget."""
    return f"{RESULTS}/factors/qcsa/{wildcards.descriptor}.parquet"


rule sparse_top1_factors:
    """Sparse Top1+G-ICP: the dense gated Top1 factors of one descriptor cut to QCSA's factor budget."""
    input:
        top1=f"{RESULTS}/factors/top1/{{descriptor}}.parquet",
        qcsa=qcsa_budget_factors,
    output:
        f"{RESULTS}/factors/{{policy}}/{{descriptor}}.parquet",
    wildcard_constraints:
        policy="|".join(SPARSE_TOP1_POLICIES),
    params:
        sequences=SEQUENCES,
        code=code("sparse_top1_factors.py"),
    log:
        f"{LOGS}/sparse_top1_factors/{{policy}}/{{descriptor}}.log",
    message:
        "--- Cutting the {wildcards.policy} factors of {wildcards.descriptor} to the QCSA budget."
    script:
        "../scripts/sparse_top1_factors.py"


rule seqslam_proposals:
    """SeqSLAM: per query of every evaluation sequence, its best sequence match on the score matrix."""
    input:
        scores=expand(f"{RESULTS}/scores/{{descriptor}}/{{seq}}.npz", seq=SEQUENCES, allow_missing=True),
    output:
        f"{RESULTS}/proposals/seqslam/{{descriptor}}.parquet",
    params:
        sequences=SEQUENCES,
        seqslam=config["seqslam"],
        code=code("seqslam_proposals.py"),
    log:
        f"{LOGS}/seqslam_proposals/{{descriptor}}.log",
    message:
        "--- Matching the SeqSLAM sequences of {wildcards.descriptor}."
    script:
        "../scripts/seqslam_proposals.py"


rule seqslam_factors:
    """SeqSLAM loop factors: gate-passing matches ranked by SeqSLAM score, cut to QCSA's factor budget."""
    input:
        proposals=f"{RESULTS}/proposals/seqslam/{{descriptor}}.parquet",
        # Sequence order is params.sequences for every list below.
        gate=expand(f"{RESULTS}/gate/{{descriptor}}/{{seq}}.parquet", seq=SEQUENCES, allow_missing=True),
        scores=expand(f"{RESULTS}/scores/{{descriptor}}/{{seq}}.npz", seq=SEQUENCES, allow_missing=True),
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=SEQUENCES),
        labels=expand(f"{RESULTS}/labels/{{seq}}.npz", seq=SEQUENCES),
        qcsa=qcsa_budget_factors,
    output:
        f"{RESULTS}/factors/seqslam/{{descriptor}}.parquet",
    params:
        sequences=SEQUENCES,
        gate=config["gate"],
        code=code("seqslam_factors.py"),
    log:
        f"{LOGS}/seqslam_factors/{{descriptor}}.log",
    message:
        "--- Selecting the SeqSLAM factors of {wildcards.descriptor}."
    script:
        "../scripts/seqslam_factors.py"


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
    params:
        policies=SAME_BUDGET_POLICIES,
        descriptors=DESCRIPTORS,
        delta=config["qcsa"]["delta"],
        code=code("same_budget_table.py"),
    log:
        f"{LOGS}/same_budget.log",
    message:
        "--- Writing the same-budget comparison (Table IV)."
    script:
        "../scripts/same_budget_table.py"


localrules:
    sparse_top1_factors,
    same_budget,
