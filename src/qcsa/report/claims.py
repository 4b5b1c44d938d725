"""The claims table: each comparative statement of the paper's Sec. V, tested on this run's table CSVs.

Every claim is one :class:`Claim` in :data:`CLAIMS`: the paper table it is about (its CSV is
``results/<dataset>/tables/<TABLE_SOURCES[table]>.csv``), the claim with its test spelled out, the
paper's numbers, and a check, a function of that CSV returning this run's numbers in the paper's form
and whether the test passes. ``holds`` is "yes", "no" or "n.a.": n.a. when the CSV was not given
(``ours`` reads "table not built"), when a row the claim compares is absent, or when a value is NaN.

The checks read the columns of the table writers: Table I ``lib_sparse`` (Aggregate rows per policy,
and the odometry row), II ``icp_dependence`` (one row per policy, gate off/on), III ``qcs_sensitivity``
(``param``/``value`` rows), IV ``same_budget`` (one row per policy), V ``qcs_ablation`` (one row per
stage), the runtime section ``runtime`` (the Aggregate row per policy, ``top1`` and ``qcsa``: ``gicp_q`` on
the timed sequence and ``verifier_ms_q``, the expected online verifier cost per query, ms). Table VI
(``helipr_fixed``) the Aggregate row (over families and evaluations) per ``policy``, ``top1_same_acc``,
``llr_hardneg`` and ``qcsa``, with columns ``acc, fp, P, FA_1k, hn_acc``. Beyond the paper, the MapClosures
table ``map_closures`` (one row per ``policy``: ``qcsa``, ``top1`` aggregated over the families, ``map_closures``,
``map_closures_gicp``) and the robust back ends' rows of its policies (:func:`map_closures_findings`).
"""

from __future__ import annotations

import json
import operator
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from qcsa.io.files import read_csv
from qcsa.report.tables import escape_latex, format_cell, latex_opening

CLAIMS_CSV_COLUMNS = ("table", "claim", "paper", "ours", "holds")
#: The CSV (``results/<dataset>/tables/<name>.csv``) each paper table's claims read.
TABLE_SOURCES = {
    "I": "lib_sparse",
    "II": "icp_dependence",
    "III": "qcs_sensitivity",
    "IV": "same_budget",
    "V": "qcs_ablation",
    "VI": "helipr_fixed",
    "runtime": "runtime",
    "III-D": "calibration_validity",
    "robust": "robust_backends",
    "MapClosures": "map_closures",
}
NOT_BUILT = "table not built"
AGGREGATE = "Aggregate"
ODOMETRY = "odometry"
QCSA = "qcsa"


@dataclass(frozen=True)
class Outcome:
    """This run's numbers in the paper's form and the test's verdict (None: undefined, a value is NaN)."""

    ours: str
    holds: bool | None


Check = Callable[[pd.DataFrame], Outcome]
Selector = Callable[[pd.DataFrame], pd.Series]


@dataclass(frozen=True)
class Claim:
    """One claim of the paper: its table, the claim with its test, the paper's numbers and the check."""

    table: str
    text: str
    paper: str
    check: Check
    #: Its numbers are wall times of this machine under its load: tracked LaTeX tables name the runtime table
    #: instead of printing them (:func:`tracked_cells`); the CSV keeps them.
    timed: bool = False


class MissingRow(LookupError):
    """The table has no (single) row that a claim compares."""


def _verdict(ours: str, condition: bool, *values: float) -> Outcome:
    return Outcome(ours, None if any(pd.isna(v) for v in values) else bool(condition))


def _ratio(numerator: float, denominator: float) -> float:
    return numerator / denominator if denominator else float("nan")


def _row(table: pd.DataFrame, **match) -> pd.Series:
    selected = table
    for column, value in match.items():
        selected = selected[selected[column] == value]
    if len(selected) != 1:
        found = "no" if selected.empty else f"{len(selected)}"
        raise MissingRow(f"{found} row with " + ", ".join(f"{k} = {v}" for k, v in match.items()))
    return selected.iloc[0]


def _aggregate(policy: str) -> Selector:
    """Table I's Aggregate row of ``policy`` (the odometry row is an Aggregate row too)."""
    return lambda table: _row(table, descriptor=AGGREGATE, policy=policy)


def _policy(policy: str) -> Selector:
    return lambda table: _row(table, policy=policy)


def _stage(stage: int) -> Selector:
    return lambda table: _row(table, stage=stage)


def _compare(
    first: Selector, second: Selector, column: str, fmt: str, test: Callable[[float, float], bool], unit: str = ""
) -> Check:
    """``test(first[column], second[column])``; ours "a vs b" (``unit`` appended)."""

    def check(table: pd.DataFrame) -> Outcome:
        a, b = first(table)[column], second(table)[column]
        return _verdict(f"{fmt.format(a)} vs {fmt.format(b)}{unit}", test(a, b), a, b)

    return check


def _below(selector: Selector, column: str, bound: float, fmt: str) -> Check:
    """``selector[column] < bound``; ours the value."""

    def check(table: pd.DataFrame) -> Outcome:
        value = selector(table)[column]
        return _verdict(fmt.format(value), value < bound, value)

    return check


def _at_most_half(first: Selector, second: Selector, column: str) -> Check:
    """``first[column] <= second[column] / 2``; ours "a vs b (a/b x)" for counts."""

    def check(table: pd.DataFrame) -> Outcome:
        a, b = first(table)[column], second(table)[column]
        return _verdict(f"{a:.0f} vs {b:.0f} ({_ratio(a, b):.2f}x)", a <= b / 2, a, b)

    return check


# --------------------------------------------------------------------------- Table I


def _factor_reduction(table: pd.DataFrame) -> Outcome:
    qcsa, top1 = _aggregate(QCSA)(table)["edges"], _aggregate("top1")(table)["edges"]
    return _verdict(f"{qcsa:.0f} vs {top1:.0f} ({_ratio(top1, qcsa):.1f}x)", qcsa <= top1 / 2, qcsa, top1)


def _mean_ate_within_10_percent(table: pd.DataFrame) -> Outcome:
    qcsa, top1 = _aggregate(QCSA)(table)["ate_mean"], _aggregate("top1")(table)["ate_mean"]
    change = _ratio(qcsa, top1) - 1.0
    return _verdict(f"{qcsa:.3f} vs {top1:.3f} m ({change:+.0%})", qcsa <= 1.1 * top1, qcsa, top1, change)


# --------------------------------------------------------------------------- Table II


def _gate_removes_most(policy: str) -> Check:
    """The gate keeps fewer than half of the gate-off false positives of ``policy``."""

    def check(table: pd.DataFrame) -> Outcome:
        off, on = _policy(f"{policy}_gate_off")(table)["fp"], _policy(policy)(table)["fp"]
        removed = 1.0 - _ratio(on, off)
        return _verdict(f"{on:.0f} of {off:.0f} kept ({removed:.0%} removed)", removed > 0.5, removed)

    return check


# --------------------------------------------------------------------------- Table III


def _horizon_length(label: str) -> tuple[int, int]:
    n_min, n_max = json.loads(label)
    return n_max - n_min, n_max


def _sweep(table: pd.DataFrame, param: str) -> pd.DataFrame:
    """The ``param`` rows ordered by value (delta ascending, horizon from the shortest); at least two."""
    rows = table[table["param"] == param]
    if len(rows) < 2:
        raise MissingRow(f"{len(rows)} {param} rows (a sweep needs two)")
    order = float if param == "delta" else (lambda v: _horizon_length(str(v)))
    return rows.iloc[sorted(range(len(rows)), key=lambda i: order(rows["value"].iloc[i]))]


def _monotone(param: str, column: str, fmt: str, step_holds: Callable[[np.ndarray], np.ndarray]) -> Check:
    """``step_holds`` on every step between consecutive sweep rows; ours the values in sweep order."""

    def check(table: pd.DataFrame) -> Outcome:
        values = _sweep(table, param)[column].to_numpy(dtype=float)
        ours = ", ".join(fmt.format(v) for v in values)
        return _verdict(ours, bool(np.all(step_holds(np.diff(values)))), *values)

    return check


# --------------------------------------------------------------------------- Table IV


def _sparse_rows(table: pd.DataFrame) -> pd.DataFrame:
    """Table IV's sparse-loop rows other than QCSA."""
    return table[~table["policy"].isin([ODOMETRY, QCSA])]


def _top1_rows(table: pd.DataFrame) -> pd.DataFrame:
    return table[table["policy"].str.startswith("top1_")]


def _extreme(
    own: Selector,
    others: Callable[[pd.DataFrame], pd.DataFrame],
    column: str,
    fmt: str,
    lowest: bool,
    label: Callable[[pd.Series], str],
) -> Check:
    """``own[column]`` strictly below (``lowest``) or above every other row; ours "own vs best other (its label)"."""

    def check(table: pd.DataFrame) -> Outcome:
        row = own(table)
        rest = others(table).drop(index=row.name, errors="ignore")
        if rest.empty:
            raise MissingRow(f"no rows to compare {column} with")
        if rest[column].isna().any():
            return Outcome(f"{fmt.format(row[column])} vs nan", None)
        best = rest.loc[rest[column].idxmin() if lowest else rest[column].idxmax()]
        holds = row[column] < best[column] if lowest else row[column] > best[column]
        return _verdict(f"{fmt.format(row[column])} vs {fmt.format(best[column])} ({label(best)})", holds, row[column])

    return check


def _method(row: pd.Series) -> str:
    return str(row["method"])


def _seqslam_closer(table: pd.DataFrame) -> Outcome:
    qcsa, seqslam, top1 = _policy(QCSA)(table), _policy("seqslam")(table), _top1_rows(table)
    if top1.empty:
        raise MissingRow("no sparse Top1+G-ICP rows")
    columns = ("ate_mean", "ate_max")
    seqslam_gaps = [abs(seqslam[c] - qcsa[c]) for c in columns]
    top1_gaps = [float((top1[c] - qcsa[c]).abs().min(skipna=False)) for c in columns]
    ours = (
        f"mean gap {seqslam_gaps[0]:.3f} vs {top1_gaps[0]:.3f}, worst gap {seqslam_gaps[1]:.3f} vs {top1_gaps[1]:.3f}"
    )
    holds = all(s < t for s, t in zip(seqslam_gaps, top1_gaps))
    return _verdict(ours, holds, *seqslam_gaps, *top1_gaps)


def _equal_budget(table: pd.DataFrame) -> Outcome:
    budget, factors = _policy(QCSA)(table)["factors"], _sparse_rows(table)["factors"]
    if factors.empty:
        raise MissingRow("no sparse rows besides QCSA")
    ours = f"{factors.min():.0f} to {factors.max():.0f} vs {budget:.0f}"
    return _verdict(ours, bool((factors == budget).all()), budget, *factors)


# --------------------------------------------------------------------------- Table V


def _other_stages(table: pd.DataFrame) -> pd.DataFrame:
    return table[table["stage"] != 4]


def _stage_label(row: pd.Series) -> str:
    return f"Stage {row['stage']:.0f}"


# --------------------------------------------------------------------------- Table VI


def _same_count_precision(table: pd.DataFrame) -> Outcome:
    qcsa, matched = _aggregate(QCSA)(table), _aggregate("top1_same_acc")(table)
    ours = f"{qcsa['P']:.3f} vs {matched['P']:.3f} at {qcsa['acc']:.0f} vs {matched['acc']:.0f} accepted"
    holds = qcsa["P"] > matched["P"] and qcsa["acc"] == matched["acc"]
    return _verdict(ours, holds, qcsa["P"], matched["P"], qcsa["acc"], matched["acc"])


#: The claims of the paper's Sec. V, in table order.
CLAIMS = (
    Claim("I", "QCSA inserts at most half of Top1+G-ICP's loop factors (aggregate Edges; ours: Top1/QCSA ratio)",
          "492 vs 1853 (3.8x)", _factor_reduction),
    Claim("I", "QCSA's aggregate P is higher than Top1+G-ICP's", "0.717 vs 0.542",
          _compare(_aggregate(QCSA), _aggregate("top1"), "P", "{:.3f}", operator.gt)),
    Claim("I", "QCSA's aggregate FA/1k is lower than Top1+G-ICP's", "16.0 vs 97.7",
          _compare(_aggregate(QCSA), _aggregate("top1"), "FA_1k", "{:.1f}", operator.lt)),
    Claim("I", "QCSA runs G-ICP on fewer than one candidate per query (aggregate G-ICP/q below 1)", "0.476",
          _below(_aggregate(QCSA), "gicp_q", 1.0, "{:.3f}")),
    Claim("I", "QCSA's mean ATE is at most 10% above Top1+G-ICP's", "0.224 vs 0.229 m (-2%)",
          _mean_ate_within_10_percent),
    Claim("I", "QCSA's worst-sequence ATE is below Top1+G-ICP's", "0.778 vs 1.064 m",
          _compare(_aggregate(QCSA), _aggregate("top1"), "ate_max", "{:.3f}", operator.lt, " m")),
    Claim("I", "QCSA's mean ATE is below odometry-only", "0.224 vs 0.582 m",
          _compare(_aggregate(QCSA), _aggregate(ODOMETRY), "ate_mean", "{:.3f}", operator.lt, " m")),
    Claim("I", "QCSA's worst-sequence ATE is below odometry-only", "0.778 vs 2.175 m",
          _compare(_aggregate(QCSA), _aggregate(ODOMETRY), "ate_max", "{:.3f}", operator.lt, " m")),
    Claim("II", "Top1: the G-ICP gate removes most false positives (gate-on FP below half of gate-off FP)",
          "849 of 6704 kept (87% removed)", _gate_removes_most("top1")),
    Claim("II", "QCSA: the G-ICP gate removes most false positives (gate-on FP below half of gate-off FP)",
          "139 of 628 kept (78% removed)", _gate_removes_most(QCSA)),
    Claim("II", "With the gate off, QCSA's FP are well below Top1's (at most half): descriptor-stage admission "
          "shrinks the aliased pool before geometry", "628 vs 6704 (0.09x)",
          _at_most_half(_policy("qcsa_gate_off"), _policy("top1_gate_off"), "fp")),
    Claim("II", "With the gate off, QCSA's P is higher than Top1's", "0.362 vs 0.138",
          _compare(_policy("qcsa_gate_off"), _policy("top1_gate_off"), "P", "{:.3f}", operator.gt)),
    Claim("III", "Factors are non-decreasing in delta (delta rows in increasing delta)", "448, 485, 492, 502, 512",
          _monotone("delta", "edges", "{:.0f}", lambda step: step >= 0)),
    Claim("III", "FA/1k is non-decreasing in delta", "14.3, 15.7, 16.0, 16.8, 17.2",
          _monotone("delta", "FA_1k", "{:.1f}", lambda step: step >= 0)),
    Claim("III", "G-ICP/q is non-decreasing in delta", "0.378, 0.429, 0.476, 0.520, 0.567",
          _monotone("delta", "gicp_q", "{:.3f}", lambda step: step >= 0)),
    Claim("III", "A shorter horizon admits more factors (factors strictly decrease from the shortest to the "
          "longest horizon)", "626, 550, 492", _monotone("horizon", "edges", "{:.0f}", lambda step: step < 0)),
    Claim("III", "A shorter horizon admits more false admissions (FA/1k strictly decreases from the shortest to "
          "the longest horizon)", "24.7, 20.3, 16.0", _monotone("horizon", "FA_1k", "{:.1f}", lambda step: step < 0)),
    Claim("IV", "Every sparse row inserts QCSA's number of factors (ours: fewest to most vs QCSA's)",
          "492 to 492 vs 492", _equal_budget),
    Claim("IV", "At the equal budget QCSA has the lowest mean ATE of the sparse rows (ours: vs the lowest other)",
          "0.224 vs 0.272 (SeqSLAM)", _extreme(_policy(QCSA), _sparse_rows, "ate_mean", "{:.3f}", True, _method)),
    Claim("IV", "At the equal budget QCSA has the lowest worst-sequence ATE of the sparse rows",
          "0.778 vs 0.895 (SeqSLAM)", _extreme(_policy(QCSA), _sparse_rows, "ate_max", "{:.3f}", True, _method)),
    Claim("IV", "SeqSLAM's mean and worst ATE are closer to QCSA's than any sparse Top1+G-ICP row's (absolute "
          "gaps, m; ours: SeqSLAM's vs the smallest Top1 gap)", "mean gap 0.048 vs 0.351, worst gap 0.117 vs 1.709",
          _seqslam_closer),
    Claim("IV", "Fitness ranking has the highest P of the sparse Top1+G-ICP rows", "0.770 vs 0.591 "
          "(Top1+G-ICP run-balanced)", _extreme(_policy("top1_fitness"), _top1_rows, "P", "{:.3f}", False, _method)),
    Claim("IV", "Fitness ranking has the lowest FA/1k of the sparse Top1+G-ICP rows", "14.5 vs 25.8 "
          "(Top1+G-ICP run-balanced)", _extreme(_policy("top1_fitness"), _top1_rows, "FA_1k", "{:.1f}", True, _method)),
    Claim("V", "Stage 2 (HN null) raises pair P over Stage 1 (Vanilla LLR)", "0.385 vs 0.180",
          _compare(_stage(2), _stage(1), "pair_P", "{:.3f}", operator.gt)),
    Claim("V", "Stage 2 lowers FA/1k below Stage 1", "36.8 vs 559.5",
          _compare(_stage(2), _stage(1), "FA_1k", "{:.1f}", operator.lt)),
    Claim("V", "Stage 2 admits fewer pairs than Stage 1", "520 vs 5927",
          _compare(_stage(2), _stage(1), "acc", "{:.0f}", operator.lt)),
    Claim("V", "Stage 3 (pair quantile) admits more pairs than Stage 2", "1911 vs 520",
          _compare(_stage(3), _stage(2), "acc", "{:.0f}", operator.gt)),
    Claim("V", "Stage 4 (QCSA) has the highest pair P of all stages (ours: vs the highest other)",
          "0.717 vs 0.573 (Stage 3)", _extreme(_stage(4), _other_stages, "pair_P", "{:.3f}", False, _stage_label)),
    Claim("V", "Stage 4 has the lowest Acc./q of all stages", "0.057 vs 0.060 (Stage 2)",
          _extreme(_stage(4), _other_stages, "acc_q", "{:.3f}", True, _stage_label)),
    Claim("V", "Stage 4 has the lowest FA/1k of all stages", "16.0 vs 36.8 (Stage 2)",
          _extreme(_stage(4), _other_stages, "FA_1k", "{:.1f}", True, _stage_label)),
    Claim("VI", "QCSA's P is above Top1@same-Acc's at the same accepted count", "0.896 vs 0.865 at 1037 vs 1037 "
          "accepted", _same_count_precision),
    Claim("VI", "QCSA's FA/1k is below Top1@same-Acc's", "63.5 vs 82.3",
          _compare(_aggregate(QCSA), _aggregate("top1_same_acc"), "FA_1k", "{:.1f}", operator.lt)),
    Claim("VI", "QCSA accepts fewer false pairs than HardNeg LLR Test", "108 vs 491",
          _compare(_aggregate(QCSA), _aggregate("llr_hardneg"), "fp", "{:.0f}", operator.lt)),
    Claim("VI", "QCSA's HN-acc is below HardNeg LLR Test's", "0.029 vs 0.046",
          _compare(_aggregate(QCSA), _aggregate("llr_hardneg"), "hn_acc", "{:.3f}", operator.lt)),
    Claim("runtime", "QCSA's expected online verifier cost per query is below Top1+G-ICP's", "164.6 vs 224.2 ms/q",
          _compare(_aggregate(QCSA), _aggregate("top1"), "verifier_ms_q", "{:.1f}", operator.lt, " ms/q"), timed=True),
    Claim("runtime", "On the aliasing-heavy sequence QCSA runs G-ICP on fewer than one candidate per query", "0.723",
          _below(_aggregate(QCSA), "gicp_q", 1.0, "{:.3f}")),
)  # fmt: skip


# --------------------------------------------------------------------------- findings beyond the paper


def _pooled_within_band(table: pd.DataFrame) -> Outcome:
    rows = table[(table["descriptor"] == "pooled") & (table["fold"] == "pooled")].sort_values("delta")
    if rows.empty:
        raise MissingRow("no pooled calibration-validity rows")
    ours = ", ".join(f"{r.delta:g}: {r.empirical:.3f} [{r.band_low:.3f}, {r.band_high:.3f}]" for r in rows.itertuples())
    inside = (rows["band_low"] <= rows["empirical"]) & (rows["empirical"] <= rows["band_high"])
    return _verdict(ours, bool(inside.all()), *rows["empirical"])


def _folds_within_band(table: pd.DataFrame) -> Outcome:
    rows = table[(table["descriptor"] != "pooled") & (table["fold"] != "pooled")].dropna(subset=["empirical"])
    if rows.empty:
        raise MissingRow("no per-fold calibration-validity rows with hard-negative queries")
    inside = (rows["band_low"] <= rows["empirical"]) & (rows["empirical"] <= rows["band_high"])
    share = float(inside.mean())
    low, high = rows["empirical"].min(), rows["empirical"].max()
    ours = f"{share:.0%} of {len(rows)} inside; empirical {low:.3f} to {high:.3f}"
    return _verdict(ours, share >= 0.9, share)


def robust_backend_findings() -> tuple[Claim, ...]:
    """Findings of the robust-back-end study (``robust_backends``: one row per ``policy`` and ``backend``)."""

    def backend(policy: str, name: str) -> Selector:
        return lambda table: _row(table, policy=policy, backend=name)

    def at_least(selector: Selector, column: str, bound: float) -> Check:
        def check(table: pd.DataFrame) -> Outcome:
            value = selector(table)[column]
            ours = f"{value:.3f}" if pd.notna(value) else "none to count (share of 0)"
            return _verdict(ours, value >= bound, value)

        return check

    def qcsa_vs_best_top1(table: pd.DataFrame) -> Outcome:
        own, top1 = backend(QCSA, "gaussian")(table), table[table["policy"] == "top1"]
        if top1["ate_max"].isna().all():
            raise MissingRow("no top1 rows with an ATE")
        best = top1.loc[top1["ate_max"].idxmin()]
        ours = f"{own['ate_max']:.3f} vs {best['ate_max']:.3f} m ({best['backend']})"
        return _verdict(ours, own["ate_max"] <= best["ate_max"], own["ate_max"], best["ate_max"])

    return (
        Claim("robust", "A robust back end does not replace admission: QCSA + Gaussian worst ATE <= Top1+G-ICP + "
              "GNC-TLS worst ATE", "not reported",
              _compare(backend(QCSA, "gaussian"), backend("top1", "gnc_tls"), "ate_max", "{:.3f}", operator.le, " m")),
        Claim("robust", "QCSA + Gaussian worst ATE <= Top1+G-ICP's under its best back end (lowest worst ATE of "
              "the studied back ends; ours names it)", "not reported", qcsa_vs_best_top1),
        Claim("robust", "GNC-TLS helps Top1+G-ICP: Top1 + GNC-TLS worst ATE <= Top1 + Gaussian worst ATE",
              "not reported",
              _compare(backend("top1", "gnc_tls"), backend("top1", "gaussian"), "ate_max", "{:.3f}", operator.le,
                       " m")),
        Claim("robust", "GNC-TLS rejects at least half of Top1+G-ICP's harmful factors (share rejected)",
              "not reported", at_least(backend("top1", "gnc_tls"), "harmful_rejected_share", 0.5)),
        Claim("robust", "PCM keeps at least 90% of QCSA's true factors (share kept)", "not reported",
              at_least(backend(QCSA, "pcm"), "true_kept_share", 0.9)),
    )  # fmt: skip


def map_closures_findings() -> tuple[Claim, ...]:
    """QCSA against MapClosures (issue 34; the paper reports none of these): the MapClosures table (QCSA aggregated
    over the families as in Table I, MapClosures one run) and the robust-back-end rows of both, under GNC-TLS."""

    def backend(policy: str, name: str) -> Selector:
        return lambda table: _row(table, policy=policy, backend=name)

    def kept_share(policy: str, name: str, part: str, whole: str) -> Selector:
        """One back end's row of ``policy`` with ``share`` = ``part / whole`` (e.g. true kept over kept)."""

        def select(table: pd.DataFrame) -> pd.Series:
            row = backend(policy, name)(table).copy()
            row["share"] = _ratio(row[part], row[whole])
            return row

        return select

    def harmful_kept_per_graph(policy: str, name: str) -> Selector:
        def select(table: pd.DataFrame) -> pd.Series:
            row = backend(policy, name)(table).copy()
            row["harmful_kept"] = _ratio(row["harmful_factors"] - row["harmful_rejected"], row["graphs"])
            return row

        return select

    mc = "map_closures"
    return (
        Claim("MapClosures", "QCSA's worst-sequence ATE (worst of any family) is below MapClosures' (worst of its "
              "sequences)", "not reported",
              _compare(_policy(QCSA), _policy(mc), "ate_max", "{:.3f}", operator.lt, " m")),
        Claim("MapClosures", "QCSA's worst-sequence ATE is below MapClosures+G-ICP's", "not reported",
              _compare(_policy(QCSA), _policy(f"{mc}_gicp"), "ate_max", "{:.3f}", operator.lt, " m")),
        Claim("MapClosures", "QCSA's P (over its families) is higher than MapClosures'", "not reported",
              _compare(_policy(QCSA), _policy(mc), "P", "{:.3f}", operator.gt)),
        Claim("MapClosures", "QCSA inserts no more harmful factors per family than MapClosures (Harm. / families)",
              "not reported", _compare(_policy(QCSA), _policy(mc), "harmful_per_family", "{:.1f}", operator.le)),
        Claim("robust", "With a robust back end on both: QCSA + GNC-TLS worst ATE <= MapClosures + GNC-TLS worst "
              "ATE", "not reported",
              _compare(backend(QCSA, "gnc_tls"), backend(mc, "gnc_tls"), "ate_max", "{:.3f}", operator.le, " m")),
        Claim("robust", "A robust back end does not make up for MapClosures' admission: QCSA + Gaussian worst ATE <= "
              "MapClosures + GNC-TLS worst ATE", "not reported",
              _compare(backend(QCSA, "gaussian"), backend(mc, "gnc_tls"), "ate_max", "{:.3f}", operator.le, " m")),
        Claim("robust", "Under GNC-TLS QCSA's kept factors are more often true than MapClosures' (true kept / kept, "
              "per factor)", "not reported",
              _compare(kept_share(QCSA, "gnc_tls", "true_kept", "kept"), kept_share(mc, "gnc_tls", "true_kept", "kept"),
                       "share", "{:.3f}", operator.gt)),
        Claim("robust", "Under GNC-TLS QCSA keeps no more harmful factors per graph (family x sequence) than "
              "MapClosures", "not reported",
              _compare(harmful_kept_per_graph(QCSA, "gnc_tls"), harmful_kept_per_graph(mc, "gnc_tls"),
                       "harmful_kept", "{:.2f}", operator.le)),
    )  # fmt: skip


#: Findings beyond the paper's claims, from the diagnostics (the paper reports none of these numbers).
FINDINGS = (
    Claim("I", "QCSA inserts no more harmful factors than Top1+G-ICP (Harm.: measurement off the reference by at "
          "least the diagnostics thresholds; P counts harmless and harmful false factors alike)", "not reported",
          _compare(_aggregate(QCSA), _aggregate("top1"), "harmful", "{:.0f}", operator.le)),
    Claim("III-D", "Conformal promise: pooled over families and folds, the share of held-out clear hard-negative "
          "queries that trigger lies within its 95% finite-sample band at every configured delta (ours: delta: "
          "share [band])", "delta by construction", _pooled_within_band),
    Claim("III-D", "Exchangeable sequences: at least 90% of the (family, held-out fold, delta) trigger shares lie "
          "within their own 95% band", "assumed", _folds_within_band),
)  # fmt: skip


def grouped_by_table(claims: tuple[Claim, ...]) -> tuple[Claim, ...]:
    """``claims`` reordered so that each table's claims form one block, tables in order of first appearance
    (stable: a finding joins the block of its table's paper claims)."""
    order = {table: i for i, table in enumerate(dict.fromkeys(claim.table for claim in claims))}
    return tuple(sorted(claims, key=lambda claim: order[claim.table]))


def _holds_text(holds: bool | None) -> str:
    return "n.a." if holds is None else "yes" if holds else "no"


def read_table_csvs(paths: Mapping[str, str | Path]) -> dict[str, pd.DataFrame]:
    """The table CSVs the claims read, keyed by name: a truncated one raises naming it (its cut rows would read as
    absent, the claims as n.a.)."""
    return {name: read_csv(path, "table CSV") for name, path in paths.items()}


def claim_rows(tables: Mapping[str, pd.DataFrame], claims: tuple[Claim, ...] = CLAIMS) -> pd.DataFrame:
    """One row per claim from the table CSVs keyed by name (:data:`TABLE_SOURCES`); absent tables give n.a."""
    rows = []
    for claim in claims:
        source = TABLE_SOURCES[claim.table]
        if source not in tables:
            outcome = Outcome(NOT_BUILT, None)
        else:
            try:
                outcome = claim.check(tables[source])
            except MissingRow as missing:
                outcome = Outcome(str(missing), None)
        rows.append([claim.table, claim.text, claim.paper, outcome.ours, _holds_text(outcome.holds)])
    return pd.DataFrame(rows, columns=list(CLAIMS_CSV_COLUMNS))


TIMED_CLAIMS = frozenset(claim.text for claim in CLAIMS if claim.timed)
#: The ours and holds cells of a timed claim in a tracked LaTeX table.
TIMED_CELLS = ("timed: see runtime.tex", "timed")


def tracked_cells(row: Mapping[str, str]) -> tuple[str, str]:
    """The ours and holds cells of a claims row in a tracked LaTeX table: a timed claim's numbers and verdict
    change with the machine and its load, so they are left to the runtime table and the CSV."""
    return TIMED_CELLS if row["claim"] in TIMED_CLAIMS else (row["ours"], row["holds"])


def claims_caption(dataset: str, delta: float, horizon: list[int], descriptors: list[str], sequences: list[str]) -> str:
    """The LaTeX caption: the dataset and configuration that produced the table, and how to read it."""
    return (
        f"Claims of the paper's Sec.~V tested on this run: dataset {escape_latex(dataset)}, "
        f"{len(descriptors)} descriptor families, sequences {escape_latex(', '.join(sequences))}, "
        f"$\\delta={delta:g}$, horizon $[{horizon[0]}, {horizon[1]}]$. Paper: the paper's numbers for the claim; "
        "ours: this run's in the same form, computed from the other tables' CSVs; holds: whether ours pass the "
        "test stated in the claim (n.a.: the table is not built, a row is absent or a value is undefined; timed: "
        "wall times of this machine, in the runtime table). "
        "Rows whose paper entry is ``not reported'', ``assumed'' or ``delta by construction'' are findings beyond "
        "the paper, from this pipeline's diagnostics."
    )


def claims_latex(rows: pd.DataFrame, caption: str, label: str = "tab:claims") -> str:
    """The claims table as a booktabs ``table*``, the paper table named once per block of its claims."""
    lines = [
        *latex_opening(caption, label, "lp{7.6cm}p{3.4cm}p{3.4cm}l", wide=True, tabcolsep_pt=3),
        r"Table & Claim (test) & Paper & Ours & Holds \\",
    ]
    previous = None
    for row in rows.to_dict(orient="records"):
        if row["table"] != previous:
            lines.append(r"\midrule")
        name = "" if row["table"] == previous else row["table"]
        cells = [name, row["claim"], row["paper"], *tracked_cells(row)]
        lines.append(" & ".join(format_cell(c, "{}") for c in cells) + r" \\")
        previous = row["table"]
    lines += [r"\bottomrule", r"\end{tabular}", r"\end{table*}", ""]
    return "\n".join(lines)


def write_claims(rows: pd.DataFrame, tex_path: str | Path, csv_path: str | Path, caption: str) -> None:
    """Write the claims table as LaTeX and CSV (columns :data:`CLAIMS_CSV_COLUMNS`)."""
    for path in (Path(tex_path), Path(csv_path)):
        path.parent.mkdir(parents=True, exist_ok=True)
    Path(tex_path).write_text(claims_latex(rows, caption))
    rows.to_csv(csv_path, index=False)
