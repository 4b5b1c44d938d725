"""One LLR ablation stage (Table V) for every descriptor: pair-level admissions and counts per sequence."""

from dataclasses import asdict
from types import SimpleNamespace

import numpy as np
from script_logging import log_to_rule_log

from qcsa.admission.evaluation import write_metrics
from qcsa.admission.llr_tests import quantile_admissions, sprt_admissions
from qcsa.calibration import FoldCalibration
from qcsa.config import LlrTestConfig
from qcsa.labels import ReferenceLabels
from qcsa.metrics import factor_counts
from qcsa.scores import ScoreFile
from qcsa.segments import pair_values, path_scores, segment_paths

log = log_to_rule_log(snakemake)
params, stage = snakemake.params, snakemake.wildcards.stage
qcsa = SimpleNamespace(**params.qcsa)  # the keys this rule reads, validated with the config
tests = LlrTestConfig.model_validate(params.llr_tests)
labels = [ReferenceLabels.load(path) for path in snakemake.input.labels]
n_seq = len(params.sequences)
for d, descriptor in enumerate(params.descriptors):
    entries, total = {}, None
    for i, seq in enumerate(params.sequences):
        j = d * n_seq + i
        score_file, fold = ScoreFile.load(snakemake.input.scores[j]), FoldCalibration.load(snakemake.input.folds[j])
        paths = segment_paths(score_file.topm_idx, qcsa.directions, tuple(params.horizon), score_file.exclusion)
        llr_map = fold.generic_llr if stage == "llr_vanilla" else fold.hard_negative_llr
        pair_llr = llr_map(pair_values(paths, score_file.scores))
        if stage == "llr_pair_quantile":
            statistic = path_scores(paths, pair_llr).reshape(*paths.exists.shape[:2], -1).max(axis=2)
            boundary = fold.pair_boundary(tests.pair_quantile_gamma)
            admitted = quantile_admissions(statistic, boundary)
        else:
            boundary = tests.accept_llr
            admitted = sprt_admissions(paths, pair_llr, accept_llr=tests.accept_llr, reject_llr=tests.reject_llr)
            admitted &= llr_map.valid  # an invalid map gives no evidence
        q, m = np.nonzero(admitted)
        pairs = np.column_stack([q, score_file.topm_idx[q, m]])
        n_query_groups = int((score_file.topm_idx[:, 0] >= 0).sum())
        counts = factor_counts(labels[i], pairs, n_query_groups=n_query_groups, n_gate_evaluations=0)
        total = counts if total is None else total + counts
        entries[seq] = {**asdict(counts), "boundary": boundary if np.isfinite(boundary) else None}
        log.info("%s/%s: boundary %.3f, %d admitted pairs, TP %d, FP %d", descriptor, seq, boundary, len(pairs), counts.tp, counts.fp)
    pooled = {
        **asdict(total),
        "accepted": total.accepted,
        "precision": total.precision,
        "accepted_per_query": total.accepted_per_query,
        "fa_per_1k": total.fa_per_1k,
    }
    log.info("%s pooled: %s", descriptor, pooled)
    result = {"stage": stage, "descriptor": descriptor, "sequences": entries, "pooled": pooled}
    write_metrics(result, snakemake.output[d])
