# Loop admission policies (DESIGN.md §4): proposals for the shared gate, then factors from its results.
# Needs common.smk, descriptors.smk (DESCRIPTORS, the descriptor wildcard) and calibration.smk (HORIZONS).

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


# QCSA proposals per horizon: the representatives of every query whose best segment reaches the boundary
# of the loosest configured delta (main or sweep), so any delta up to it selects among pairs the gate has
# registered already: a delta override within that range reruns no proposal or gate job.
QCSA_PROPOSALS = {name: "qcsa" if name == MAIN_HORIZON else f"qcsa_{name}" for name in HORIZONS}
PROPOSAL_POLICIES += list(QCSA_PROPOSALS.values())


def qcsa_variant(delta, horizon, gate_on):
    return {"delta": delta, "horizon": horizon, "gate_on": gate_on, "proposals": QCSA_PROPOSALS[horizon]}


# QCSA factor policies: the main operating point with the gate on and off, and the sensitivity sweep
# (one parameter at a time; a sweep value equal to the main one is the main policy).
QCSA_POLICIES = {
    "qcsa": qcsa_variant(config["qcsa"]["delta"], MAIN_HORIZON, True),
    "qcsa_gate_off": qcsa_variant(config["qcsa"]["delta"], MAIN_HORIZON, False),
}
DELTA_SWEEP = {
    delta: "qcsa" if delta == config["qcsa"]["delta"] else f"qcsa_delta{delta:g}" for delta in config["sweeps"]["delta"]
}
HORIZON_SWEEP = {name: QCSA_PROPOSALS[name] for name in map(horizon_name, config["sweeps"]["horizon"])}
QCSA_POLICIES |= {
    policy: qcsa_variant(delta, MAIN_HORIZON, True) for delta, policy in DELTA_SWEEP.items() if policy != "qcsa"
}
QCSA_POLICIES |= {
    policy: qcsa_variant(config["qcsa"]["delta"], name, True)
    for name, policy in HORIZON_SWEEP.items()
    if policy != "qcsa"
}


rule qcsa_proposals:
    """QCSA: per query of every evaluation sequence, the representative pairs of its best segment."""
    input:
        # Sequence order is params.sequences for both lists.
        scores=expand(f"{RESULTS}/scores/{{descriptor}}/{{seq}}.npz", seq=SEQUENCES, allow_missing=True),
        folds=lambda wc: expand(
            f"{RESULTS}/calibration/{wc.descriptor}/{{horizon}}/fold-{{seq}}.npz",
            horizon=next(h for h, p in QCSA_PROPOSALS.items() if p == wc.policy),
            seq=SEQUENCES,
        ),
    output:
        f"{RESULTS}/proposals/{{policy}}/{{descriptor}}.parquet",
    wildcard_constraints:
        policy="|".join(QCSA_PROPOSALS.values()),
    params:
        sequences=SEQUENCES,
        qcsa=qcsa_settings("directions", "representatives"),
        loosest_delta=max([config["qcsa"]["delta"], *config["sweeps"]["delta"]]),
        horizon=lambda wc: HORIZONS[next(h for h, p in QCSA_PROPOSALS.items() if p == wc.policy)],
        code=code("qcsa_proposals.py"),
    log:
        f"{LOGS}/qcsa_proposals/{{policy}}/{{descriptor}}.log",
    message:
        "--- Proposing the {wildcards.policy} representative pairs of {wildcards.descriptor}."
    script:
        "../scripts/qcsa_proposals.py"


rule qcsa_factors:
    """QCSA loop factors of one operating point for every descriptor (boundary, gate, suppression)."""
    input:
        # Descriptor outermost (params.descriptors), then sequence (params.sequences), in every list.
        proposals=lambda wc: expand(
            f"{RESULTS}/proposals/{QCSA_POLICIES[wc.policy]['proposals']}/{{descriptor}}.parquet", descriptor=DESCRIPTORS
        ),
        folds=lambda wc: expand(
            f"{RESULTS}/calibration/{{descriptor}}/{QCSA_POLICIES[wc.policy]['horizon']}/fold-{{seq}}.npz",
            descriptor=DESCRIPTORS,
            seq=SEQUENCES,
        ),
        gate=expand(f"{RESULTS}/gate/{{descriptor}}/{{seq}}.parquet", descriptor=DESCRIPTORS, seq=SEQUENCES),
        scores=expand(f"{RESULTS}/scores/{{descriptor}}/{{seq}}.npz", descriptor=DESCRIPTORS, seq=SEQUENCES),
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=SEQUENCES),
        labels=expand(f"{RESULTS}/labels/{{seq}}.npz", seq=SEQUENCES),
    output:
        expand(f"{RESULTS}/factors/{{policy}}/{{descriptor}}.parquet", descriptor=DESCRIPTORS, allow_missing=True),
    wildcard_constraints:
        policy="|".join(QCSA_POLICIES),
    params:
        sequences=SEQUENCES,
        descriptors=DESCRIPTORS,
        variant=lambda wc: QCSA_POLICIES[wc.policy],
        horizon=lambda wc: HORIZONS[QCSA_POLICIES[wc.policy]["horizon"]],
        qcsa=qcsa_settings("directions", "representatives", "suppression_frames"),
        gate=config["gate"],
        labels=config["labels"],
        code=code("qcsa_factors.py"),
    log:
        f"{LOGS}/qcsa_factors/{{policy}}.log",
    message:
        "--- Admitting the {wildcards.policy} factors."
    script:
        "../scripts/qcsa_factors.py"


# LLR ablation stages of Table V (pair-level, before geometry), in stage order.
LLR_STAGES = ["llr_vanilla", "llr_hardneg", "llr_pair_quantile"]


rule llr_stage:
    """One LLR ablation stage for every descriptor: pair-level admissions and their counts per sequence."""
    input:
        # Descriptor outermost (params.descriptors), then sequence (params.sequences), in the first two lists.
        scores=expand(f"{RESULTS}/scores/{{descriptor}}/{{seq}}.npz", descriptor=DESCRIPTORS, seq=SEQUENCES),
        folds=expand(
            f"{RESULTS}/calibration/{{descriptor}}/{MAIN_HORIZON}/fold-{{seq}}.npz", descriptor=DESCRIPTORS, seq=SEQUENCES
        ),
        labels=expand(f"{RESULTS}/labels/{{seq}}.npz", seq=SEQUENCES),
    output:
        expand(f"{RESULTS}/llr_stages/{{stage}}/{{descriptor}}.json", descriptor=DESCRIPTORS, allow_missing=True),
    wildcard_constraints:
        stage="|".join(LLR_STAGES),
    params:
        sequences=SEQUENCES,
        descriptors=DESCRIPTORS,
        horizon=HORIZONS[MAIN_HORIZON],
        qcsa=qcsa_settings("directions"),
        llr_tests=config["llr_tests"],
        code=code("llr_stage.py"),
    log:
        f"{LOGS}/llr_stage/{{stage}}.log",
    message:
        "--- Running the {wildcards.stage} stage."
    script:
        "../scripts/llr_stage.py"
