# The runtime table (paper Sec. V-F, docs/architecture.md): QCSA's descriptor-stage overhead, G-ICP/q and the gate
# cost on the aliasing-heavy sequence (or config runtime.sequence), timed in one thread (qcsa.diagnostics.runtime).
# The timed sequence is chosen when the job runs, from the dataset table, so the inputs cover every sequence.
# The registrations are timed in their own job over the proposals (QCSA's at the loosest delta), so that a delta
# override repeats only the cheap admission timing. MapClosures' rows (no descriptor) read the timing its closures
# job recorded on the timed sequence, and its closures' pairs are registered in the gate timing job as well.
# Needs map_closures.smk (its closures, proposal and factor rules, MC_FAMILY).


rule gate_timing:
    """Every pair Top1 or QCSA (at the loosest delta) proposes on the timed sequence, and every MapClosures closure's
    pair there, registered afresh in one thread."""
    input:
        dataset=rules.dataset_table.output.csv,
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=SEQUENCES),
        scans=expand(f"{RESULTS}/sequences/{{seq}}/scans", seq=SEQUENCES),
        # Descriptor order is params.descriptors in both lists.
        top1_proposals=expand(f"{RESULTS}/proposals/top1/{{descriptor}}.parquet", descriptor=DESCRIPTORS),
        qcsa_proposals=expand(
            f"{RESULTS}/proposals/{PLAN.qcsa_proposals[MAIN_HORIZON]}/{{descriptor}}.parquet", descriptor=DESCRIPTORS
        ),
        map_closures_proposals=rules.map_closures_proposals.output[0],
    output:
        f"{RESULTS}/diagnostics/runtime/gate_timing.parquet",
    log:
        f"{LOGS}/gate_timing.log",
    benchmark:
        f"{BENCHMARKS}/gate_timing.tsv"
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=1500,
        runtime=30,
    params:
        descriptors=DESCRIPTORS,
        sequences=SEQUENCES,
        runtime=config_keys("runtime", "sequence", "gate_sample_pairs"),
        gate=GATE_SETTINGS,
        map_closures_family=MC_FAMILY,
        code=code("gate_timing.py"),
    script:
        "../scripts/gate_timing.py"


rule runtime_table:
    """The online verifier cost per query of QCSA and Top1+G-ICP on the timed sequence, single-threaded, and
    MapClosures' cost per keyframe there."""
    input:
        dataset=rules.dataset_table.output.csv,
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=SEQUENCES),
        gate_timing=rules.gate_timing.output[0],
        # Descriptor outermost (params.descriptors), then sequence (params.sequences), in the next three lists.
        scores=expand(f"{RESULTS}/scores/{{descriptor}}/{{seq}}.npz", descriptor=DESCRIPTORS, seq=SEQUENCES),
        folds=expand(
            f"{RESULTS}/calibration/{{descriptor}}/{MAIN_HORIZON}/fold-{{seq}}.npz",
            descriptor=DESCRIPTORS,
            seq=SEQUENCES,
        ),
        gate=expand(f"{RESULTS}/gate/{{descriptor}}/{{seq}}.parquet", descriptor=DESCRIPTORS, seq=SEQUENCES),
        top1_proposals=expand(f"{RESULTS}/proposals/top1/{{descriptor}}.parquet", descriptor=DESCRIPTORS),
        top1_factors=expand(f"{RESULTS}/factors/top1/{{descriptor}}.parquet", descriptor=DESCRIPTORS),
        qcsa_factors=expand(f"{RESULTS}/factors/qcsa/{{descriptor}}.parquet", descriptor=DESCRIPTORS),
        # MapClosures' closures files (their timings, in params.sequences order) and its policies' factor files (their
        # counters, in params.map_closures_policies order).
        map_closures=expand(rules.map_closures_closures.output[0], seq=SEQUENCES),
        map_closures_factors=expand(rules.map_closures_factors.output[0], policy=PLAN.map_closures_policies),
    output:
        tex=f"{PAPER_TABLES}/runtime.tex",
        csv=report(
            f"{RESULTS}/tables/runtime.csv",
            caption="../../report/runtime.rst",
            category="Runtime (Sec. V-F)",
            subcategory="Table",
            labels={"item": "table"},
        ),
    log:
        f"{LOGS}/runtime_table.log",
    benchmark:
        f"{BENCHMARKS}/runtime_table.tsv"
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=30,
    params:
        descriptors=DESCRIPTORS,
        sequences=SEQUENCES,
        runtime=config["runtime"],
        qcsa=qcsa_settings(
            "delta", "directions", "representatives", "suppression_frames", horizon=HORIZONS[MAIN_HORIZON]
        ),
        labels=config["labels"],
        gate=GATE_SETTINGS,
        map_closures_policies=list(PLAN.map_closures_policies),
        map_closures_family=MC_FAMILY,
        code=code("runtime_table.py"),
    script:
        "../scripts/runtime_table.py"
