# LOSO calibration of QCSA (docs/architecture.md): per descriptor, one fold per evaluation sequence and segment
# horizon, fitted on all the others, and the calibration on every sequence at the main horizon (Table VI's). The
# folder name carries the horizon (h<n_min>-<n_max>) because the hard-negative query maxima depend on it; the LLR
# maps do not, so one job per descriptor fits them once per fold for every horizon. HORIZONS and MAIN_HORIZON are
# in common.smk.

CALIBRATION_KEYS = ("directions", "llr_clip", "kde_grid_points", "kde_min_samples", "kde_min_bandwidth_fraction")


wildcard_constraints:
    horizon="|".join(HORIZONS),


rule calibration:
    """LLR maps, hard-negative query maxima and pair statistics of every LOSO fold of one descriptor at every
    horizon, and the same fitted on all sequences at the main horizon."""
    input:
        # Sequence order is params.sequences for both lists.
        scores=expand(f"{RESULTS}/scores/{{descriptor}}/{{seq}}.npz", seq=SEQUENCES, allow_missing=True),
        labels=expand(f"{RESULTS}/labels/{{seq}}.npz", seq=SEQUENCES),
    output:
        # Horizon outermost (params.horizons), then sequence (params.sequences).
        folds=expand(
            f"{RESULTS}/calibration/{{descriptor}}/{{horizon}}/fold-{{seq}}.npz",
            horizon=HORIZONS,
            seq=SEQUENCES,
            allow_missing=True,
        ),
        library=f"{RESULTS}/calibration/{{descriptor}}/{MAIN_HORIZON}/all.npz",
    log:
        f"{LOGS}/calibration/{{descriptor}}.log",
    benchmark:
        f"{BENCHMARKS}/calibration/{{descriptor}}.tsv"
    conda:
        "../envs/qcsa.yaml"
    threads: 1
    resources:
        mem_mb=score_files_mem_mb,
        runtime=10,
    params:
        sequences=SEQUENCES,
        horizons=HORIZONS,
        main_horizon=MAIN_HORIZON,
        qcsa=qcsa_settings(*CALIBRATION_KEYS),
        llr_tests=config["llr_tests"],
        labels=config["labels"],
        code=code("calibration.py"),
    script:
        "../scripts/calibration.py"
