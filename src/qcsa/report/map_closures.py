"""The MapClosures table (``map_closures``, beside Table I): QCSA and Top1+G-ICP against MapClosures (issue 34).

One row per policy of :data:`qcsa.policies.TABLE_POLICIES` ``["map_closures"]``. QCSA and Top1+G-ICP are Table I's
aggregate rows (:func:`qcsa.report.lib_sparse.policy_rows`: counts summed over the descriptor families, P, R,
FA/1k and G-ICP/q ratios of the sums, ATE mean the mean of the families' mean ATE, ATE max the worst sequence of
any family). MapClosures uses no descriptor: each of its policies has one metrics record
(``metrics/<policy>/map_closures.json``, :mod:`qcsa.admission.map_closures_factors`), its own aggregate. Summed
counts grow with the number of families, so ``families`` says how many records a row sums and the CSV carries
``edges_per_family`` and ``harmful_per_family`` (the sums over ``families``), the per-run scale of MapClosures'
rows. ``ate_max_harmless`` is the worst sequence's ATE once the harmful factors are removed from every graph (the
ATE attribution's ``ate_harmful_removed_m``, :mod:`qcsa.diagnostics.ate_attribution`, worst over the same
sequences and families as ``ate_max``): how much of a worst ATE the harmful factors explain. The CSV has Table I's
columns (:data:`qcsa.report.lib_sparse.LIB_SPARSE_CSV_COLUMNS`, ``descriptor`` "Aggregate") and those, ``label``
and the odometry-only row last. No timing: the tracked LaTeX table is the same bytes on every run
(docs/architecture.md); MapClosures' milliseconds per keyframe are in the runtime table.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from qcsa.config import DiagnosticsConfig, GateConfig
from qcsa.metrics.record import MetricsRecord
from qcsa.policies import label
from qcsa.report.lib_sparse import AGGREGATE, LIB_SPARSE_CSV_COLUMNS, ODOMETRY, harmful_note, policy_rows
from qcsa.report.tables import Column, escape_latex, write_table

MAP_CLOSURES_CSV_COLUMNS = ("label", "families", *LIB_SPARSE_CSV_COLUMNS, "edges_per_family", "harmful_per_family",
                            "ate_max_harmless")
COLUMNS = [
    Column("label", "Policy", "l"),
    Column("families", "Families", fmt="{:.0f}"),
    Column("edges", "Factors", fmt="{:.0f}"),
    Column("P", "P", fmt="{:.3f}"),
    Column("R", "R", fmt="{:.3f}"),
    Column("FA_1k", "FA/1k", fmt="{:.1f}"),
    Column("gicp_q", "G-ICP/q", fmt="{:.3f}"),
    Column("harmful", "Harm.", fmt="{:.0f}"),
    Column("ate_mean", "ATE mean", fmt="{:.3f}"),
    Column("ate_max", "ATE max", fmt="{:.3f}"),
    Column("ate_max_harmless", "ATE max w/o Harm.", fmt="{:.3f}"),
]


def map_closures_rows(
    records: dict[str, list[MetricsRecord]], attributions: dict[str, list[pd.DataFrame]], odometry: MetricsRecord
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The table's rows (one per policy of ``records``, in its order: the aggregate of its records; ``attributions``
    the policy's ATE-attribution tables, one per record) and the odometry-only footer row."""
    rows = []
    for policy, policy_records in records.items():
        if not policy_records:
            raise ValueError(f"no metrics records of {policy}")
        if any(record.policy != policy for record in policy_records):
            raise ValueError(f"{policy}: records of {sorted({r.policy for r in policy_records})}")
        row = policy_rows(policy, policy_records)[-1]
        families = len(policy_records)
        row |= {"label": label(policy, "map_closures"), "families": families}
        row |= {"edges_per_family": row["edges"] / families, "harmful_per_family": row["harmful"] / families}
        if len(attributions[policy]) != families:
            raise ValueError(f"{policy}: {len(attributions[policy])} ATE attributions for {families} metrics records")
        row["ate_max_harmless"] = float(max(table["ate_harmful_removed_m"].max() for table in attributions[policy]))
        rows.append(row)
    footer = dict.fromkeys(MAP_CLOSURES_CSV_COLUMNS, np.nan)
    footer |= {"label": "Odometry only", "descriptor": AGGREGATE, "policy": ODOMETRY, "edges": 0,
               "ate_mean": odometry.pooled.ate_mean_m, "ate_max": odometry.pooled.ate_max_m}  # fmt: skip
    columns = list(MAP_CLOSURES_CSV_COLUMNS)
    return pd.DataFrame(rows, columns=columns), pd.DataFrame([footer], columns=columns)


def map_closures_caption(
    dataset: str, n_descriptors: int, n_sequences: int, settings: dict, gate: GateConfig, diagnostics: DiagnosticsConfig
) -> str:
    """The LaTeX caption: what each row is, MapClosures' settings (the ``map_closures`` section), the gate and the
    harmful-factor thresholds."""
    return (
        f"MapClosures (Gupta et al., ICRA 2024; map-closures 2.2.0) beside QCSA and Top1+G-ICP on the {n_sequences} "
        f"evaluation sequences of {escape_latex(dataset)}. QCSA, Top1+G-ICP: Table I's aggregate "
        f"over {n_descriptors} descriptor families (Factors and Harm. summed over them, ATE mean the mean of the "
        "families' mean ATE, ATE max the worst sequence of any family; w/o Harm.: the same graphs without their "
        "harmful factors). MapClosures uses no descriptor (Families "
        f"1): local maps every {settings['local_map_length_m']:g}\\,m of odometry, density maps of "
        f"{settings['density_map_resolution_m']:g}\\,m cells, a closure when it has more than "
        f"{settings['inlier_threshold']} RANSAC inliers (values chosen on the training routes), each closure a "
        "factor between the two local maps' middle keyframes with MapClosures' measurement; +G-ICP: each closure's "
        f"keyframe pair registered by the shared gate (fitness $\\geq$ {gate.fitness_min:g}, inlier RMSE $\\leq$ "
        f"{gate.rmse_max_m:g}\\,m) and inserted with its measurement when it passes. P, R, FA/1k over 0.25\\,m "
        "motion-cluster pairs; FA/1k and G-ICP/q per 1000 and per query keyframe (those at least the exclusion "
        "after the start, as every family queries). ATE: XY RMSE, metres. "
        + harmful_note(diagnostics).replace("G-ICP measurement", "measurement")
    )


def write_map_closures_table(
    rows: pd.DataFrame, footer: pd.DataFrame, tex_path: str | Path, csv_path: str | Path, caption: str
) -> None:
    """Write the LaTeX table (the odometry row below a rule) and the CSV (every row, unrounded)."""
    write_table(rows, COLUMNS, tex_path, csv_path, caption, "tab:map_closures", footer_rows=footer)
