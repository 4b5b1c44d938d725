"""The ``robust_backends`` table and figure: each studied policy's factors under each back end.

One row per (policy, back end) (:mod:`qcsa.pgo.robust_backends`), pooled over descriptor families and evaluation
sequences from the run files (one row per (descriptor, sequence)). Counts are summed; the shares are ratios of
the sums and defined only for back ends that decide (GNC, PCM): ``false_rejected_share`` of the false factors
(reference-negative, the paper's label) rejected, ``true_kept_share`` of the true factors kept,
``harmful_rejected_share`` of the harmful factors (diagnostics thresholds) rejected. ATE as Table I's
aggregate: ``ate_mean`` the mean of the families' mean ATE, ``ate_max`` the worst sequence of any family
(metres). Effort per graph: ``iterations`` (LM iterations, GNC summed over its inner solves), ``solves`` (LM
solves), ``evaluations`` (error evaluations; NaN for GNC), ``cap_hits`` the graphs stopped by the evaluation
cap, ``seconds`` wall time. A footer row gives the odometry-only ATE (``policy = backend = "odometry"``).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from qcsa.metrics.record import Summary  # noqa: E402
from qcsa.pgo.robust_backends import DECIDING_BACKENDS  # noqa: E402
from qcsa.policies import label  # noqa: E402
from qcsa.report.tables import Column, escape_latex  # noqa: E402

ODOMETRY = "odometry"
BACKEND_LABELS = {
    "gaussian": "Gaussian (paper)",
    "huber": "Huber",
    "cauchy": "Cauchy",
    "dcs": "DCS",
    "gnc_tls": "GNC-TLS",
    "gnc_gm": "GNC-GM",
    "pcm": "PCM + Gaussian",
    ODOMETRY: "odometry only",
}
COLUMNS = [
    Column("policy_label", "Policy", "l"),
    Column("backend_label", "Back end", "l"),
    Column("factors", "Factors", fmt="{:.0f}"),
    Column("kept", "Kept", fmt="{:.0f}"),
    Column("false_rejected_share", "False rej.", fmt="{:.3f}"),
    Column("true_kept_share", "True kept", fmt="{:.3f}"),
    Column("harmful_rejected_share", "Harm. rej.", fmt="{:.3f}"),
    Column("ate_mean", "ATE mean", fmt="{:.3f}"),
    Column("ate_max", "ATE max", fmt="{:.3f}"),
    Column("iterations", "Iter./graph", fmt="{:.1f}"),
    Column("solves", "Solves/graph", fmt="{:.1f}"),
]
_SUMMED = ("factors", "kept", "true_factors", "true_kept", "false_factors", "false_rejected", "harmful_factors",
           "harmful_rejected")  # fmt: skip


def _ratio(numerator: float, denominator: float) -> float:
    return numerator / denominator if denominator else float("nan")


def _pooled(policy: str, backend: str, run: pd.DataFrame) -> dict:
    row = {"policy": policy, "backend": backend, "policy_label": label(policy),
           "backend_label": BACKEND_LABELS.get(backend, backend), "graphs": len(run)}  # fmt: skip
    row |= {column: int(run[column].sum()) for column in _SUMMED}
    decides = backend in DECIDING_BACKENDS
    shares = (
        ("false_rejected", "false_factors"),
        ("true_kept", "true_factors"),
        ("harmful_rejected", "harmful_factors"),
    )
    for part, whole in shares:
        row[f"{part}_share"] = _ratio(row[part], row[whole]) if decides else float("nan")
    row["ate_mean"] = float(run.groupby("descriptor", sort=False)["ate_m"].mean().mean())
    row["ate_max"] = float(run["ate_m"].max())
    row |= {column: float(run[column].mean()) for column in ("iterations", "solves", "evaluations", "seconds")}
    row["cap_hits"] = int(run["budget_exhausted"].sum())
    return row


def robust_backend_rows(
    runs: dict[tuple[str, str], pd.DataFrame], odometry: Summary
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The table rows from the run files keyed by (policy, back end), in that order, and the odometry footer."""
    rows = pd.DataFrame([_pooled(policy, backend, run) for (policy, backend), run in runs.items()])
    footer = pd.DataFrame([{"policy": ODOMETRY, "backend": ODOMETRY, "policy_label": "--",
                            "backend_label": BACKEND_LABELS[ODOMETRY], "ate_mean": odometry.ate_mean_m,
                            "ate_max": odometry.ate_max_m}], columns=rows.columns)  # fmt: skip
    return rows, footer


def robust_backends_caption(
    dataset: str, n_descriptors: int, n_sequences: int, parameters: dict, map_closures: bool = False
) -> str:
    """The LaTeX caption: what the rows are, the back ends' parameters (``robust_backends`` keys) and the shares;
    ``map_closures``: the table has MapClosures rows (no descriptor, one graph per sequence)."""
    p = parameters["inlier_probability"]
    families = f"{n_descriptors} descriptor families" + (" (MapClosures: none)" if map_closures else "")
    return (
        f"Front-end admission under robust back ends, dataset {escape_latex(dataset)}: each policy's loop "
        f"factors pooled over {families} and {n_sequences} sequences, optimised by the "
        f"paper's Gaussian LM, by GTSAM M-estimators on the loop factors (Huber $k={parameters['huber_k']:g}$, "
        f"Cauchy $k={parameters['cauchy_k']:g}$, DCS $\\Phi={parameters['dcs_phi']:g}$, on the whitened residual "
        f"norm), by GTSAM GNC (TLS, Geman-McClure; inlier cost bound $\\frac{{1}}{{2}}\\chi^2_3({p:g})$ of the "
        f"loop noise; kept: final weight $\\geq 0.5$) and by PCM (pairwise cycle consistency within "
        f"$\\chi^2_3({p:g})$, maximum clique, then the Gaussian LM). Same odometry and loop noise as the paper; "
        "LM capped at the paper's evaluation budget except inside GNC (each inner solve capped in iterations). "
        "False rej./True kept/Harm. rej.: share of the false (reference-negative), true and harmful factors "
        "rejected or kept (GNC and PCM only). ATE mean: mean of the families' mean ATE; ATE max: worst sequence "
        "of any family (m). Iter./graph: LM iterations per graph (GNC: over all inner solves); Solves/graph: "
        "LM solves (GNC: 1 + outer iterations)."
    )


def plot_robust_backends_ate_max(rows: pd.DataFrame, footer: pd.DataFrame, path: str | Path) -> None:
    """Grouped bars: worst-sequence ATE (m) per back end (groups) and policy (bars); dashed: odometry only."""
    policies = list(dict.fromkeys(rows["policy"]))
    backends = list(dict.fromkeys(rows["backend"]))
    width = 0.8 / len(policies)
    fig, ax = plt.subplots(figsize=(7.5, 3.6))
    x = np.arange(len(backends))
    for i, policy in enumerate(policies):
        values = rows[rows["policy"] == policy].set_index("backend").reindex(backends)["ate_max"]
        offset = x - 0.4 + width * (i + 0.5)
        ax.bar(offset, values, width=width, label=label(policy), zorder=2)
        for xi, value in zip(offset, values):
            ax.annotate(f"{value:.2f}", (xi, value), ha="center", va="bottom", fontsize=6, xytext=(0, 1),
                        textcoords="offset points")  # fmt: skip
    ax.axhline(float(footer["ate_max"].iloc[0]), color="0.4", ls="--", lw=0.8, zorder=1, label="odometry only")
    ax.set_xticks(x, [BACKEND_LABELS.get(b, b) for b in backends], rotation=20, ha="right", fontsize=8)
    ax.set_ylabel("ATE max [m]")
    ax.set_title("Worst-sequence ATE per policy and back end", fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
    ax.grid(axis="y", color="0.9", zorder=0)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=150)
    plt.close(fig)
