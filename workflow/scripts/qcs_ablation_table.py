"""Table V (LaTeX + CSV): the LLR ablation stages and QCSA, pooled over descriptors."""

import pandas as pd
from script_logging import log_to_rule_log

from qcsa.admission.evaluation import read_metrics
from qcsa.report.ablation import ablation_rows, write_ablation

log = log_to_rule_log(snakemake)
params = snakemake.params
n = len(params.descriptors)
stage_paths = list(snakemake.input.stages)
pooled = {stage: [read_metrics(p)["pooled"] for p in stage_paths[i * n : (i + 1) * n]] for i, stage in enumerate(params.stages)}
pooled["qcsa"] = [read_metrics(p)["pooled"] for p in snakemake.input.qcsa]
rows = ablation_rows(pooled)
with pd.option_context("display.width", 200, "display.max_columns", None):
    log.info("\n%s", rows.to_string(index=False))
tests, qcsa = params.llr_tests, params.qcsa
write_ablation(
    rows,
    snakemake.output.tex,
    snakemake.output.csv,
    caption=(
        f"Component ablation over {n} descriptor families. Stages 1--3 admit retrieved pairs before geometry: "
        f"a truncated SPRT along each candidate's paths with fixed boundaries {tests['accept_llr']:g}/"
        f"{tests['reject_llr']:g} against the LOSO generic non-loop null (1) or the hard-negative null (2), "
        f"then a pair-level LOSO quantile ($\\gamma={tests['pair_quantile_gamma']:g}$) of the best segment score (3); "
        f"Stage 4 is QCSA ($\\delta={qcsa['delta']:g}$) with the G-ICP gate. TP/FP over motion-cluster pairs; "
        "Acc./q and FA/1k per query group."
    ),
)
