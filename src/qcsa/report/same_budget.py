"""Table IV (``same_budget``): sparse loop-factor policies at QCSA's factor budget, and an ATE-max bar figure.

Rows follow the paper: odometry only, the three sparse Top1+G-ICP
selections, SeqSLAM, QCSA. Each row is the Aggregate row of Table I's
computation (:func:`qcsa.report.lib_sparse.lib_sparse_rows`) over the
descriptor families: counts summed over families, so P, R, FA/1k and G-ICP/q
are ratios of the pooled counts; ATE mean is the mean of the families' mean
ATE and ATE max the worst sequence of any family (metres). The budget of a
family is QCSA's number of inserted factors there
(:mod:`qcsa.admission.same_budget`); a row that had fewer candidates than
the budget keeps all of them and is listed by :func:`budget_shortfalls`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from qcsa.config import DiagnosticsConfig  # noqa: E402
from qcsa.descriptors.registry import descriptor_label  # noqa: E402
from qcsa.policies import label  # noqa: E402
from qcsa.report.lib_sparse import AGGREGATE, ODOMETRY, harmful_note  # noqa: E402
from qcsa.report.tables import Column, escape_latex  # noqa: E402

QCSA = "qcsa"
SAME_BUDGET_CSV_COLUMNS = (
    "method", "P", "R", "FA_1k", "gicp_q", "ate_mean", "ate_max", "factors",
    "policy", "budget", "tp", "fp", "n_positive", "query_groups", "gate_evaluations",
    "harmful", "correct_meas", "meas_precision",
)  # fmt: skip
SAME_BUDGET_COLUMNS = [
    Column("method", "Method", "l"),
    Column("P", "P", fmt="{:.3f}"),
    Column("R", "R", fmt="{:.3f}"),
    Column("FA_1k", "FA/1k", fmt="{:.1f}"),
    Column("gicp_q", "G-ICP/q", fmt="{:.3f}"),
    Column("ate_mean", "ATE mean", fmt="{:.3f}"),
    Column("ate_max", "ATE max", fmt="{:.3f}"),
    Column("factors", "Factors", fmt="{:.0f}"),
    Column("harmful", "Harm.", fmt="{:.0f}"),
]


def descriptor_budgets(descriptor_rows: pd.DataFrame) -> dict[str, int]:
    """{descriptor: QCSA's inserted factors} from Table I-style rows (:func:`lib_sparse_rows`)."""
    qcsa = descriptor_rows[(descriptor_rows["policy"] == QCSA) & (descriptor_rows["descriptor"] != AGGREGATE)]
    if qcsa.empty:
        raise ValueError("the same-budget table needs the qcsa metrics of every descriptor (they set the budget)")
    return {str(d): int(e) for d, e in zip(qcsa["descriptor"], qcsa["edges"])}


@dataclass(frozen=True)
class Shortfall:
    """A (policy, descriptor) whose candidates did not reach the budget: all ``factors`` were kept."""

    policy: str
    descriptor: str
    factors: int
    budget: int


def budget_shortfalls(descriptor_rows: pd.DataFrame, policies: list[str]) -> list[Shortfall]:
    """The (policy, descriptor) rows with fewer factors than the budget; ValueError for any above it."""
    budgets = descriptor_budgets(descriptor_rows)
    shortfalls = []
    for row in descriptor_rows.to_dict(orient="records"):
        if row["policy"] not in policies or row["policy"] == QCSA or row["descriptor"] == AGGREGATE:
            continue
        budget, factors = budgets[row["descriptor"]], int(row["edges"])
        if factors > budget:
            raise ValueError(f"{row['policy']}/{row['descriptor']}: {factors} factors exceed the budget {budget}")
        if factors < budget:
            shortfalls.append(Shortfall(row["policy"], row["descriptor"], factors, budget))
    return shortfalls


def same_budget_rows(descriptor_rows: pd.DataFrame, policies: list[str]) -> pd.DataFrame:
    """Table IV rows: odometry only, then the Aggregate row of every policy in ``policies`` (that order)."""
    total_budget = sum(descriptor_budgets(descriptor_rows).values())
    aggregate = descriptor_rows[descriptor_rows["descriptor"] == AGGREGATE].set_index("policy")
    missing = [p for p in [ODOMETRY, *policies] if p not in aggregate.index]
    if missing:
        raise ValueError(f"no Aggregate rows for policies {missing}")
    rows = []
    for policy in [ODOMETRY, *policies]:
        source = aggregate.loc[policy]
        is_odometry = policy == ODOMETRY
        rows.append(
            {
                "method": label(policy),
                "P": source["P"],
                "R": source["R"],
                "FA_1k": source["FA_1k"],
                "gicp_q": 0.0 if is_odometry else source["gicp_q"],
                "ate_mean": source["ate_mean"],
                "ate_max": source["ate_max"],
                "factors": source["edges"],
                "policy": policy,
                "budget": np.nan if is_odometry else total_budget,
                "tp": source["tp"],
                "fp": source["fp"],
                "n_positive": source["n_positive"],
                "query_groups": source["query_groups"],
                "gate_evaluations": 0 if is_odometry else source["gate_evaluations"],
                "harmful": source["harmful"],
                "correct_meas": source["correct_meas"],
                "meas_precision": source["meas_precision"],
            }
        )
    return pd.DataFrame(rows, columns=list(SAME_BUDGET_CSV_COLUMNS))


def same_budget_caption(
    budgets: dict[str, int],
    shortfalls: list[Shortfall],
    delta: float,
    diagnostics: DiagnosticsConfig,
) -> str:
    """The LaTeX caption of Table IV: the budget, what is pooled, what G-ICP/q counts, any shortfall."""
    def name(descriptor: str) -> str:
        return escape_latex(descriptor_label(descriptor))

    per_family = ", ".join(f"{name(d)} {n}" for d, n in budgets.items())
    text = (
        f"Same-budget sparse comparison, pooled over {len(budgets)} descriptor families. "
        f"Budget, per family: the loop factors QCSA inserts at the main operating point ($\\delta={delta:g}$), "
        f"{per_family}; {sum(budgets.values())} in total. Every sparse row keeps exactly that many factors per "
        "family. Top1+G-ICP rows cut the dense Top1+G-ICP gate-passing factors: score = global descriptor-score "
        "top-$k$, fitness = global registration-fitness top-$k$ with RMSE tie-break, run-balanced = "
        "descriptor-score-ranked round robin over sequences; they select among pairs already registered, so "
        "their G-ICP/q is dense Top1's (one registration per query group). SeqSLAM ranks its gate-passing "
        "best matches by SeqSLAM score; its G-ICP/q counts one registration per matched query. "
        "P, R, FA/1k over motion-cluster pairs, counts summed over families (ratios of pooled sums); "
        "ATE: XY RMSE, mean of the families' mean and worst sequence of any family, metres. "
        + harmful_note(diagnostics)
    )
    if shortfalls:
        short = "; ".join(
            f"{escape_latex(label(s.policy))} on {name(s.descriptor)} "
            f"{s.factors} of {s.budget}"
            for s in shortfalls
        )
        text += f" Fewer candidates than the budget (all kept): {short}."
    return text


def plot_same_budget_ate_max(table: pd.DataFrame, descriptor_rows: pd.DataFrame, path: str | Path) -> None:
    """Bars: ATE max (m) of every Table IV row; dots: each descriptor family's worst-sequence ATE; dashed: odometry."""
    fig, ax = plt.subplots(figsize=(7.0, 3.6))
    x = np.arange(len(table))
    colours = ["0.6" if p == ODOMETRY else "tab:green" if p == QCSA else "tab:blue" for p in table["policy"]]
    ax.bar(x, table["ate_max"], color=colours, width=0.6, zorder=2)
    for i, policy in enumerate(table["policy"]):
        per_family = descriptor_rows[
            (descriptor_rows["policy"] == policy) & (descriptor_rows["descriptor"] != AGGREGATE)
        ]["ate_max"]
        ax.scatter(np.full(len(per_family), i), per_family, color="k", s=10, zorder=3)
    for i, value in enumerate(table["ate_max"]):
        ax.annotate(f"{value:.2f}", (i, value), ha="center", va="bottom", fontsize=7, xytext=(0, 2),
                    textcoords="offset points")  # fmt: skip
    odometry = table.loc[table["policy"] == ODOMETRY, "ate_max"]
    if len(odometry):
        ax.axhline(float(odometry.iloc[0]), color="0.4", ls="--", lw=0.8, zorder=1, label="odometry only")
        ax.legend(fontsize=7, loc="upper left")
    ax.set_ylim(0, 1.15 * float(np.nanmax([table["ate_max"].max(), descriptor_rows["ate_max"].max()])))
    ax.set_xticks(x, table["method"], rotation=20, ha="right", fontsize=8)
    ax.set_ylabel("ATE max [m]")
    ax.set_title("Same-budget comparison: worst-sequence ATE (bars), per descriptor family (dots)", fontsize=9)
    ax.grid(axis="y", color="0.9", zorder=0)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)
