"""Table I (``lib_sparse``): loop-factor admission and PGO outcome per descriptor and policy.

The tidy rows (one per (descriptor, policy), plus ``descriptor="Aggregate"``
per policy and the ``policy="odometry"`` reference) carry the counts behind
every rate, so the aggregate is exact: counts are summed over descriptors
(P, R, FA/1k and G-ICP/q are ratios of those sums), ATE mean is the mean of
the descriptors' mean ATE and ATE max the worst sequence of any descriptor,
as in the paper's aggregate row. The LaTeX table has one column block per
policy (:class:`PolicyBlock`), side by side in the order given, like the
paper's QCSA | Top1+G-ICP layout; a policy added later brings its own block.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from qcsa.config import DiagnosticsConfig, GateConfig, LabelsConfig
from qcsa.descriptors.registry import descriptor_label
from qcsa.metrics.record import MetricsRecord, Summary, aggregate
from qcsa.policies import label
from qcsa.report.tables import escape_latex, format_cell, latex_opening

AGGREGATE = "Aggregate"
ODOMETRY = "odometry"
LIB_SPARSE_CSV_COLUMNS = (
    "descriptor", "policy", "edges", "P", "R", "FA_1k", "gicp_q", "ate_mean", "ate_max",
    "wrong_meas_share", "tp", "fp", "n_positive", "query_groups", "gate_evaluations",
    "true_factors", "wrong_meas", "harmful", "correct_meas", "meas_precision",
)  # fmt: skip


@dataclass(frozen=True)
class Cell:
    """One LaTeX column of a policy block: header and a format over one or more CSV columns."""

    header: str
    keys: tuple[str, ...]
    fmt: str


EDGES = Cell("Edges", ("edges",), "{:d}")
PRECISION = Cell("P", ("P",), "{:.3f}")
RECALL = Cell("R", ("R",), "{:.3f}")
FA_1K = Cell("FA/1k", ("FA_1k",), "{:.1f}")
GICP_Q = Cell("G-ICP/q", ("gicp_q",), "{:.3f}")
ATE = Cell(r"ATE$_{\mu/\max}$", ("ate_mean", "ate_max"), "{:.3f}/{:.3f}")
WRONG_MEAS = Cell("W.meas.", ("wrong_meas_share",), "{:.3f}")
HARMFUL = Cell("Harm.", ("harmful",), "{:.0f}")


@dataclass(frozen=True)
class PolicyBlock:
    """The columns of one policy in Table I, under a group header."""

    policy: str
    title: str
    cells: tuple[Cell, ...]


#: The columns of each policy block; the paper shows G-ICP/q only for QCSA (Top1 is 1 per query).
BLOCK_CELLS = {
    "qcsa": (EDGES, PRECISION, RECALL, FA_1K, GICP_Q, ATE, WRONG_MEAS, HARMFUL),
    "top1": (EDGES, PRECISION, RECALL, FA_1K, ATE, WRONG_MEAS, HARMFUL),
}


def policy_block(policy: str) -> PolicyBlock:
    """Table I's block of ``policy``: its catalogue label (qcsa.policies) over its columns (:data:`BLOCK_CELLS`)."""
    return PolicyBlock(policy, label(policy, "lib_sparse"), BLOCK_CELLS[policy])


def _row(descriptor: str, policy: str, summary: Summary) -> dict:
    counts, check = summary.counts, summary.check
    return {
        "descriptor": descriptor,
        "policy": policy,
        "edges": counts.n_factors,
        "P": counts.precision,
        "R": counts.recall,
        "FA_1k": counts.fa_per_1k,
        "gicp_q": counts.gicp_per_query,
        "ate_mean": summary.ate_mean_m,
        "ate_max": summary.ate_max_m,
        "wrong_meas_share": check.wrong_share,
        "tp": counts.tp,
        "fp": counts.fp,
        "n_positive": counts.n_positive,
        "query_groups": counts.n_query_groups,
        "gate_evaluations": counts.n_gate_evaluations,
        "true_factors": check.true_factors,
        "wrong_meas": check.wrong_measurements,
        **harm_columns(summary),
    }


def harm_columns(summary: Summary) -> dict:
    """The harmful-factor columns of a table row: counts and measurement precision (NaN without them)."""
    harm = summary.harm
    if harm is None:
        return {"harmful": np.nan, "correct_meas": np.nan, "meas_precision": np.nan}
    return {
        "harmful": harm.n_harmful,
        "correct_meas": harm.n_correct_measurement,
        "meas_precision": harm.measurement_precision,
    }


def policy_rows(policy: str, records: list[MetricsRecord]) -> list[dict]:
    """One row per descriptor's metrics record of a policy, then its aggregate row (last)."""
    summaries = [record.pooled for record in records]
    rows = [_row(record.descriptor, policy, summary) for record, summary in zip(records, summaries)]
    return [*rows, _row(AGGREGATE, policy, aggregate(summaries))]


def lib_sparse_rows(records: list[MetricsRecord], odometry: MetricsRecord) -> pd.DataFrame:
    """Tidy rows from the metrics records of every (policy, descriptor) and the odometry record.

    Rows come per policy (in order of first appearance): its descriptors, then
    its aggregate; the odometry row is last (descriptor ``Aggregate``, counts NaN).
    """
    rows = []
    for policy in dict.fromkeys(record.policy for record in records):
        rows += policy_rows(policy, [record for record in records if record.policy == policy])
    odometry_row = dict.fromkeys(LIB_SPARSE_CSV_COLUMNS, np.nan)
    odometry_row |= {
        "descriptor": AGGREGATE,
        "policy": ODOMETRY,
        "edges": 0,
        "ate_mean": odometry.pooled.ate_mean_m,
        "ate_max": odometry.pooled.ate_max_m,
    }
    rows.append(odometry_row)
    return pd.DataFrame(rows, columns=list(LIB_SPARSE_CSV_COLUMNS))


def loop_tolerance(labels: LabelsConfig) -> str:
    """The reference-loop tolerance in LaTeX: "0.5\\,m or 10$^\\circ$"."""
    return f"{labels.loop_max_distance_m:g}\\,m or {labels.loop_max_rotation_deg:g}$^\\circ$"


def harmful_note(diagnostics: DiagnosticsConfig) -> str:
    """The caption sentence that defines the Harm. column (thresholds of the ``diagnostics`` section)."""
    return (
        "Harm.: loop factors, true or false, whose G-ICP measurement is off the reference relative pose by at "
        f"least {diagnostics.harmful_error_m:g}\\,m or {diagnostics.harmful_error_deg:g}$^\\circ$ "
        "(not a paper metric: P counts harmless and harmful false factors alike)."
    )


def lib_sparse_caption(gate: GateConfig, labels: LabelsConfig, diagnostics: DiagnosticsConfig) -> str:
    """The LaTeX caption of Table I: units, what is counted, the reference-loop tolerance, the gate and
    the harmful-factor thresholds."""
    return (
        "Loop-factor admission and downstream SE(2) PGO outcome on the evaluation sequences. "
        "Edges: inserted loop factors; P, R, FA/1k over 0.25\\,m motion-cluster pairs (repeated factors on one "
        "cluster pair count once); ATE: XY RMSE, mean/worst over sequences, metres. "
        "W.meas.: share of the reference-positive factors whose G-ICP measurement is off the reference "
        f"relative pose by the reference-loop tolerance ({loop_tolerance(labels)}) or more. "
        f"Gate: fitness $\\geq$ {gate.fitness_min:g}, inlier RMSE $\\leq$ {gate.rmse_max_m:g}\\,m "
        f"(voxel {gate.voxel_m:g}\\,m, correspondences within {gate.max_correspondence_m:g}\\,m). "
        + harmful_note(diagnostics)
    )


def _format(row: dict, cell: Cell) -> str:
    values = [row[key] for key in cell.keys]
    if len(values) == 1:
        return format_cell(values[0], cell.fmt)
    return "--" if any(pd.isna(v) for v in values) else cell.fmt.format(*values)


def lib_sparse_latex(
    rows: pd.DataFrame, blocks: list[PolicyBlock], descriptors: list[str], caption: str, label: str
) -> str:
    """Table I as a booktabs ``table*``: a descriptor column, then one column block per policy."""
    n_columns = 1 + sum(len(b.cells) for b in blocks)
    spec = "l" + "".join("|" + "r" * len(b.cells) for b in blocks)
    groups = [
        rf"\multicolumn{{{len(b.cells)}}}{{c{'|' if i < len(blocks) - 1 else ''}}}{{{b.title}}}"
        for i, b in enumerate(blocks)
    ]
    headers = ["Descriptor", *(c.header for b in blocks for c in b.cells)]
    lines = [
        *latex_opening(caption, label, spec, wide=True, tabcolsep_pt=3),
        " & " + " & ".join(groups) + r" \\",
        " & ".join(headers) + r" \\",
        r"\midrule",
    ]
    indexed = {(r["descriptor"], r["policy"]): r for r in rows.to_dict(orient="records")}

    def line(descriptor: str, name: str, bold: bool) -> str:
        cells = [name]
        for block in blocks:
            row = indexed[(descriptor, block.policy)]
            cells += [_format(row, cell) for cell in block.cells]
        if bold:
            cells = [rf"\textbf{{{c}}}" for c in cells]
        return " & ".join(cells) + r" \\"

    lines += [line(d, escape_latex(descriptor_label(d)), False) for d in descriptors]
    lines += [r"\midrule", line(AGGREGATE, AGGREGATE, True), r"\midrule"]
    odometry = indexed[(AGGREGATE, ODOMETRY)]
    lines += [
        rf"\multicolumn{{{n_columns}}}{{l}}{{Reference: Odometry only (no loop closure) "
        rf"ATE$_{{\mu/\max}}$ = {odometry['ate_mean']:.3f} / {odometry['ate_max']:.3f} m.}} \\",
        r"\bottomrule",
        r"\end{tabular}",
        r"\end{table*}",
        "",
    ]
    return "\n".join(lines)


def write_lib_sparse(
    rows: pd.DataFrame,
    blocks: list[PolicyBlock],
    descriptors: list[str],
    tex_path: str | Path,
    csv_path: str | Path,
    caption: str,
    label: str = "tab:lib_sparse",
) -> None:
    """Write Table I as LaTeX and the tidy rows as CSV (numbers unrounded)."""
    tex_path, csv_path = Path(tex_path), Path(csv_path)
    tex_path.parent.mkdir(parents=True, exist_ok=True)
    csv_path.parent.mkdir(parents=True, exist_ok=True)
    tex_path.write_text(lib_sparse_latex(rows, blocks, descriptors, caption, label))
    rows.to_csv(csv_path, index=False)
