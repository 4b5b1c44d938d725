# Diagnostics of admission beside the paper's tables: calibration validity (does a_delta let a fraction delta
# of held-out hard-negative queries trigger?) and the admission funnel of QCSA, Top1+G-ICP and SeqSLAM (per family)
# and of the MapClosures policies (one run each).
# Needs common.smk (MAIN_HORIZON, qcsa_settings), admission.smk (the factor and proposal files) and map_closures.smk
# (MC_FAMILY, the closures, gate and factor files of MapClosures).


rule calibration_validity:
    """Held-out trigger rates of clear hard-negative and reference-positive queries per fold, family and delta."""
    input:
        # Descriptor outermost (params.descriptors), then sequence (params.sequences).
        scores=expand(f"{RESULTS}/scores/{{descriptor}}/{{seq}}.npz", descriptor=DESCRIPTORS, seq=SEQUENCES),
        folds=expand(
            f"{RESULTS}/calibration/{{descriptor}}/{MAIN_HORIZON}/fold-{{seq}}.npz",
            descriptor=DESCRIPTORS,
            seq=SEQUENCES,
        ),
        labels=expand(f"{RESULTS}/labels/{{seq}}.npz", seq=SEQUENCES),
    output:
        tex=f"{PAPER_TABLES}/calibration_validity.tex",
        csv=report(
            f"{RESULTS}/tables/calibration_validity.csv",
            caption="../../report/calibration_validity.rst",
            category="Calibration",
            subcategory="All descriptors",
            labels={"item": "table"},
        ),
        figure=report(
            f"{RESULTS}/figures/calibration_validity.png",
            caption="../../report/calibration_validity_figure.rst",
            category="Calibration",
            subcategory="All descriptors",
            labels={"item": "validity figure"},
        ),
    log:
        f"{LOGS}/calibration_validity.log",
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=score_files_mem_mb,
        runtime=10,
    params:
        dataset=DATASET,
        sequences=SEQUENCES,
        descriptors=DESCRIPTORS,
        qcsa=qcsa_settings("delta", "directions", "horizon"),
        sweeps=config_keys("sweeps", "delta"),
        labels=config_keys("labels", "overlap_min_pairs", "overlap_max_gap"),
        code=code("calibration_validity.py"),
    script:
        "../scripts/calibration_validity.py"


rule admission_funnel:
    """Stage counts of QCSA, Top1+G-ICP and SeqSLAM per family and pooled, and of the MapClosures policies, checked
    against their factor files."""
    input:
        # Descriptor outermost (params.descriptors), then sequence (params.sequences), in these four lists.
        scores=expand(f"{RESULTS}/scores/{{descriptor}}/{{seq}}.npz", descriptor=DESCRIPTORS, seq=SEQUENCES),
        folds=expand(
            f"{RESULTS}/calibration/{{descriptor}}/{MAIN_HORIZON}/fold-{{seq}}.npz",
            descriptor=DESCRIPTORS,
            seq=SEQUENCES,
        ),
        gate=expand(f"{RESULTS}/gate/{{descriptor}}/{{seq}}.parquet", descriptor=DESCRIPTORS, seq=SEQUENCES),
        # Policy outermost (params.policies, params.proposal_policies), then descriptor.
        factors=expand(
            f"{RESULTS}/factors/{{policy}}/{{descriptor}}.parquet",
            policy=PLAN.funnel_family_policies,
            descriptor=DESCRIPTORS,
        ),
        proposals=expand(
            f"{RESULTS}/proposals/{{policy}}/{{descriptor}}.parquet",
            policy=PLAN.funnel_proposal_policies,
            descriptor=DESCRIPTORS,
        ),
        # Sequence order.
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=SEQUENCES),
        labels=expand(f"{RESULTS}/labels/{{seq}}.npz", seq=SEQUENCES),
        # MapClosures (params.map_closures_policies): its closures and the gate tables of its closures in sequence
        # order (the gate tables when one of its policies passes the gate), its factor files in policy order.
        closures=(
            expand(rules.map_closures_closures.output[0], seq=SEQUENCES) if PLAN.funnel_map_closures_policies else []
        ),
        map_closures_gate=(
            expand(f"{RESULTS}/gate/{MC_FAMILY}/{{seq}}.parquet", seq=SEQUENCES)
            if any(PLAN.map_closures_policies[p] for p in PLAN.funnel_map_closures_policies)
            else []
        ),
        map_closures_factors=expand(
            f"{RESULTS}/factors/{{policy}}/{MC_FAMILY}.parquet", policy=PLAN.funnel_map_closures_policies
        ),
    output:
        tex=f"{PAPER_TABLES}/admission_funnel.tex",
        csv=report(
            f"{RESULTS}/tables/admission_funnel.csv",
            caption="../../report/admission_funnel.rst",
            category="Diagnostics",
            subcategory="Admission funnel",
            labels={"item": "table"},
        ),
        figure=report(
            f"{RESULTS}/figures/admission_funnel.png",
            caption="../../report/admission_funnel_figure.rst",
            category="Diagnostics",
            subcategory="Admission funnel",
            labels={"item": "funnel figure"},
        ),
    log:
        f"{LOGS}/admission_funnel.log",
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=score_files_mem_mb,
        runtime=10,
    params:
        dataset=DATASET,
        sequences=SEQUENCES,
        descriptors=DESCRIPTORS,
        policies=PLAN.funnel_family_policies,
        proposal_policies=PLAN.funnel_proposal_policies,
        map_closures_policies=PLAN.funnel_map_closures_policies,
        exclusion=config["retrieval"]["exclusion_frames"],
        qcsa=qcsa_settings("delta", "directions", "horizon", "representatives", "suppression_frames"),
        gate=GATE_SETTINGS,
        labels=config_keys(
            "labels",
            "cluster_size_m",
            "overlap_min_pairs",
            "overlap_max_gap",
            "loop_max_distance_m",
            "loop_max_rotation_deg",
        ),
        diagnostics=config_keys("diagnostics", "near_miss_m"),
        code=code("admission_funnel.py"),
    script:
        "../scripts/admission_funnel.py"
