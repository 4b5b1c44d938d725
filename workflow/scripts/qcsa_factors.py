"""QCSA loop factors of one operating point for every descriptor over all evaluation sequences."""

import time
from types import SimpleNamespace

import numpy as np
import pandas as pd
from script_logging import log_to_rule_log

from qcsa.admission.factors import FactorSet, factor_rows, join_gate_results, query_groups
from qcsa.admission.proposals import PROPOSAL_COLUMNS, read_proposals
from qcsa.admission.qcsa import representative_table, suppressed_insertion
from qcsa.calibration import FoldCalibration
from qcsa.config import GateConfig, LabelsConfig
from qcsa.gate import read_gate_table
from qcsa.io import planar_poses, read_keyframes
from qcsa.labels import ReferenceLabels, motion_clusters
from qcsa.scores import ScoreFile

log = log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
qcsa = SimpleNamespace(**params.qcsa)  # the keys this rule reads, validated with the config
gate_config = GateConfig.model_validate(params.gate)
labels_config = LabelsConfig.model_validate(params.labels)
delta, gate_on = params.variant["delta"], params.variant["gate_on"]
keyframes = [read_keyframes(path) for path in inputs.keyframes]
labels = [ReferenceLabels.load(path) for path in inputs.labels]
# Suppression uses motion clusters of the odometry: what the robot has online.
odometry_clusters = [
    motion_clusters(k[["odo_x", "odo_y", "odo_z"]].to_numpy(dtype=np.float64), cluster_size_m=labels_config.cluster_size_m)
    for k in keyframes
]
n_seq = len(params.sequences)
for d, descriptor in enumerate(params.descriptors):
    proposals = read_proposals(inputs.proposals[d])
    factors, counters = [], []
    for i, seq in enumerate(params.sequences):
        j = d * n_seq + i
        fold, score_file = FoldCalibration.load(inputs.folds[j]), ScoreFile.load(inputs.scores[j])
        start = time.perf_counter()
        reps = representative_table(
            score_file,
            fold.hard_negative_llr,
            directions=qcsa.directions,
            horizon=tuple(params.horizon),
            roles=qcsa.representatives,
        )
        boundary = fold.query_boundary(delta)
        triggered = reps[reps["z"] >= boundary].reset_index(drop=True)
        admission_ms = 1000.0 * (time.perf_counter() - start)
        if not np.isfinite(boundary):
            log.warning("%s/%s: a_delta is +inf (delta %g, n_cal %d): no query triggers", descriptor, seq, delta, len(fold.query_maxima))
        proposed = proposals[proposals["seq"] == seq].set_index(["q", "t"]).index
        if not triggered.set_index(["q", "t"]).index.isin(proposed).all():
            raise ValueError(f"{inputs.proposals[d]}: misses representatives of {seq}; the proposals are stale")
        gated = join_gate_results(triggered[list(PROPOSAL_COLUMNS)], read_gate_table(inputs.gate[j]), gate_config)
        cluster_pairs = odometry_clusters[i][gated[["q", "t"]].to_numpy(dtype=np.int64)]
        accepts = gated["passed"].to_numpy() if gate_on else np.ones(len(gated), dtype=bool)
        evaluated, inserted = suppressed_insertion(
            gated["segment_id"].to_numpy(), cluster_pairs, accepts, qcsa.suppression_frames
        )
        reference = planar_poses(keyframes[i], "ref")
        factors.append(factor_rows(gated[inserted].reset_index(drop=True), reference, labels[i]))
        n_query_groups = query_groups(score_file)
        counters.append({"seq": seq, "n_query_groups": n_query_groups, "n_gate_evaluations": int(evaluated.sum())})
        log.info(
            "%s/%s: a_delta %.3f (delta %g, n_cal %d); %d of %d queries with a segment trigger; %d representatives, "
            "%d suppressed, %d gate evaluations, %d passed, %d factors (%d reference-positive); "
            "admission %.3f ms/query",
            descriptor, seq, boundary, delta, len(fold.query_maxima), triggered["segment_id"].nunique(),
            reps["segment_id"].nunique(), len(gated), int((~evaluated).sum()), int(evaluated.sum()),
            int((evaluated & gated["passed"]).sum()), int(inserted.sum()), int(factors[-1]["reference_positive"].sum()),
            admission_ms / max(n_query_groups, 1),
        )  # fmt: skip
    FactorSet(pd.concat(factors, ignore_index=True), pd.DataFrame(counters)).save(snakemake.output[d])
