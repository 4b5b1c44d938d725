"""Table V (``qcs_ablation``): the LLR stages and QCSA, pooled over descriptors.

Stages 1-3 admit retrieved pairs before any geometry (:mod:`qcsa.admission.llr_tests`);
Stage 4 is QCSA's gated factors. TP/FP count distinct motion-cluster pairs,
Acc. = TP + FP, Pair P = TP / Acc., Acc./q and FA/1k per query group; counts
are summed over descriptors.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from qcsa.report.tables import Column, write_table

#: Stage number and row label of each policy, in table order.
STAGES = {
    "llr_vanilla": (1, "Vanilla LLR Test"),
    "llr_hardneg": (2, "+ HN null"),
    "llr_pair_quantile": (3, "+ Pair quantile"),
    "qcsa": (4, "+ Query+segment"),
}
ABLATION_COLUMNS = [
    Column("stage", "Stage", "c", "{:d}"),
    Column("variant", "Variant", "l"),
    Column("tp_fp", "TP/FP", "r"),
    Column("acc", "Acc.", fmt="{:d}"),
    Column("pair_P", "Pair P", fmt="{:.3f}"),
    Column("acc_q", "Acc./q", fmt="{:.3f}"),
    Column("FA_1k", "FA/1k", fmt="{:.1f}"),
]


def ablation_rows(pooled: dict[str, list[dict]]) -> pd.DataFrame:
    """Rows from each stage policy's pooled counts (one dict per descriptor with tp, fp, n_query_groups)."""
    rows = []
    for policy, entries in pooled.items():
        stage, variant = STAGES[policy]
        tp = sum(int(e["tp"]) for e in entries)
        fp = sum(int(e["fp"]) for e in entries)
        groups = sum(int(e["n_query_groups"]) for e in entries)
        acc = tp + fp
        rows.append(
            {
                "stage": stage,
                "variant": variant,
                "policy": policy,
                "tp": tp,
                "fp": fp,
                "tp_fp": f"{tp}/{fp}",
                "acc": acc,
                "pair_P": tp / acc if acc else float("nan"),
                "acc_q": acc / groups if groups else float("nan"),
                "FA_1k": 1000.0 * fp / groups if groups else float("nan"),
                "query_groups": groups,
            }
        )
    return pd.DataFrame(rows)


def write_ablation(rows: pd.DataFrame, tex_path: str | Path, csv_path: str | Path, caption: str) -> None:
    """Write Table V as LaTeX and CSV."""
    write_table(rows, ABLATION_COLUMNS, tex_path, csv_path, caption, "tab:qcs_ablation")
