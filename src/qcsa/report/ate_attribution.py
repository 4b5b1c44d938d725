"""The ATE-attribution table: per policy and descriptor family the worst sequence and what decides its ATE.

Each row summarises one (policy, descriptor) run's per-sequence attribution CSV
(:mod:`qcsa.diagnostics.ate_attribution`): the sequence of largest ATE with all factors, its ATE with the
k worst-measured factors removed, with every harmful factor removed and with the optimiser run to
convergence, and the harmful-factor counts of that sequence and of the family. One pooled row per policy
names the worst run over all families and sums the counts.
"""

from __future__ import annotations

import pandas as pd

from qcsa.descriptors.registry import descriptor_label
from qcsa.diagnostics.ate_attribution import ate_minus_column
from qcsa.policies import label
from qcsa.report.tables import Column, escape_latex

ALL_FAMILIES = "all"


def _summary_row(policy: str, descriptor: str, family: str, runs: pd.DataFrame, removal_counts: list[int]) -> dict:
    worst = runs.loc[runs["ate_all_m"].idxmax()]
    return {
        "method": label(policy),
        "family": family,
        "policy": policy,
        "descriptor": descriptor,
        "seq": worst["seq"],
        "factors": int(worst["n_factors"]),
        "harmful": int(worst["n_harmful"]),
        "harmful_family": int(runs["n_harmful"].sum()),
        "factors_family": int(runs["n_factors"].sum()),
        "harmful_cell": f"{int(worst['n_harmful'])}/{int(runs['n_harmful'].sum())}",
        "cap_hits": int(runs["budget_exhausted"].sum()),
        "runs": len(runs),
        "cap_cell": f"{int(runs['budget_exhausted'].sum())}/{len(runs)}",
        "ate_odometry": float(worst["ate_odometry_m"]),
        "ate_all": float(worst["ate_all_m"]),
        **{f"ate_minus_{k}": float(worst[ate_minus_column(k)]) for k in removal_counts},
        "ate_harmful_removed": float(worst["ate_harmful_removed_m"]),
        "ate_converged": float(worst["ate_converged_m"]),
        "converged": bool(worst["converged"]),
        "converged_family": bool(runs["converged"].all()),
        "worst_factors": worst["worst_factors"],
    }


def ate_attribution_rows(
    runs: dict[tuple[str, str], pd.DataFrame], removal_counts: list[int]
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(per policy and family rows, pooled per-policy rows) from {(policy, descriptor): per-run CSV table}.

    The pooled row's ``seq`` and ``descriptor`` are those of the policy's worst run over all families; its
    counts are sums over families (the harmful cell: worst run / all runs).
    """
    rows, pooled = [], []
    policies = list(dict.fromkeys(policy for policy, _ in runs))
    for policy in policies:
        tables = {descriptor: table for (p, descriptor), table in runs.items() if p == policy}
        for descriptor, table in tables.items():
            family = descriptor_label(descriptor)
            rows.append(_summary_row(policy, descriptor, family, table, removal_counts))
        everything = pd.concat([table.assign(descriptor=d) for d, table in tables.items()], ignore_index=True)
        worst_descriptor = everything.loc[everything["ate_all_m"].idxmax(), "descriptor"]
        family = f"{ALL_FAMILIES} ({descriptor_label(worst_descriptor)})"
        pooled.append(_summary_row(policy, ALL_FAMILIES, family, everything, removal_counts))
    return pd.DataFrame(rows), pd.DataFrame(pooled)


def ate_attribution_columns(removal_counts: list[int]) -> list[Column]:
    """LaTeX columns of the table for the configured removal counts."""
    return [
        Column("method", "Method", "l"),
        Column("family", "Family", "l"),
        Column("seq", "Seq.", "l"),
        Column("factors", "Fac."),
        Column("harmful_cell", "Harm."),
        Column("cap_cell", "Cap"),
        Column("ate_all", "ATE", fmt="{:.2f}"),
        *(Column(f"ate_minus_{k}", f"$-{k}$", fmt="{:.2f}") for k in removal_counts),
        Column("ate_harmful_removed", r"$-$harm.", fmt="{:.2f}"),
        Column("ate_converged", "conv.", fmt="{:.2f}"),
    ]


def ate_attribution_caption(
    rows: pd.DataFrame, *, dataset: str, odometry_ate_max_m: float, max_evaluations: int,
    converged_max_evaluations: int, harmful_error_m: float, harmful_error_deg: float,
) -> str:  # fmt: skip
    """The caption: what each column is, the odometry-only worst ATE (m) and any run that did not converge."""
    not_converged = rows[~rows["converged_family"]]
    names = [f"{method} {family}" for method, family in zip(not_converged["method"], not_converged["family"])]
    convergence = "every run converged within that budget" if not names else "not converged: " + ", ".join(names)
    return (
        f"Where the worst ATE comes from ({escape_latex(dataset)}). Per method and descriptor family the sequence "
        "of largest ATE (m) with all factors, and its ATE with the $k$ factors of largest measurement error "
        "removed (translation error plus rotation error at the reference-loop tolerance's rate), with every "
        f"harmful factor (measurement off by $\\geq$ {harmful_error_m:g} m or $\\geq$ {harmful_error_deg:g}$^\\circ$) "
        f"removed, and with the optimiser run to convergence ({converged_max_evaluations} instead of "
        f"{max_evaluations} evaluations; {escape_latex(convergence)}). Harm.: harmful factors in that sequence / "
        f"in the family; Cap: sequences whose {max_evaluations}-evaluation cap was hit. The last block pools "
        f"every family. Odometry only: worst ATE {odometry_ate_max_m:.3f} m."
    )
