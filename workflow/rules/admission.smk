# Loop admission (docs/architecture.md): each policy's proposals for the shared gate (gate.smk), then its
# factors from the gate results, and the pair-level LLR stages of Table V. The policy lists and the input
# functions proposal_horizon and qcsa_budget_factors are in common.smk.


rule top1_proposals:
    """Top1: per query of every evaluation sequence, the descriptor's rank-1 candidate."""
    input:
        scores=expand(f"{RESULTS}/scores/{{descriptor}}/{{seq}}.npz", seq=SEQUENCES, allow_missing=True),
    output:
        f"{RESULTS}/proposals/top1/{{descriptor}}.parquet",
    log:
        f"{LOGS}/top1_proposals/{{descriptor}}.log",
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=score_files_mem_mb,
        runtime=10,
    params:
        sequences=SEQUENCES,
        code=code("top1_proposals.py"),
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
    log:
        f"{LOGS}/top1_factors/{{policy}}/{{descriptor}}.log",
    wildcard_constraints:
        policy="|".join(PLAN.top1_factor_policies),
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=score_files_mem_mb,
        runtime=10,
    params:
        sequences=SEQUENCES,
        gate_on=lambda wc: PLAN.top1_factor_policies[wc.policy],
        gate=GATE_SETTINGS,
        code=code("top1_factors.py"),
    script:
        "../scripts/top1_factors.py"


rule qcsa_proposals:
    """QCSA: per query of every evaluation sequence, the representative pairs of its best segment."""
    input:
        # Sequence order is params.sequences for both lists.
        scores=expand(f"{RESULTS}/scores/{{descriptor}}/{{seq}}.npz", seq=SEQUENCES, allow_missing=True),
        folds=lambda wc: expand(
            f"{RESULTS}/calibration/{wc.descriptor}/{{horizon}}/fold-{{seq}}.npz",
            horizon=PLAN.proposal_horizon(wc.policy),
            seq=SEQUENCES,
        ),
    output:
        f"{RESULTS}/proposals/{{policy}}/{{descriptor}}.parquet",
    log:
        f"{LOGS}/qcsa_proposals/{{policy}}/{{descriptor}}.log",
    wildcard_constraints:
        policy="|".join(PLAN.qcsa_proposals.values()),
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=score_files_mem_mb,
        runtime=10,
    params:
        sequences=SEQUENCES,
        qcsa=lambda wc: qcsa_settings(
            "directions", "representatives", horizon=HORIZONS[PLAN.proposal_horizon(wc.policy)]
        ),
        loosest_delta=PLAN.loosest_delta,
        code=code("qcsa_proposals.py"),
    script:
        "../scripts/qcsa_proposals.py"


rule qcsa_factors:
    """QCSA loop factors of one operating point for every descriptor (boundary, gate, suppression)."""
    input:
        # Descriptor outermost (params.descriptors), then sequence (params.sequences), in every list.
        proposals=lambda wc: expand(
            f"{RESULTS}/proposals/{PLAN.qcsa_policies[wc.policy].proposals}/{{descriptor}}.parquet",
            descriptor=DESCRIPTORS,
        ),
        folds=lambda wc: expand(
            f"{RESULTS}/calibration/{{descriptor}}/{PLAN.qcsa_policies[wc.policy].horizon}/fold-{{seq}}.npz",
            descriptor=DESCRIPTORS,
            seq=SEQUENCES,
        ),
        gate=expand(f"{RESULTS}/gate/{{descriptor}}/{{seq}}.parquet", descriptor=DESCRIPTORS, seq=SEQUENCES),
        scores=expand(f"{RESULTS}/scores/{{descriptor}}/{{seq}}.npz", descriptor=DESCRIPTORS, seq=SEQUENCES),
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=SEQUENCES),
        labels=expand(f"{RESULTS}/labels/{{seq}}.npz", seq=SEQUENCES),
    output:
        expand(f"{RESULTS}/factors/{{policy}}/{{descriptor}}.parquet", descriptor=DESCRIPTORS, allow_missing=True),
    log:
        f"{LOGS}/qcsa_factors/{{policy}}.log",
    wildcard_constraints:
        policy="|".join(PLAN.qcsa_policies),
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=score_files_mem_mb,
        runtime=10,
    params:
        sequences=SEQUENCES,
        descriptors=DESCRIPTORS,
        variant=lambda wc: PLAN.qcsa_policies[wc.policy].as_params(),
        qcsa=lambda wc: qcsa_settings(
            "directions",
            "representatives",
            "suppression_frames",
            horizon=HORIZONS[PLAN.qcsa_policies[wc.policy].horizon],
        ),
        gate=GATE_SETTINGS,
        labels=config["labels"],
        code=code("qcsa_factors.py"),
    script:
        "../scripts/qcsa_factors.py"


rule seqslam_proposals:
    """SeqSLAM: per query of every evaluation sequence, its best sequence match (found by score_matrix)."""
    input:
        matches=expand(f"{RESULTS}/scores/{{descriptor}}/{{seq}}.seqslam.parquet", seq=SEQUENCES, allow_missing=True),
    output:
        f"{RESULTS}/proposals/seqslam/{{descriptor}}.parquet",
    log:
        f"{LOGS}/seqslam_proposals/{{descriptor}}.log",
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    params:
        sequences=SEQUENCES,
        code=code("seqslam_proposals.py"),
    script:
        "../scripts/seqslam_proposals.py"


rule seqslam_factors:
    """SeqSLAM loop factors of every descriptor: gate-passing matches ranked by SeqSLAM score, cut to QCSA's budget.

    One job for every descriptor, one after the other: a cut takes a second, a job's start-up as long.
    """
    input:
        # Descriptor outermost (params.descriptors), then sequence (params.sequences), in every list.
        proposals=expand(f"{RESULTS}/proposals/seqslam/{{descriptor}}.parquet", descriptor=DESCRIPTORS),
        gate=expand(f"{RESULTS}/gate/{{descriptor}}/{{seq}}.parquet", descriptor=DESCRIPTORS, seq=SEQUENCES),
        scores=expand(f"{RESULTS}/scores/{{descriptor}}/{{seq}}.npz", descriptor=DESCRIPTORS, seq=SEQUENCES),
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=SEQUENCES),
        labels=expand(f"{RESULTS}/labels/{{seq}}.npz", seq=SEQUENCES),
        qcsa=expand(f"{RESULTS}/factors/qcsa/{{descriptor}}.parquet", descriptor=DESCRIPTORS),
    output:
        expand(f"{RESULTS}/factors/seqslam/{{descriptor}}.parquet", descriptor=DESCRIPTORS),
    log:
        f"{LOGS}/seqslam_factors.log",
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=one_family_score_files_mem_mb,
        runtime=10,
    params:
        sequences=SEQUENCES,
        descriptors=DESCRIPTORS,
        gate=GATE_SETTINGS,
        code=code("seqslam_factors.py"),
    script:
        "../scripts/seqslam_factors.py"


rule sparse_top1_factors:
    """Sparse Top1+G-ICP: every descriptor's dense gated Top1 factors cut to QCSA's factor budget, by each rule.

    One job for every (rule, descriptor): a cut takes milliseconds, a job's start-up seconds.
    """
    input:
        # Descriptor order is params.descriptors in both lists.
        top1=expand(f"{RESULTS}/factors/top1/{{descriptor}}.parquet", descriptor=DESCRIPTORS),
        qcsa=expand(f"{RESULTS}/factors/qcsa/{{descriptor}}.parquet", descriptor=DESCRIPTORS),
    output:
        # Policy outermost (params.policies), then descriptor.
        expand(
            f"{RESULTS}/factors/{{policy}}/{{descriptor}}.parquet",
            policy=PLAN.sparse_top1_policies,
            descriptor=DESCRIPTORS,
        ),
    log:
        f"{LOGS}/sparse_top1_factors.log",
    conda:
        "../envs/qcsa.yaml"
    params:
        sequences=SEQUENCES,
        descriptors=DESCRIPTORS,
        policies=PLAN.sparse_top1_policies,
        code=code("sparse_top1_factors.py"),
    script:
        "../scripts/sparse_top1_factors.py"


rule llr_stage:
    """One LLR ablation stage for every descriptor: pair-level admissions and their counts per sequence."""
    input:
        # Descriptor outermost (params.descriptors), then sequence (params.sequences), in the first two lists.
        scores=expand(f"{RESULTS}/scores/{{descriptor}}/{{seq}}.npz", descriptor=DESCRIPTORS, seq=SEQUENCES),
        folds=expand(
            f"{RESULTS}/calibration/{{descriptor}}/{MAIN_HORIZON}/fold-{{seq}}.npz",
            descriptor=DESCRIPTORS,
            seq=SEQUENCES,
        ),
        labels=expand(f"{RESULTS}/labels/{{seq}}.npz", seq=SEQUENCES),
    output:
        expand(f"{RESULTS}/llr_stages/{{stage}}/{{descriptor}}.json", descriptor=DESCRIPTORS, allow_missing=True),
    log:
        f"{LOGS}/llr_stage/{{stage}}.log",
    wildcard_constraints:
        stage="|".join(PLAN.llr_stages),
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=score_files_mem_mb,
        runtime=10,
    params:
        sequences=SEQUENCES,
        descriptors=DESCRIPTORS,
        qcsa=qcsa_settings("directions", horizon=HORIZONS[MAIN_HORIZON]),
        llr_tests=config["llr_tests"],
        code=code("llr_stage.py"),
    script:
        "../scripts/llr_stage.py"


localrules:
    seqslam_proposals,
    sparse_top1_factors,
