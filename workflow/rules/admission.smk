# Loop admission policies (DESIGN.md §4): proposals for the shared gate, then factors from its results.
# Needs common.smk and descriptors.smk (DESCRIPTORS, the descriptor wildcard).

# Policies whose proposals the gate registers. A policy defined in another stage file appends its name
# (the gate rule reads this list lazily), and the gate then registers only its pairs not yet cached.
PROPOSAL_POLICIES = ["top1"]
# Factor policies of Top1+G-ICP and whether they apply the gate's fitness/RMSE decision.
TOP1_FACTOR_POLICIES = {"top1": True, "top1_gate_off": False}


rule top1_proposals:
    """Top1: per query of every evaluation sequence, the descriptor's rank-1 candidate."""
    input:
        scores=expand(f"{RESULTS}/scores/{{descriptor}}/{{seq}}.npz", seq=SEQUENCES, allow_missing=True),
    output:
        f"{RESULTS}/proposals/top1/{{descriptor}}.parquet",
    params:
        sequences=SEQUENCES,
        code=code("top1_proposals.py"),
    log:
        f"{LOGS}/top1_proposals/{{descriptor}}.log",
    message:
        "--- Proposing the Top1 pairs of {wildcards.descriptor}."
    script:
        "../scripts/top1_proposals.py"


rule top1_factors:
    """Top1+G-ICP loop factors over all evaluation sequences, with the gate on or off."""
    input:
        proposals=f"{RESULTS}/proposals/top1/{{descriptor}}.parquet",
        # Sequence order is params.sequences for every list below.
        gate=expand(f"{RESULTS}/gate/{{descriptor}}/{{seq}}.parquet", seq=SEQUENCES, allow_missing=True),
        scores=expand(f"{RESULTS}/scores/{{descriptor}}/{{seq}}.npz", seq=SEQUENCES, allow_missing=True),
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=SEQUENCES),
        labels=expand(f"{RESULTS}/labels/{{seq}}.npz", seq=SEQUENCES),
    output:
        f"{RESULTS}/factors/{{policy}}/{{descriptor}}.parquet",
    wildcard_constraints:
        policy="|".join(TOP1_FACTOR_POLICIES),
    params:
        sequences=SEQUENCES,
        gate_on=lambda wc: TOP1_FACTOR_POLICIES[wc.policy],
        gate=config["gate"],
        code=code("top1_factors.py"),
    log:
        f"{LOGS}/top1_factors/{{policy}}/{{descriptor}}.log",
    message:
        "--- Selecting the {wildcards.policy} factors of {wildcards.descriptor}."
    script:
        "../scripts/top1_factors.py"
