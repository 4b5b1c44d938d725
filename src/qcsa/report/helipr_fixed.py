"""Table VI (``helipr_fixed``): fixed-transfer overlap admission, aggregated over families and evaluations.

Rows come from the outcome files of :mod:`qcsa.transfer.evaluation` (one per family and evaluation pair) and of
:mod:`qcsa.transfer.map_closures` (MapClosures' two policies, one per evaluation pair, "family"
:data:`qcsa.policies.MAP_CLOSURES_FAMILY`), in the catalogue's Table VI order (``TABLE_POLICIES["helipr_fixed"]``).
The CSV has one row per (policy, family, evaluation), per (policy, family) over the evaluations
(``evaluation`` "all") and per policy over both (``descriptor`` "Aggregate", ``evaluation`` "all");
counts are summed and rates are ratios of the sums. The LaTeX table shows the Aggregate rows, with the
paper's columns and G-ICP/q beside them.
"""

from __future__ import annotations

from functools import reduce
from operator import add
from pathlib import Path

import pandas as pd

from qcsa.config import GateConfig, LlrTestConfig, MapClosuresConfig
from qcsa.policies import label, table_policies
from qcsa.report.tables import Column, escape_latex, write_table
from qcsa.transfer.evaluation import PolicyOutcome, TransferOutcome

AGGREGATE = "Aggregate"
ALL_EVALUATIONS = "all"
HELIPR_COLUMNS = [
    Column("label", "Policy", "l"),
    Column("acc", "Acc.", fmt="{:d}"),
    Column("tp_fp", "TP/FP"),
    Column("P", "P", fmt="{:.3f}"),
    Column("R", "R", fmt="{:.3f}"),
    Column("FA_1k", "FA/1k", fmt="{:.1f}"),
    Column("hn_acc", "HN-acc", fmt="{:.3f}"),
    Column("gicp_q", "G-ICP/q", fmt="{:.3f}"),
]


def evaluation_name(query_seq: str, database_seq: str) -> str:
    """``<query>__<database>``: the name of one evaluation pair (as in the transfer file names)."""
    return f"{query_seq}__{database_seq}"


def _row(policy: str, descriptor: str, evaluation: str, outcome: PolicyOutcome) -> dict:
    counts, hard = outcome.counts, outcome.hard_negatives
    return {
        "policy": policy,
        "label": label(policy, "helipr_fixed"),
        "descriptor": descriptor,
        "evaluation": evaluation,
        "acc": counts.accepted,
        "tp": counts.tp,
        "fp": counts.fp,
        "tp_fp": f"{counts.tp}/{counts.fp}",
        "P": counts.precision,
        "R": counts.recall,
        "FA_1k": counts.fa_per_1k,
        "hn_acc": hard.rate,
        "gicp_q": counts.gicp_per_query,
        "query_groups": counts.n_query_groups,
        "positive_pairs": counts.n_positive,
        "gate_evaluations": counts.n_gate_evaluations,
        "hn_retrieved": hard.n_hard_negative,
        "hn_accepted": hard.n_accepted,
    }


def helipr_rows(outcomes: list[TransferOutcome]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(per-family rows: each family and evaluation, then each family over the evaluations; Aggregate rows),
    policies in table order; a policy's rows are those of the outcome files that hold it (the families' files the
    descriptor-based policies, MapClosures' files its own), and a policy no file holds has none."""
    if not outcomes:
        raise ValueError("no transfer outcomes")
    detail, family, total = [], [], []
    for policy in table_policies("helipr_fixed"):
        holding = [o for o in outcomes if policy in o.policies]
        if not holding:
            continue
        for descriptor in dict.fromkeys(o.descriptor for o in holding):
            mine = [o for o in holding if o.descriptor == descriptor]
            detail += [_row(policy, descriptor, evaluation_name(o.query_seq, o.database_seq), o.policies[policy])
                       for o in mine]  # fmt: skip
            family.append(_row(policy, descriptor, ALL_EVALUATIONS, reduce(add, (o.policies[policy] for o in mine))))
        total.append(_row(policy, AGGREGATE, ALL_EVALUATIONS, reduce(add, (o.policies[policy] for o in holding))))
    return pd.DataFrame(detail + family), pd.DataFrame(total)


def helipr_caption(
    *,
    dataset: str,
    pairs: list[list[str]],
    n_descriptors: int,
    delta: float,
    horizon: list[int],
    segment_steps: str,
    tests: LlrTestConfig,
    gate: GateConfig,
    map_closures: MapClosuresConfig | None = None,
) -> str:
    """The LaTeX caption: the protocol, where every threshold comes from, and which columns are the paper's (and,
    with ``map_closures``, a last sentence on the MapClosures rows)."""
    evaluations = ", ".join(f"{q} vs {d}" for q, d in pairs)
    steps = "dense 1.0\\,m keyframes" if segment_steps == "keyframes" else "anchors (10\\,m on both sides)"
    return escape_latex(
        f"Fixed-transfer overlap validation on the {dataset} transfer routes: {len(pairs)} cross-sequence "
        f"evaluations (query vs database: {evaluations}) and {n_descriptors} descriptor families, aggregated. "
    ) + (
        "Anchors: query every 10\\,m, database every 5\\,m of the dense 1.0\\,m keyframes; an anchor pair is "
        "positive below 7.5\\,m and a hard negative above 20\\,m. Every threshold is the library's, none is fitted "
        f"on the transfer routes: LLR maps and $a_\\delta$ ($\\delta={delta:g}$, horizon $[{horizon[0]},"
        f"{horizon[1]}]$) fitted on all library sequences, the SPRT boundaries {tests.accept_llr:g}/"
        f"{tests.reject_llr:g}, the G-ICP gate (fitness $\\geq$ {gate.fitness_min:g}, inlier RMSE $\\leq$ "
        f"{gate.rmse_max_m:g}\\,m); learned families keep their library weights. QCSA segments step along the "
        f"{steps}. Top1 accepts the rank-1 candidate of each query; Top1@same-Acc keeps QCSA's accepted count per "
        "family and evaluation by descriptor-distance ranking; the LLR tests admit candidate pairs before "
        "geometry; of these five only QCSA runs the gate. R: TP over reference-positive anchor pairs; FA/1k: false "
        "admissions per 1000 query groups; HN-acc: accepted share of retrieved (top-$M$) hard negatives. Policy to "
        "HN-acc are the paper's Table VI columns; G-ICP/q (gate evaluations per query group) is not in the paper."
    ) + ("" if map_closures is None else _map_closures_sentence(map_closures))


def _map_closures_sentence(config: MapClosuresConfig) -> str:
    """The caption's sentence on the MapClosures rows (qcsa.transfer.map_closures)."""
    return (
        f" MapClosures rows (not in the paper; one run per evaluation, no descriptor family): local maps every "
        f"{config.local_map_length_m:g}\\,m of odometry ({config.density_map_resolution_m:g}\\,m cells), the "
        "database's added first; the best closure of a query map with more than "
        f"{config.inlier_threshold:d} inliers places each of its query anchors at the nearest database anchor, "
        "which is the accepted pair; +G-ICP also passes that pair through the gate above."
    )


def write_helipr(
    family_rows: pd.DataFrame, aggregate_rows: pd.DataFrame, tex_path: str | Path, csv_path: str | Path, caption: str
) -> None:
    """Write Table VI: the Aggregate rows as LaTeX, every row unrounded as CSV (Aggregate rows last)."""
    every_row = pd.concat([family_rows, aggregate_rows], ignore_index=True)
    write_table(aggregate_rows, HELIPR_COLUMNS, tex_path, csv_path, caption, "tab:helipr_fixed", csv_rows=every_row)
