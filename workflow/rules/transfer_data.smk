# Fixed-transfer validation data (paper Sec. V-E, Table VI): the transfer sequences and the anchors of each
# evaluation. Simulated from the bridge world of `transfer:` (qcsa.sim.bridge), or, with `transfer.source` set,
# imported from recordings (e.g. the HeLiPR Bridge sequences, config/helipr.yaml) through the reader registry
# (qcsa.io.registry); anchors: qcsa.transfer.anchors. Included only when `transfer:` is set (TRANSFER_STUDY,
# common.smk); the sequences and evaluations are PLAN.transfer's (qcsa.pipeline.plan.TransferPlan).

from qcsa.io.registry import source_manifest
from qcsa.io.sources import parse_transfer_source

TRANSFER_SOURCE = PLAN.transfer.source
TRANSFER_SEQUENCES = PLAN.transfer.sequences
# The evaluations [query, database] (transfer.pairs) and their "<query>__<database>" names.
TRANSFER_PAIRS = PLAN.transfer.pairs
TRANSFER_EVALUATIONS = PLAN.transfer.evaluations


wildcard_constraints:
    tseq="|".join(TRANSFER_SEQUENCES),
    query="|".join(TRANSFER_SEQUENCES),
    database="|".join(TRANSFER_SEQUENCES),


if TRANSFER_SOURCE is None:

    rule simulate_transfer_sequence:
        """Ray-cast one sequence of the bridge world (keyframes every anchors.trajectory_spacing_m)."""
        output:
            keyframes=f"{RESULTS}/transfer/sequences/{{tseq}}/keyframes.parquet",
            scans=directory(f"{RESULTS}/transfer/sequences/{{tseq}}/scans"),
        log:
            f"{LOGS}/simulate_transfer_sequence/{{tseq}}.log",
        benchmark:
            f"{BENCHMARKS}/simulate_transfer_sequence/{{tseq}}.tsv"
        conda:
            "../envs/qcsa.yaml"
        threads: 1
        resources:
            mem_mb=1500,
            runtime=10,
        params:
            world=config["transfer"]["world"],
            drive=config["transfer"]["drive"],
            route_spec=lambda wc: config["transfer"]["routes"][wc.tseq],
            trajectory_spacing_m=config["transfer"]["anchors"]["trajectory_spacing_m"],
            min_keyframes=PLAN.transfer.min_keyframes,
            lidar=config["simulation"]["lidar"],
            odometry=config["simulation"]["odometry"],
            code=code("simulate_transfer_sequence.py"),
        script:
            "../scripts/simulate_transfer_sequence.py"

else:

    rule import_transfer_sequence:
        """Keyframes every anchors.trajectory_spacing_m of travel and their scans of one recorded sequence
        (transfer.source); the reference trajectory is also the odometry (Table VI builds no pose graph)."""
        output:
            keyframes=f"{RESULTS}/transfer/sequences/{{tseq}}/keyframes.parquet",
            scans=directory(f"{RESULTS}/transfer/sequences/{{tseq}}/scans"),
        log:
            f"{LOGS}/import_transfer_sequence/{{tseq}}.log",
        benchmark:
            f"{BENCHMARKS}/import_transfer_sequence/{{tseq}}.tsv"
        conda:
            "../envs/qcsa.yaml"
        threads: 1
        resources:
            mem_mb=4000,
            runtime=60,
        params:
            source=TRANSFER_SOURCE,
            trajectory_spacing_m=config["transfer"]["anchors"]["trajectory_spacing_m"],
            min_keyframes=PLAN.transfer.min_keyframes,
            # Sizes and modification times of the raw files (qcsa.io.registry.source_manifest): editing or
            # replacing a scan or the reference pose file reruns the import and everything after it.
            raw_files=lambda wc: source_manifest(parse_transfer_source(TRANSFER_SOURCE), wc.tseq),
            code=code("import_transfer_sequence.py"),
        script:
            "../scripts/import_transfer_sequence.py"


rule transfer_anchors:
    """Query anchors, database anchors and positive / hard-negative anchor pairs of one evaluation."""
    input:
        query=f"{RESULTS}/transfer/sequences/{{query}}/keyframes.parquet",
        database=f"{RESULTS}/transfer/sequences/{{database}}/keyframes.parquet",
    output:
        transfer_anchors_file("{query}", "{database}"),
    log:
        f"{LOGS}/transfer_anchors/{{query}}__{{database}}.log",
    conda:
        "../envs/qcsa.yaml"
    params:
        anchors=config["transfer"]["anchors"],
        code=code("transfer_anchors.py"),
    script:
        "../scripts/transfer_anchors.py"


localrules:
    transfer_anchors,
