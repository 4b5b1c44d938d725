# The shared G-ICP gate (docs/architecture.md): one job per (descriptor, sequence) registers the union of all
# policies' proposals once. Registrations are cached outside the declared outputs (Snakemake deletes
# those before re-running a job) in <gate.cache_dir>/{descriptor}/{seq}/<key>.parquet, keyed by the
# registration settings and the scans, so adding a policy registers only pairs never registered.
# gate.cache_dir (config) is results/<dataset>/gate_cache by default and null for no cache; on a cluster it must
# be on a filesystem every node shares (docs/cluster.md). --delete-all-output leaves it: it is not an output.
# Needs common.smk (PLAN.proposal_policies, gate_cache_folder, GATE_SETTINGS).


rule gate:
    """G-ICP registration of every proposed pair of one sequence not yet in the cache, and the gate table."""
    input:
        proposals=gate_proposals,
        keyframes=f"{RESULTS}/sequences/{{seq}}/keyframes.parquet",
        scans=f"{RESULTS}/sequences/{{seq}}/scans",
    output:
        f"{RESULTS}/gate/{{descriptor}}/{{seq}}.parquet",
    log:
        f"{LOGS}/gate/{{descriptor}}/{{seq}}.log",
    benchmark:
        f"{BENCHMARKS}/gate/{{descriptor}}/{{seq}}.tsv"
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=gate_mem_mb,
        runtime=20,
    params:
        gate=GATE_SETTINGS,
        cache_dir=gate_cache_dir,
        code=code("gate.py"),
    script:
        "../scripts/gate.py"
