"""Table V (``qcs_ablation``): the LLR stages and QCSA, pooled over descriptors.

Stages 1-3 admit retrieved pairs before any geometry (:mod:`qcsa.admission.llr_tests`);
Stage 4 is QCSA's gated factors. TP/FP count distinct motion-cluster pairs,
Acc. = TP + FP, Pair P = TP / Acc., Acc./q and FA/1k per query group; counts
are summed over descriptors.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from qcsa.config import LlrTestConfig
from qcsa.metrics.record import MetricsRecord, aggregate
from qcsa.policies import label, table_policies
from qcsa.report.tables import Column, write_table

ABLATION_COLUMNS = [
    Column("stage", "Stage", "c", "{:d}"),
    Column("variant", "Variant", "l"),
    Column("tp_fp", "TP/FP", "r"),
    Column("acc", "Acc.", fmt="{:d}"),
    Column("pair_P", "Pair P", fmt="{:.3f}"),
    Column("acc_q", "Acc./q", fmt="{:.3f}"),
    Column("FA_1k", "FA/1k", fmt="{:.1f}"),
]


def ablation_rows(records: dict[str, list[MetricsRecord]]) -> pd.DataFrame:
    """Rows from each stage policy's metrics records (one per descriptor), counts summed over descriptors."""
    rows = []
    for policy, entries in records.items():
        stage, variant = table_policies("qcs_ablation").index(policy) + 1, label(policy, "qcs_ablation")
        counts = aggregate([record.pooled for record in entries]).counts
        rows.append(
            {
                "stage": stage,
                "variant": variant,
                "policy": policy,
                "tp": counts.tp,
                "fp": counts.fp,
                "tp_fp": f"{counts.tp}/{counts.fp}",
                "acc": counts.accepted,
                "pair_P": counts.precision,
                "acc_q": counts.accepted_per_query,
                "FA_1k": counts.fa_per_1k,
                "query_groups": counts.n_query_groups,
            }
        )
    return pd.DataFrame(rows)


def ablation_caption(n_descriptors: int, tests: LlrTestConfig, delta: float) -> str:
    """The LaTeX caption of Table V: the stages' tests and boundaries, and QCSA's delta."""
    return (
        f"Component ablation over {n_descriptors} descriptor families. Stages 1--3 admit retrieved pairs before "
        f"geometry: a truncated SPRT along each candidate's paths with fixed boundaries {tests.accept_llr:g}/"
        f"{tests.reject_llr:g} against the LOSO generic non-loop null (1) or the hard-negative null (2), "
        f"then a pair-level LOSO quantile ($\\gamma={tests.pair_quantile_gamma:g}$) of the best segment score (3); "
        f"Stage 4 is QCSA ($\\delta={delta:g}$) with the G-ICP gate. TP/FP over motion-cluster pairs; "
        "Acc./q and FA/1k per query group."
    )


def write_ablation(rows: pd.DataFrame, tex_path: str | Path, csv_path: str | Path, caption: str) -> None:
    """Write Table V as LaTeX and CSV."""
    write_table(rows, ABLATION_COLUMNS, tex_path, csv_path, caption, "tab:qcs_ablation")
