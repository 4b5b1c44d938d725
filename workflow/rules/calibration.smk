# LOSO calibration of QCSA (docs/architecture.md): per descriptor and segment horizon, one fold per
# evaluation sequence, fitted on all the others. The folder name carries the horizon (h<n_min>-<n_max>)
# because the hard-negative query maxima depend on it; the LLR maps do not (they are refitted per horizon:
# cheap). HORIZONS and MAIN_HORIZON are in common.smk.

CALIBRATION_KEYS = ("directions", "llr_clip", "kde_grid_points", "kde_min_samples", "kde_min_bandwidth_fraction")


wildcard_constraints:
    horizon="|".join(HORIZONS),


rule calibration:
    """LLR maps, hard-negative query maxima and pair statistics of every LOSO fold of one descriptor."""
    input:
        # Sequence order is params.sequences for both lists.
        scores=expand(f"{RESULTS}/scores/{{descriptor}}/{{seq}}.npz", seq=SEQUENCES, allow_missing=True),
        labels=expand(f"{RESULTS}/labels/{{seq}}.npz", seq=SEQUENCES),
    output:
        expand(f"{RESULTS}/calibration/{{descriptor}}/{{horizon}}/fold-{{seq}}.npz", seq=SEQUENCES, allow_missing=True),
    log:
        f"{LOGS}/calibration/{{descriptor}}/{{horizon}}.log",
    benchmark:
        f"{BENCHMARKS}/calibration/{{descriptor}}/{{horizon}}.tsv"
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=score_files_mem_mb,
        runtime=10,
    params:
        sequences=SEQUENCES,
        qcsa=lambda wc: qcsa_settings(*CALIBRATION_KEYS, horizon=HORIZONS[wc.horizon]),
        llr_tests=config["llr_tests"],
        labels=config["labels"],
        code=code("calibration.py"),
    script:
        "../scripts/calibration.py"
