# MapClosures (PRBonn map-closures 2.2.0, issue 34) as a loop-closure engine: local maps along each sequence's
# odometry, its closures between them and their keyframe-pair loop factors (qcsa.admission.map_closures). The engine
# runs in its own venv, <venv>-map-closures (tools/setup.sh, envs/map_closures.txt, with the fixed std::random_device
# of envs/map_closures_random_device.c), started by the script through subprocess.
# Its two policies (PLAN.map_closures_policies: map_closures, map_closures_gicp; qcsa.admission.map_closures_factors)
# use no descriptor, so their files carry PLAN.map_closures_family in the descriptor slot and have rules of their own
# running the generic scripts (gate.py, pgo.py, robust_backend.py, ate_attribution.py) with that one "family".
# Needs common.smk (PLAN, GATE_SETTINGS, gate_cache_folder, gate_mem_mb, config_keys).

import hashlib
from pathlib import Path

from qcsa.provenance import PACKAGE_DIR

# The job's code: the script's qcsa modules (code()), plus the bytes of the worker the venv runs (a script no module
# imports), of the venv's pinned versions and of its fixed std::random_device.
MAP_CLOSURES_CODE = "-".join(
    [
        code("map_closures_closures.py"),
        *(
            hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]
            for path in (
                PACKAGE_DIR / "admission" / "map_closures_worker.py",
                Path(workflow.current_basedir).resolve().parents[1] / "envs" / "map_closures.txt",
                Path(workflow.current_basedir).resolve().parents[1] / "envs" / "map_closures_random_device.c",
            )
        ),
    ]
)


rule map_closures_closures:
    """MapClosures on one sequence: local maps every map_closures.local_map_length_m of odometry travel, its
    closures between them, and each closure as a loop factor between the maps' anchor keyframes."""
    input:
        keyframes=f"{RESULTS}/sequences/{{seq}}/keyframes.parquet",
        scans=f"{RESULTS}/sequences/{{seq}}/scans",
    output:
        f"{RESULTS}/map_closures/closures/{{seq}}.npz",
    log:
        f"{LOGS}/map_closures_closures/{{seq}}.log",
    benchmark:
        f"{BENCHMARKS}/map_closures_closures/{{seq}}.tsv"
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=3000,
        runtime=20,
    params:
        map_closures=config["map_closures"],
        code=MAP_CLOSURES_CODE,
    script:
        "../scripts/map_closures_closures.py"


rule map_closures:
    """MapClosures' closures on every evaluation and training sequence (its parameters are chosen on the latter)."""
    input:
        expand(rules.map_closures_closures.output[0], seq=SEQUENCES + TRAINING_SEQUENCES),


localrules:
    map_closures,


# The name MapClosures' files carry in place of a descriptor family (qcsa.policies.MAP_CLOSURES_FAMILY).
MC_FAMILY = PLAN.map_closures_family
# The MapClosures table's (policy, family) runs: QCSA and Top1+G-ICP per descriptor family, MapClosures' one each.
MC_TABLE_RUNS = [
    (policy, family)
    for policy in PLAN.map_closures_table_policies
    for family in ([MC_FAMILY] if policy in PLAN.map_closures_policies else DESCRIPTORS)
]


rule map_closures_proposals:
    """MapClosures' closures above its inlier threshold on every evaluation sequence, for the shared gate."""
    input:
        # Sequence order is params.sequences.
        closures=expand(rules.map_closures_closures.output[0], seq=SEQUENCES),
    output:
        f"{RESULTS}/proposals/{PLAN.map_closures_proposals}/{MC_FAMILY}.parquet",
    log:
        f"{LOGS}/map_closures_proposals.log",
    conda:
        "../envs/qcsa.yaml"
    params:
        sequences=SEQUENCES,
        code=code("map_closures_proposals.py"),
    script:
        "../scripts/map_closures_proposals.py"


rule map_closures_gate:
    """The shared G-ICP gate (gate.smk's script, library and cache) on MapClosures' closures of one sequence."""
    input:
        proposals=[rules.map_closures_proposals.output[0]],
        keyframes=f"{RESULTS}/sequences/{{seq}}/keyframes.parquet",
        scans=f"{RESULTS}/sequences/{{seq}}/scans",
    output:
        f"{RESULTS}/gate/{MC_FAMILY}/{{seq}}.parquet",
    log:
        f"{LOGS}/gate/{MC_FAMILY}/{{seq}}.log",
    benchmark:
        f"{BENCHMARKS}/gate/{MC_FAMILY}/{{seq}}.tsv"
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=gate_mem_mb,
        runtime=20,
    params:
        gate=GATE_SETTINGS,
        # gate.cache_dir/map_closures/<seq> (None without a cache).
        cache_dir=lambda wc: gate_cache_folder(MC_FAMILY, wc.seq),
        code=code("gate.py"),
    script:
        "../scripts/gate.py"


rule map_closures_factors:
    """The loop factors of one MapClosures policy on every evaluation sequence (its own or the gate's)."""
    input:
        # Sequence order is params.sequences for every list.
        closures=expand(rules.map_closures_closures.output[0], seq=SEQUENCES),
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=SEQUENCES),
        labels=expand(f"{RESULTS}/labels/{{seq}}.npz", seq=SEQUENCES),
        # The gate tables when the policy's factors pass the gate (map_closures_gicp), else none.
        gate=lambda wc: (
            expand(f"{RESULTS}/gate/{MC_FAMILY}/{{seq}}.parquet", seq=SEQUENCES)
            if PLAN.map_closures_policies[wc.policy]
            else []
        ),
    output:
        f"{RESULTS}/factors/{{policy}}/{MC_FAMILY}.parquet",
    log:
        f"{LOGS}/map_closures_factors/{{policy}}.log",
    wildcard_constraints:
        policy="|".join(PLAN.map_closures_policies),
    conda:
        "../envs/qcsa.yaml"
    params:
        sequences=SEQUENCES,
        gate_on=lambda wc: PLAN.map_closures_policies[wc.policy],
        gate=GATE_SETTINGS,
        exclusion=config["retrieval"]["exclusion_frames"],
        code=code("map_closures_factors.py"),
    script:
        "../scripts/map_closures_factors.py"


rule map_closures_pgo:
    """Pose graphs and the metrics record of one MapClosures policy (pgo.smk's script, one "family")."""
    input:
        factors=[f"{RESULTS}/factors/{{policy}}/{MC_FAMILY}.parquet"],
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=SEQUENCES),
        labels=expand(f"{RESULTS}/labels/{{seq}}.npz", seq=SEQUENCES),
    output:
        trajectories=[f"{RESULTS}/pgo/{{policy}}/{MC_FAMILY}.parquet"],
        metrics=[f"{RESULTS}/metrics/{{policy}}/{MC_FAMILY}.json"],
    log:
        f"{LOGS}/pgo/{{policy}}.log",
    wildcard_constraints:
        policy="|".join(PLAN.map_closures_policies),
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        sequences=SEQUENCES,
        descriptors=[MC_FAMILY],
        pgo=config["pgo"],
        labels=config["labels"],
        diagnostics=config_keys("diagnostics", "harmful_error_m", "harmful_error_deg"),
        code=code("pgo.py"),
    script:
        "../scripts/pgo.py"


rule map_closures_robust_backend:
    """Every robust back end on one MapClosures policy's factors (robust_backends.smk's script, one "family")."""
    input:
        factors=[f"{RESULTS}/factors/{{policy}}/{MC_FAMILY}.parquet"],
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=SEQUENCES),
    output:
        # Back-end order is params.backends.
        expand(
            f"{RESULTS}/robust_backends/{{policy}}/{{backend}}.csv", backend=PLAN.robust_backends, allow_missing=True
        ),
    log:
        f"{LOGS}/robust_backend/{{policy}}.log",
    wildcard_constraints:
        policy="|".join(PLAN.robust_map_closures_policies),
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=20,
    params:
        sequences=SEQUENCES,
        descriptors=[MC_FAMILY],
        backends=PLAN.robust_backends,
        pgo=config["pgo"],
        robust_backends=PLAN.robust_backend_settings,
        diagnostics=config_keys("diagnostics", "harmful_error_m", "harmful_error_deg"),
        code=code("robust_backend.py"),
    script:
        "../scripts/robust_backend.py"


rule map_closures_ate_attribution:
    """ATE attribution of one MapClosures policy (ate_attribution.smk's script, one "family")."""
    input:
        factors=[f"{RESULTS}/factors/{{policy}}/{MC_FAMILY}.parquet"],
        keyframes=expand(f"{RESULTS}/sequences/{{seq}}/keyframes.parquet", seq=SEQUENCES),
    output:
        [f"{RESULTS}/diagnostics/ate_attribution/{{policy}}/{MC_FAMILY}.csv"],
    log:
        f"{LOGS}/ate_attribution/{{policy}}.log",
    wildcard_constraints:
        policy="|".join(PLAN.map_closures_policies),
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        sequences=SEQUENCES,
        descriptors=[MC_FAMILY],
        pgo=config["pgo"],
        diagnostics=config["diagnostics"],
        labels=config["labels"],
        code=code("ate_attribution.py"),
    script:
        "../scripts/ate_attribution.py"


rule map_closures_table:
    """MapClosures beside QCSA and Top1+G-ICP (aggregated over the families as in Table I) and odometry only."""
    input:
        # One file per (policy, family) of params.runs, in that order, in both lists.
        metrics=[f"{RESULTS}/metrics/{policy}/{family}.json" for policy, family in MC_TABLE_RUNS],
        ate_attribution=[
            f"{RESULTS}/diagnostics/ate_attribution/{policy}/{family}.csv" for policy, family in MC_TABLE_RUNS
        ],
        odometry=f"{RESULTS}/metrics/odometry.json",
    output:
        tex=f"{PAPER_TABLES}/map_closures.tex",
        csv=report(
            f"{RESULTS}/tables/map_closures.csv",
            caption="../../report/map_closures.rst",
            category="Beyond the paper: MapClosures",
            subcategory="Table",
            labels={"item": "table"},
        ),
    log:
        f"{LOGS}/map_closures_table.log",
    conda:
        "../envs/qcsa.yaml"
    params:
        dataset=DATASET,
        policies=PLAN.map_closures_table_policies,
        runs=MC_TABLE_RUNS,
        descriptors=DESCRIPTORS,
        sequences=SEQUENCES,
        map_closures=config["map_closures"],
        gate=GATE_SETTINGS,
        diagnostics=config_keys("diagnostics", "harmful_error_m", "harmful_error_deg", "removal_counts"),
        code=code("map_closures_table.py"),
    script:
        "../scripts/map_closures_table.py"


localrules:
    map_closures_proposals,
    map_closures_factors,
    map_closures_table,
