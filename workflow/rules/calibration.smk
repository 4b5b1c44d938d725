# LOSO calibration of QCSA (DESIGN.md §4): per descriptor and segment horizon, one fold per evaluation
# sequence, fitted on all the others. The folder name carries the horizon (h<n_min>-<n_max>) because the
# hard-negative query maxima depend on it; the LLR maps do not (they are refitted per horizon: cheap).
# Needs descriptors.smk (the descriptor wildcard).


def horizon_name(horizon):
    """Folder and policy suffix of a horizon [n_min, n_max]: "h5-11"."""
    return f"h{horizon[0]}-{horizon[1]}"


def qcsa_settings(*keys):
    """The named keys of the qcsa config section: a rule's params carry only what it reads, so that a
    delta override reruns admission but not calibration, proposals or the gate."""
    return {key: config["qcsa"][key] for key in keys}


CALIBRATION_KEYS = ("directions", "llr_clip", "kde_grid_points", "kde_min_samples", "kde_min_bandwidth_fraction")
MAIN_HORIZON = horizon_name(config["qcsa"]["horizon"])
# Every horizon the configured policies use: the main one and the sweep's.
HORIZONS = {horizon_name(h): h for h in [config["qcsa"]["horizon"], *config["sweeps"]["horizon"]]}


wildcard_constraints:
    horizon="|".join(HORIZONS),


rule calibration:
    """LLR maps, hard-negative query maxima and pair statistics of every LOSO fold of one descriptor."""
    input:
        # Sequence order is params.sequences for both lists.
        scores=expand(f"{RESULTS}/scores/{{descriptor}}/{{seq}}.npz", seq=SEQUENCES, allow_missing=True),
        labels=expand(f"{RESULTS}/labels/{{seq}}.npz", seq=SEQUENCES),
    output:
        expand(
            f"{RESULTS}/calibration/{{descriptor}}/{{horizon}}/fold-{{seq}}.npz", seq=SEQUENCES, allow_missing=True
        ),
    params:
        sequences=SEQUENCES,
        horizon=lambda wc: HORIZONS[wc.horizon],
        qcsa=qcsa_settings(*CALIBRATION_KEYS),
        llr_tests=config["llr_tests"],
        labels=config["labels"],
        code=code("calibration.py"),
    log:
        f"{LOGS}/calibration/{{descriptor}}/{{horizon}}.log",
    benchmark:
        f"{BENCHMARKS}/calibration/{{descriptor}}/{{horizon}}.tsv"
    message:
        "--- Calibrating {wildcards.descriptor} ({wildcards.horizon}) leave-one-sequence-out."
    script:
        "../scripts/calibration.py"


rule llr_figure:
    """Per descriptor: f+, f_HN and the clipped LLR map of every fold at the main horizon."""
    input:
        expand(
            f"{RESULTS}/calibration/{{descriptor}}/{MAIN_HORIZON}/fold-{{seq}}.npz", seq=SEQUENCES, allow_missing=True
        ),
    output:
        f"{RESULTS}/figures/llr/{{descriptor}}.png",
    params:
        sequences=SEQUENCES,
        code=code("llr_figure.py"),
    log:
        f"{LOGS}/llr_figure/{{descriptor}}.log",
    message:
        "--- Drawing the LLR maps of {wildcards.descriptor}."
    script:
        "../scripts/llr_figure.py"


localrules:
    llr_figure,
