"""The runtime table (paper Sec. V-F): QCSA's overhead, G-ICP/q, gate cost and expected verifier cost.

The CSV holds the tidy rows of :func:`qcsa.diagnostics.runtime.runtime_rows` (one per (descriptor,
policy), plus ``descriptor="Aggregate"`` per policy; columns
:data:`qcsa.diagnostics.runtime.RUNTIME_CSV_COLUMNS`). The LaTeX table has one row per family, the two
policies side by side, and the Aggregate row below a rule. Its numbers are timings: the one tracked table
that differs between runs and machines.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from qcsa.descriptors.registry import descriptor_label
from qcsa.diagnostics.runtime import AGGREGATE, QCSA, TOP1, TimedSequence
from qcsa.report.tables import Column, escape_latex, write_table

OVERHEAD_KEYS = ("overhead_ms_q", "overhead_min_ms_q", "overhead_max_ms_q")
RUNTIME_COLUMNS = [
    Column("family", "Descriptor", "l"),
    Column("queries", "Queries", fmt="{:.0f}"),
    Column("overhead", "Overhead [ms/q]"),
    Column("qcsa_gicp_q", "G-ICP/q QCSA", fmt="{:.3f}"),
    Column("top1_gicp_q", "G-ICP/q Top1", fmt="{:.3f}"),
    Column("gate_pairs", "Pairs", fmt="{:.0f}"),
    Column("gate", "Gate mean/med./p95 [ms]"),
    Column("top1_verifier", "Top1 cost [ms/q]", fmt="{:.1f}"),
    Column("qcsa_verifier", "QCSA cost [ms/q]", fmt="{:.1f}"),
]


def family_view(rows: pd.DataFrame) -> pd.DataFrame:
    """One LaTeX row per descriptor (the order of ``rows``): the two policies' columns side by side."""
    view = []
    for descriptor in dict.fromkeys(rows["descriptor"]):
        by_policy = rows[rows["descriptor"] == descriptor].set_index("policy")
        top1, qcsa = by_policy.loc[TOP1], by_policy.loc[QCSA]
        view.append({
            "family": descriptor_label(descriptor),
            "queries": qcsa["queries"],
            "overhead": "{:.2f} ({:.2f}--{:.2f})".format(*qcsa[list(OVERHEAD_KEYS)]),
            "qcsa_gicp_q": qcsa["gicp_q"],
            "top1_gicp_q": top1["gicp_q"],
            "gate_pairs": qcsa["gate_pairs"],
            "gate": f"{qcsa['gate_mean_ms']:.1f}/{qcsa['gate_median_ms']:.1f}/{qcsa['gate_p95_ms']:.1f}",
            "top1_verifier": top1["verifier_ms_q"],
            "qcsa_verifier": qcsa["verifier_ms_q"],
        })  # fmt: skip
    return pd.DataFrame(view, columns=[c.key for c in RUNTIME_COLUMNS])


def runtime_caption(
    sequence: TimedSequence, repeats: int, delta: float, machine: str, sample_pairs: int | None = None
) -> str:
    """The LaTeX caption: the timed sequence (and why), threads, repeats, the gate sample, the machine and how to
    read it."""
    sample = "" if sample_pairs is None else f" (among a uniform sample of {sample_pairs} requested pairs per family)"
    chosen = "set by runtime.sequence" if sequence.configured else "the highest of the evaluation sequences"
    seq = f"{escape_latex(sequence.name)} (wrong-far top-1 rate {sequence.alias_rate:.3f}, {chosen})"
    return (
        f"Online verifier cost on sequence {seq}, one thread, {escape_latex(machine)}. "
        f"Overhead: QCSA's descriptor-stage admission at $\\delta={delta:g}$ (segment paths, LLR lookups, best "
        f"segment, boundary, representatives, suppression) from the score file and the LOSO fold, ms per query, "
        f"mean (min--max) over {repeats} repeats; calibration, extraction and score matrices excluded. "
        "G-ICP/q: gate evaluations per query group on this sequence. Gate: the unique pairs Top1+G-ICP or "
        f"QCSA gated on this sequence{sample}, registered afresh with both scans' preprocessing (voxel grid, "
        "covariances), ms per registration. Cost: the expected online verifier cost per query, Top1 = "
        "G-ICP/q $\\times$ gate mean; QCSA = overhead + G-ICP/q $\\times$ gate mean. Aggregate: queries and "
        "evaluations summed over "
        "families, overhead over every repeat, gate over every family's pairs. Timings differ between runs."
    )


def map_closures_sentence(seq: str, n_keyframes: int, maps_ms: float, closures_ms: float) -> str:
    """The caption's MapClosures sentence: its milliseconds per keyframe on the timed sequence ``seq``."""
    return (
        f" MapClosures (its own front end, no descriptor) on {escape_latex(seq)}: {maps_ms + closures_ms:.1f} ms per "
        f"keyframe over its {n_keyframes} keyframes, one thread (local maps {maps_ms:.1f}, its voxel maps and closure "
        f"search {closures_ms:.1f}; timed in its closures job), map building and retrieval included, unlike the "
        "costs above."
    )


def write_runtime_table(rows: pd.DataFrame, tex_path: str | Path, csv_path: str | Path, caption: str) -> None:
    """Write the LaTeX table (one row per family, the Aggregate below) and the tidy CSV of ``rows``."""
    families = family_view(rows[rows["descriptor"] != AGGREGATE])
    aggregate = family_view(rows[rows["descriptor"] == AGGREGATE])
    write_table(families, RUNTIME_COLUMNS, tex_path, csv_path, caption, "tab:runtime", aggregate, csv_rows=rows)
