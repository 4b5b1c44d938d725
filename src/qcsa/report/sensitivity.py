"""Table III (``qcs_sensitivity``): QCSA around its operating point, one parameter at a time, and the delta plot.

Every row is the aggregate over descriptors of one QCSA policy, computed as
Table I's aggregate row (:func:`qcsa.report.lib_sparse.policy_rows`): counts
summed over descriptors, ATE mean the mean of the descriptors' mean ATE and
ATE max the worst sequence of any descriptor.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from qcsa.metrics.record import MetricsRecord  # noqa: E402
from qcsa.report.lib_sparse import policy_rows  # noqa: E402
from qcsa.report.tables import Column, latex_table  # noqa: E402

SENSITIVITY_CSV_COLUMNS = (
    "param", "value", "policy", "edges", "P", "R", "FA_1k", "gicp_q", "ate_mean", "ate_max", "tp", "fp"
)
SENSITIVITY_COLUMNS = [
    Column("param_label", "Param.", "l", latex=True),
    Column("value", "Value", "l"),
    Column("edges", "Edges", fmt="{:d}"),
    Column("P", "P", fmt="{:.3f}"),
    Column("R", "R", fmt="{:.3f}"),
    Column("FA_1k", "FA/1k", fmt="{:.1f}"),
    Column("gicp_q", "G-ICP/q", fmt="{:.3f}"),
    Column("ate", r"ATE$_{\mu/\max}$", "r"),
]
PARAM_LABELS = {"delta": r"$\delta$", "horizon": "$h$"}


def sensitivity_rows(variants: list[tuple[str, str, str, list[MetricsRecord]]]) -> pd.DataFrame:
    """Rows from (param, value label, policy, the policy's metrics record per descriptor) in table order."""
    rows = []
    for param, value, policy, records in variants:
        aggregate = policy_rows(policy, records)[-1]
        rows.append({"param": param, "value": value, **{k: aggregate[k] for k in SENSITIVITY_CSV_COLUMNS[2:]}})
    return pd.DataFrame(rows, columns=list(SENSITIVITY_CSV_COLUMNS))


def sensitivity_caption(n_descriptors: int) -> str:
    """The LaTeX caption of Table III."""
    return (
        "Operating-point sensitivity of QCSA: rows vary one parameter at a time around the main setting "
        f"and aggregate the {n_descriptors} descriptor families as Table~\\ref{{tab:lib_sparse}}'s aggregate row; "
        "ATE is mean/worst-sequence XY RMSE, metres."
    )


def sensitivity_latex(rows: pd.DataFrame, caption: str, label: str = "tab:qcs_sensitivity") -> str:
    """Table III as booktabs LaTeX: the parameter named on the first row of its block."""
    shown = rows.copy()
    shown["param_label"] = [
        PARAM_LABELS.get(p, p) if i == 0 or p != rows["param"].iloc[i - 1] else "" for i, p in enumerate(rows["param"])
    ]
    shown["ate"] = [f"{m:.3f}/{x:.3f}" for m, x in zip(rows["ate_mean"], rows["ate_max"])]
    first_param = rows["param"].iloc[0]
    head = shown[shown["param"] == first_param]
    tail = shown[shown["param"] != first_param]
    return latex_table(head, SENSITIVITY_COLUMNS, caption, label, tail if len(tail) else None)


def write_sensitivity(rows: pd.DataFrame, tex_path: str | Path, csv_path: str | Path, caption: str) -> None:
    """Write Table III as LaTeX and the tidy rows as CSV (numbers unrounded)."""
    for path in (Path(tex_path), Path(csv_path)):
        path.parent.mkdir(parents=True, exist_ok=True)
    Path(tex_path).write_text(sensitivity_latex(rows, caption))
    rows.to_csv(csv_path, index=False)


def plot_delta_sweep(rows: pd.DataFrame, odometry_ate_max: float, path: str | Path) -> None:
    """Factors, P, FA/1k and worst-sequence ATE (m) against delta, odometry-only ATE as a reference line."""
    sweep = rows[rows["param"] == "delta"].assign(delta=lambda r: r["value"].astype(float)).sort_values("delta")
    fig, axes = plt.subplots(1, 4, figsize=(13, 3), constrained_layout=True)
    panels = [("edges", "factors"), ("P", "P"), ("FA_1k", "FA/1k"), ("ate_max", "ATE max (m)")]
    for ax, (key, title) in zip(axes, panels):
        ax.plot(sweep["delta"], sweep[key], marker="o")
        ax.set_xlabel(r"$\delta$")
        ax.set_title(title)
    axes[3].axhline(odometry_ate_max, color="grey", linestyle="--", label="odometry only")
    axes[3].legend()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
