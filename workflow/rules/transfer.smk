# Fixed-transfer validation, evaluation (paper Sec. V-E, Table VI `helipr_fixed`; qcsa.transfer.evaluation): the
# transfer sequences' descriptors (the library's extraction, parameters and weights), cross-sequence scores,
# QCSA's gate requests, the gate, the five policies' counts and the table, with the library calibration fitted on
# all evaluation sequences (calibration.smk's `calibration` job writes it beside the LOSO folds). Every threshold
# is the library's (qcsa, llr_tests, gate, calibration/.../all.npz); of `transfer:` only evaluation.segment_steps
# is read. MapClosures' two rows (qcsa.transfer.map_closures: one run per evaluation, no descriptor family) come from
# transfer_map_closures (both sequences' local maps, the database's first, in one MapClosures run), its gate requests,
# their gate and its outcomes. Needs common.smk, calibration.smk, descriptors.smk (EXTRACT_CODE, SCORE_CODE),
# map_closures.smk (MAP_CLOSURES_CODE) and transfer_data.smk; included only when `transfer:` is set.

# The library calibration every transfer job reads: fitted on all evaluation sequences at the main horizon.
LIBRARY_CALIBRATION = f"{RESULTS}/calibration/{{descriptor}}/{MAIN_HORIZON}/all.npz"
TRANSFER_QCSA = qcsa_settings("delta", "horizon", "directions", "representatives")
# The gate's requests are made at the loosest configured delta (as the library's QCSA proposals, common.smk),
# a superset of every delta up to it; transfer_outcome picks the main delta's triggers among them, so a delta
# override within that range reruns no transfer proposal or gate job.
TRANSFER_PROPOSAL_QCSA = TRANSFER_QCSA | {"delta": PLAN.loosest_delta}
TRANSFER_EVALUATION = config["transfer"]["evaluation"]
# MapClosures' transfer files carry its pseudo-family in the descriptor slot; its job's code is its script's modules
# and, as the library MapClosures job's, the worker, the venv's pins and the fixed std::random_device.
TRANSFER_MC_FAMILY = PLAN.map_closures_family
TRANSFER_MC_CODE = "-".join([code("transfer_map_closures.py"), *MAP_CLOSURES_CODE.split("-")[1:]])


rule transfer_descriptors:
    """One descriptor per keyframe of a transfer sequence: the library's extraction job and weights."""
    input:
        unpack(descriptor_weights),
        keyframes=f"{TRANSFER}/sequences/{{tseq}}/keyframes.parquet",
        scans=f"{TRANSFER}/sequences/{{tseq}}/scans",
    output:
        descriptors=f"{TRANSFER}/descriptors/{{descriptor}}/{{tseq}}.npy",
        timing=f"{TRANSFER}/descriptors/{{descriptor}}/{{tseq}}.timing.json",
    log:
        f"{LOGS}/transfer_descriptors/{{descriptor}}/{{tseq}}.log",
    benchmark:
        f"{BENCHMARKS}/transfer_descriptors/{{descriptor}}/{{tseq}}.tsv"
    conda:
        "../envs/qcsa.yaml"
    threads: descriptor_threads
    resources:
        mem_mb=1800,
        runtime=20,
    params:
        entry=lambda wc: config["descriptors"][wc.descriptor],
        weights_sha256=configured_weights_sha256,
        code=lambda wc: descriptor_code(EXTRACT_CODE, wc.descriptor),
    script:
        "../scripts/extract_descriptors.py"


rule transfer_scores:
    """Every keyframe of the query sequence against every keyframe of the database sequence (cross-sequence)."""
    input:
        queries=f"{TRANSFER}/descriptors/{{descriptor}}/{{query_seq}}.npy",
        database=f"{TRANSFER}/descriptors/{{descriptor}}/{{database_seq}}.npy",
    output:
        scores=f"{TRANSFER}/scores/{{descriptor}}/{{query_seq}}__{{database_seq}}.npz",
        timing=f"{TRANSFER}/scores/{{descriptor}}/{{query_seq}}__{{database_seq}}.timing.json",
    log:
        f"{LOGS}/transfer_scores/{{descriptor}}/{{query_seq}}__{{database_seq}}.log",
    benchmark:
        f"{BENCHMARKS}/transfer_scores/{{descriptor}}/{{query_seq}}__{{database_seq}}.tsv"
    wildcard_constraints:
        query_seq="|".join(TRANSFER_SEQUENCES),
        database_seq="|".join(TRANSFER_SEQUENCES),
    conda:
        "../envs/qcsa.yaml"
    # One thread: a score job is mostly process start and one-thread scoring (LiDAR Iris alone gains from a
    # second thread), so -j2 runs two side by side; `snakemake --set-threads <rule>=N` raises it.
    threads: 1
    resources:
        mem_mb=score_matrix_mem_mb,
        runtime=10,
    params:
        entry=lambda wc: config["descriptors"][wc.descriptor],
        retrieval=config["retrieval"],
        code=lambda wc: descriptor_code(SCORE_CODE, wc.descriptor),
    script:
        "../scripts/score_matrix.py"


rule transfer_proposals:
    """QCSA's representatives of the query anchors that reach the library's a_delta at the loosest delta."""
    input:
        scores=f"{TRANSFER}/scores/{{descriptor}}/{{query}}__{{database}}.npz",
        anchors=transfer_anchors_file("{query}", "{database}"),
        calibration=LIBRARY_CALIBRATION,
    output:
        f"{TRANSFER}/proposals/{{descriptor}}/{{query}}__{{database}}.parquet",
    log:
        f"{LOGS}/transfer_proposals/{{descriptor}}/{{query}}__{{database}}.log",
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        qcsa=TRANSFER_PROPOSAL_QCSA,
        retrieval=config_keys("retrieval", "top_m"),
        evaluation=TRANSFER_EVALUATION,
        code=code("transfer_proposals.py"),
    script:
        "../scripts/transfer_proposals.py"


rule transfer_gate:
    """G-ICP registration of QCSA's cross-sequence requests not yet in the cache, and the gate table."""
    input:
        proposals=f"{TRANSFER}/proposals/{{descriptor}}/{{query}}__{{database}}.parquet",
        query_scans=f"{TRANSFER}/sequences/{{query}}/scans",
        database_scans=f"{TRANSFER}/sequences/{{database}}/scans",
    output:
        f"{TRANSFER}/gate/{{descriptor}}/{{query}}__{{database}}.parquet",
    log:
        f"{LOGS}/transfer_gate/{{descriptor}}/{{query}}__{{database}}.log",
    benchmark:
        f"{BENCHMARKS}/transfer_gate/{{descriptor}}/{{query}}__{{database}}.tsv"
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=20,
    params:
        gate=GATE_SETTINGS,
        cache_dir=transfer_gate_cache_dir,
        code=code("transfer_gate.py"),
    script:
        "../scripts/transfer_gate.py"


rule transfer_outcome:
    """The five Table VI policies on every evaluation of every family: accepted, TP/FP and hard-negative counts.

    One job for all (family, evaluation): an evaluation takes a fraction of a second, a job's start-up seconds.
    """
    input:
        # Descriptor outermost (params.descriptors), then evaluation (params.pairs), in every list but anchors.
        scores=expand(
            f"{TRANSFER}/scores/{{descriptor}}/{{evaluation}}.npz",
            descriptor=DESCRIPTORS,
            evaluation=TRANSFER_EVALUATIONS,
        ),
        anchors=[transfer_anchors_file(query, database) for query, database in TRANSFER_PAIRS],
        calibration=expand(LIBRARY_CALIBRATION, descriptor=DESCRIPTORS),
        gate=expand(
            f"{TRANSFER}/gate/{{descriptor}}/{{evaluation}}.parquet",
            descriptor=DESCRIPTORS,
            evaluation=TRANSFER_EVALUATIONS,
        ),
    output:
        expand(
            f"{TRANSFER}/outcomes/{{descriptor}}/{{evaluation}}.json",
            descriptor=DESCRIPTORS,
            evaluation=TRANSFER_EVALUATIONS,
        ),
    log:
        f"{LOGS}/transfer_outcome.log",
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        descriptors=DESCRIPTORS,
        pairs=TRANSFER_PAIRS,
        qcsa=TRANSFER_QCSA,
        retrieval=config_keys("retrieval", "top_m"),
        evaluation=TRANSFER_EVALUATION,
        llr_tests=config["llr_tests"],
        gate=GATE_SETTINGS,
        code=code("transfer_outcome.py"),
    script:
        "../scripts/transfer_outcome.py"


rule transfer_map_closures:
    """MapClosures across one evaluation: local maps of both sequences along their odometry (map_closures:), the
    database's added first, and the closures from a query map to a database map."""
    input:
        query_keyframes=f"{TRANSFER}/sequences/{{query}}/keyframes.parquet",
        query_scans=f"{TRANSFER}/sequences/{{query}}/scans",
        database_keyframes=f"{TRANSFER}/sequences/{{database}}/keyframes.parquet",
        database_scans=f"{TRANSFER}/sequences/{{database}}/scans",
    output:
        f"{TRANSFER}/map_closures/{{query}}__{{database}}.npz",
    log:
        f"{LOGS}/transfer_map_closures/{{query}}__{{database}}.log",
    benchmark:
        f"{BENCHMARKS}/transfer_map_closures/{{query}}__{{database}}.tsv"
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=3000,
        runtime=30,
    params:
        map_closures=config["map_closures"],
        code=TRANSFER_MC_CODE,
    script:
        "../scripts/transfer_map_closures.py"


rule transfer_map_closures_proposals:
    """MapClosures' accepted anchor pairs of one evaluation (its best closure above the inlier threshold placing
    each query anchor of the query map) as transfer gate requests."""
    input:
        closures=rules.transfer_map_closures.output[0],
        anchors=transfer_anchors_file("{query}", "{database}"),
        query_keyframes=f"{TRANSFER}/sequences/{{query}}/keyframes.parquet",
        database_keyframes=f"{TRANSFER}/sequences/{{database}}/keyframes.parquet",
    output:
        f"{TRANSFER}/proposals/{TRANSFER_MC_FAMILY}/{{query}}__{{database}}.parquet",
    log:
        f"{LOGS}/transfer_map_closures_proposals/{{query}}__{{database}}.log",
    conda:
        "../envs/qcsa.yaml"
    params:
        top_m=config["retrieval"]["top_m"],
        code=code("transfer_map_closures_proposals.py"),
    script:
        "../scripts/transfer_map_closures_proposals.py"


rule transfer_map_closures_gate:
    """The shared G-ICP gate (transfer_gate's script and cache) on MapClosures' requests of one evaluation."""
    input:
        proposals=rules.transfer_map_closures_proposals.output[0],
        query_scans=f"{TRANSFER}/sequences/{{query}}/scans",
        database_scans=f"{TRANSFER}/sequences/{{database}}/scans",
    output:
        f"{TRANSFER}/gate/{TRANSFER_MC_FAMILY}/{{query}}__{{database}}.parquet",
    log:
        f"{LOGS}/transfer_gate/{TRANSFER_MC_FAMILY}/{{query}}__{{database}}.log",
    benchmark:
        f"{BENCHMARKS}/transfer_gate/{TRANSFER_MC_FAMILY}/{{query}}__{{database}}.tsv"
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=20,
    params:
        gate=GATE_SETTINGS,
        cache_dir=lambda wc: gate_cache_folder("transfer", TRANSFER_MC_FAMILY, f"{wc.query}__{wc.database}"),
        code=code("transfer_gate.py"),
    script:
        "../scripts/transfer_gate.py"


rule transfer_map_closures_outcome:
    """MapClosures' two Table VI policies on every evaluation: accepted, TP/FP and hard-negative counts."""
    input:
        # Evaluation order is params.pairs; keyframes in params.sequences order.
        closures=[f"{TRANSFER}/map_closures/{query}__{database}.npz" for query, database in TRANSFER_PAIRS],
        anchors=[transfer_anchors_file(query, database) for query, database in TRANSFER_PAIRS],
        proposals=expand(
            f"{TRANSFER}/proposals/{TRANSFER_MC_FAMILY}/{{evaluation}}.parquet", evaluation=TRANSFER_EVALUATIONS
        ),
        gate=expand(f"{TRANSFER}/gate/{TRANSFER_MC_FAMILY}/{{evaluation}}.parquet", evaluation=TRANSFER_EVALUATIONS),
        keyframes=expand(f"{TRANSFER}/sequences/{{tseq}}/keyframes.parquet", tseq=TRANSFER_SEQUENCES),
    output:
        expand(f"{TRANSFER}/outcomes/{TRANSFER_MC_FAMILY}/{{evaluation}}.json", evaluation=TRANSFER_EVALUATIONS),
    log:
        f"{LOGS}/transfer_map_closures_outcome.log",
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        pairs=TRANSFER_PAIRS,
        sequences=TRANSFER_SEQUENCES,
        family=TRANSFER_MC_FAMILY,
        top_m=config["retrieval"]["top_m"],
        gate=GATE_SETTINGS,
        code=code("transfer_map_closures_outcome.py"),
    script:
        "../scripts/transfer_map_closures_outcome.py"


rule helipr_fixed_table:
    """Table VI: the policies aggregated over the families and evaluations (per-family rows in the CSV), then
    MapClosures' two policies aggregated over the evaluations."""
    input:
        expand(
            f"{TRANSFER}/outcomes/{{descriptor}}/{{evaluation}}.json",
            descriptor=DESCRIPTORS,
            evaluation=TRANSFER_EVALUATIONS,
        ),
        rules.transfer_map_closures_outcome.output,
    output:
        tex=f"{PAPER_TABLES}/helipr_fixed.tex",
        csv=report(
            f"{RESULTS}/tables/helipr_fixed.csv",
            caption="../../report/helipr_fixed.rst",
            category="Table VI: fixed transfer",
            subcategory="Table",
            labels={"item": "table"},
        ),
    log:
        f"{LOGS}/helipr_fixed_table.log",
    conda:
        "../envs/qcsa.yaml"
    params:
        dataset=DATASET,
        pairs=TRANSFER_PAIRS,
        descriptors=DESCRIPTORS,
        qcsa=TRANSFER_QCSA,
        evaluation=TRANSFER_EVALUATION,
        llr_tests=config["llr_tests"],
        gate=GATE_SETTINGS,
        map_closures=config["map_closures"],
        code=code("transfer_table.py"),
    script:
        "../scripts/transfer_table.py"


rule transfer_retrieval_table:
    """Beside Table VI: R@1, R@M, the true place's rank and the rank-1 offset on the anchors, per family."""
    input:
        scores=expand(
            f"{TRANSFER}/scores/{{descriptor}}/{{evaluation}}.npz",
            descriptor=DESCRIPTORS,
            evaluation=TRANSFER_EVALUATIONS,
        ),
        anchors=[transfer_anchors_file(query, database) for query, database in TRANSFER_PAIRS],
    output:
        tex=f"{PAPER_TABLES}/transfer_retrieval.tex",
        csv=report(
            f"{RESULTS}/tables/transfer_retrieval.csv",
            caption="../../report/transfer_retrieval.rst",
            category="Table VI: fixed transfer",
            subcategory="Retrieval on the anchors",
            labels={"item": "table"},
        ),
    log:
        f"{LOGS}/transfer_retrieval_table.log",
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        # One score file at a time (a few MB: anchors x anchors of two bridge sequences).
        mem_mb=1500,
        runtime=10,
    params:
        dataset=DATASET,
        pairs=TRANSFER_PAIRS,
        # The anchors file of each score file, in the order of input.scores (descriptor outermost).
        anchor_of_scores=[
            transfer_anchors_file(query, database) for _ in DESCRIPTORS for query, database in TRANSFER_PAIRS
        ],
        top_m=config["retrieval"]["top_m"],
        positive_max_m=config["transfer"]["anchors"]["positive_max_m"],
        code=code("transfer_retrieval_table.py"),
    script:
        "../scripts/transfer_retrieval_table.py"


localrules:
    helipr_fixed_table,
    transfer_map_closures_proposals,
