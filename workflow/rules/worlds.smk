# The worlds study, outside `all` (`snakemake -j2 worlds`): the claims table (claims.smk) on the world overlays
# config/world_<name>.yaml, one row block per world after the default run's (qcsa.report.claims_worlds).
# Include it after claims.smk. Each world is a nested Snakemake run of `claims_table` on its merged config
# under results/world_<name>/, so its outputs never touch this run's. world_config and world_settings: inputs.smk.

from qcsa.pipeline.worlds import WORLD_DESCRIPTIONS, WORLDS, pipeline_hash


rule world_config:
    """The merged configuration one study world runs (overlay on config/config.yaml, null removes a key)."""
    output:
        "results/world_{world}/config.yaml",
    log:
        f"{LOGS}/world_config/{{world}}.log",
    conda:
        "../envs/qcsa.yaml"
    params:
        config=lambda wildcards: world_config(wildcards.world),
        code=code("claims_worlds_config.py"),
    script:
        "../scripts/claims_worlds_config.py"


rule world_claims:
    """The claims table of one study world: a nested Snakemake run of `claims_table` on its configuration. It
    reruns whenever a pipeline source changes (pipeline_hash); the nested run then redoes only its stale jobs."""
    input:
        rules.world_config.output,
    output:
        f"{RESULTS}/worlds/{{world}}/claims.csv",
    log:
        f"{LOGS}/world_claims/{{world}}.log",
    conda:
        "../envs/qcsa.yaml"
    # All cores (capped at --cores): the nested run schedules its own jobs.
    threads: lambda wildcards: workflow.cores or 1
    resources:
        mem_mb=8000,
        runtime=240,
    params:
        python=sys.executable,
        snakefile=workflow.main_snakefile,
        pipeline=pipeline_hash(workflow.basedir),
    shell:
        "{params.python} -m snakemake claims_table --snakefile {params.snakefile} --nolock -j{threads} "
        "--replace-workflow-config --configfile {input} > {log} 2>&1 "
        "&& cp results/world_{wildcards.world}/tables/claims.csv {output}"


rule claims_worlds:
    """The claims of the default run and of every study world, one row block per world."""
    input:
        default=rules.claims_table.output.csv,
        worlds=expand(rules.world_claims.output[0], world=WORLDS),
    output:
        tex=f"{PAPER_TABLES}/claims_worlds.tex",
        csv=report(
            f"{RESULTS}/tables/claims_worlds.csv",
            caption="../../report/claims_worlds.rst",
            category="Claims (Sec. V)",
            subcategory="Study worlds",
            labels={"item": "table"},
        ),
    log:
        f"{LOGS}/claims_worlds.log",
    conda:
        "../envs/qcsa.yaml"
    params:
        dataset=DATASET,
        worlds=list(WORLDS),
        descriptions=WORLD_DESCRIPTIONS,
        families=lambda wildcards: {
            block: list(section) for block, section in world_settings("descriptors")(wildcards).items()
        },
        sweeps=world_settings("sweeps"),
        code=code("claims_worlds.py"),
    script:
        "../scripts/claims_worlds.py"


rule worlds:
    """The worlds study: paper_tables/claims_worlds.tex and its CSV."""
    input:
        rules.claims_worlds.output,


localrules:
    world_config,
    claims_worlds,
    worlds,
