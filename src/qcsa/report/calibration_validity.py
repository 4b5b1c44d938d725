"""The ``calibration_validity`` table (LaTeX + CSV) and figure from :mod:`qcsa.diagnostics.calibration_validity`.

The LaTeX keeps the pooled-over-folds row of every family and the overall pooled row: per delta the
empirical trigger share of clear hard-negative queries with its band, and the trigger rate of queries with a
reference-positive candidate path at the main delta. The CSV keeps every row, folds included.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from qcsa.descriptors.registry import descriptor_label  # noqa: E402
from qcsa.diagnostics.calibration_validity import POOLED  # noqa: E402
from qcsa.report.tables import escape_latex, latex_opening  # noqa: E402


def _label(descriptor: str) -> str:
    return "Pooled" if descriptor == POOLED else descriptor_label(descriptor)


def _pooled_rows(table: pd.DataFrame) -> pd.DataFrame:
    """The rows pooled over folds (one per family and delta, and the overall ones)."""
    return table[table["fold"] == POOLED]


def _share_cell(empirical: float, low: float, high: float) -> str:
    if pd.isna(empirical):
        return "--"
    return f"{empirical:.2f} [{low:.2f}, {high:.2f}]"


def calibration_validity_latex(table: pd.DataFrame, main_delta: float, caption: str) -> str:
    """booktabs ``table*``: per family and pooled, the empirical share [band] at every delta."""
    pooled = _pooled_rows(table)
    deltas = sorted(pooled["delta"].unique())
    spec = "lr" + "c" * len(deltas) + "r"
    header = ["Descriptor", "$n_{\\mathrm{HN}}$"] + [f"$\\delta={d:.2f}$" for d in deltas]
    header.append(f"Pos. trig. ($\\delta={main_delta:.2f}$)")
    lines = [
        *latex_opening(caption, "tab:calibration_validity", spec, wide=True),
        " & ".join(header) + r" \\",
        r"\midrule",
    ]
    descriptors = list(dict.fromkeys(d for d in pooled["descriptor"] if d != POOLED)) + [POOLED]
    for descriptor in descriptors:
        rows = pooled[pooled["descriptor"] == descriptor].set_index("delta")
        if descriptor == POOLED:
            lines.append(r"\midrule")
        cells = [escape_latex(_label(descriptor)), f"{int(rows['n_hn_queries'].iloc[0]):d}"]
        cells += [_share_cell(rows.at[d, "empirical"], rows.at[d, "band_low"], rows.at[d, "band_high"]) for d in deltas]
        positive = rows.at[main_delta, "positive_trigger_rate"] if main_delta in rows.index else float("nan")
        cells.append("--" if pd.isna(positive) else f"{positive:.3f}")
        lines.append(" & ".join(cells) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}", r"\end{table*}", ""]
    return "\n".join(lines)


def write_calibration_validity(
    table: pd.DataFrame, main_delta: float, tex_path: str | Path, csv_path: str | Path, caption: str
) -> None:
    """Write the LaTeX table (pooled rows) and the CSV (every row, numbers unrounded)."""
    for path in (Path(tex_path), Path(csv_path)):
        path.parent.mkdir(parents=True, exist_ok=True)
    Path(tex_path).write_text(calibration_validity_latex(table, main_delta, caption))
    table.to_csv(csv_path, index=False)


def plot_calibration_validity(table: pd.DataFrame, path: str | Path) -> None:
    """Nominal delta vs the empirical hard-negative trigger share (one line per family, pooled over folds, band
    shaded; the overall pooled line in black; the diagonal), and the positive-query trigger rate."""
    pooled = _pooled_rows(table)
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    for descriptor, rows in pooled.groupby("descriptor", sort=False):
        rows = rows.sort_values("delta")
        overall = descriptor == POOLED
        style = dict(color="black", linewidth=2.2, zorder=3) if overall else dict(linewidth=1.2)
        (line,) = left.plot(rows["delta"], rows["empirical"], marker="o", label=_label(descriptor), **style)
        left.fill_between(rows["delta"], rows["band_low"], rows["band_high"], color=line.get_color(), alpha=0.12)
        right.plot(rows["delta"], rows["positive_trigger_rate"], marker="o", label=_label(descriptor), **style)
    limits = [0.0, max(float(pooled["delta"].max()), float(pooled["band_high"].max(skipna=True))) * 1.1]
    left.plot(limits, limits, color="grey", linestyle="--", linewidth=1, label="nominal")
    left.set(xlim=limits, ylim=limits, xlabel=r"nominal $\delta$")
    left.set_ylabel("triggered share of clear hard-negative queries")
    left.set_title("held-out hard-negative trigger rate (95 % band)")
    right.set(xlabel=r"nominal $\delta$", ylabel="triggered share of reference-positive queries", ylim=(0, 1))
    right.set_title("positive-query trigger rate")
    left.legend(fontsize=7)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
