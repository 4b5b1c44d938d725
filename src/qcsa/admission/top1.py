"""Top1+G-ICP, the paper's main baseline (Sec. IV-B, "Descriptors and baselines").

Per query the descriptor's rank-1 candidate is proposed (the score file's
top-M already excludes the previous ``exclusion`` keyframes); with the gate on
it becomes a loop factor when it passes the shared G-ICP gate, with the gate
off (Table II) it is inserted whatever the gate says. Either way the pair is
registered once, so one gate evaluation is counted per proposal, and the
G-ICP relative pose is the factor's measurement.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from qcsa.admission.factors import FactorSet, SequenceInputs, proposal_factors
from qcsa.admission.proposals import validate_proposals
from qcsa.config import GateConfig
from qcsa.scores.storage import ScoreFile

ROLE = "top1"


def top1_proposals(score_file: ScoreFile) -> pd.DataFrame:
    """The proposal table of one within-sequence score file: (q, topm_idx[q, 0]) for every query with a candidate."""
    if score_file.is_cross_sequence:
        raise ValueError(
            f"{score_file.descriptor}: Top1 needs a within-sequence score file, "
            f"got {score_file.query_seq} against {score_file.database_seq}"
        )
    best = score_file.topm_idx[:, 0]
    q = np.flatnonzero(best >= 0)
    t = best[q]
    if (t > q - score_file.exclusion).any():
        raise ValueError(
            f"{score_file.descriptor}/{score_file.query_seq}: a top-1 candidate lies within the "
            f"{score_file.exclusion}-frame exclusion"
        )
    table = pd.DataFrame(
        {
            "seq": score_file.query_seq,
            "q": q,
            "t": t,
            "rank": np.int64(1),
            "score": score_file.topm_score[q, 0].astype(np.float64),
            "yaw": score_file.topm_yaw[q, 0].astype(np.float64),
            "segment_id": np.int64(-1),
            "role": ROLE,
        }
    )
    return validate_proposals(table, f"top1 proposals of {score_file.descriptor}/{score_file.query_seq}")


def top1_selection(gated: pd.DataFrame, *, gate: bool) -> tuple[pd.DataFrame, int]:
    """The inserted rows of one sequence's gated Top1 proposals and its number of gate evaluations.

    ``gated`` comes from :func:`qcsa.admission.factors.join_gate_results`.
    With ``gate`` every passing proposal is inserted, without it every proposal.
    """
    if (gated["role"] != ROLE).any():
        raise ValueError(f"Top1 selects among its own proposals (role '{ROLE}') only")
    inserted = gated[gated["passed"]] if gate else gated
    return inserted.reset_index(drop=True), len(gated)


def top1_factors(
    proposals: pd.DataFrame, sequences: list[SequenceInputs], config: GateConfig, *, gate: bool
) -> FactorSet:
    """Top1+G-ICP factors over all sequences, with the gate's decision applied (``gate``) or ignored."""
    return proposal_factors(proposals, sequences, config, lambda gated, _: top1_selection(gated, gate=gate))
