# The shared G-ICP gate (docs/architecture.md): one job per (descriptor, sequence) registers the union of all
# policies' proposals once. Registrations are cached outside the declared outputs (Snakemake deletes
# those before re-running a job) in gate_cache/{descriptor}/{seq}/<key>.parquet, keyed by the
# registration settings and the scans, so adding a policy registers only pairs never registered.
# Needs common.smk (PROPOSAL_POLICIES).


def gate_proposals(wildcards):
    """Proposal tables of every policy for the job's descriptor (PROPOSAL_POLICIES read at DAG time)."""
    return expand(f"{RESULTS}/proposals/{{policy}}/{wildcards.descriptor}.parquet", policy=PROPOSAL_POLICIES)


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
    threads: 1
    params:
        gate=config["gate"],
        cache_dir=lambda wc: f"{RESULTS}/gate_cache/{wc.descriptor}/{wc.seq}",
        code=code("gate.py"),
    message:
        "--- Gating the {wildcards.descriptor} proposals of {wildcards.seq}."
    script:
        "../scripts/gate.py"
