"""The runtime table (paper Sec. V-F): QCSA's overhead, G-ICP/q, gate cost and expected verifier cost.

The CSV holds the tidy rows of :func:`qcsa.diagnostics.runtime.runtime_rows` (one per (descriptor,
policy), plus ``descriptor="Aggregate"`` per policy; columns
:data:`qcsa.diagnostics.runtime.RUNTIME_CSV_COLUMNS`), then MapClosures' rows
(:func:`qcsa.diagnostics.runtime.map_closures_rows`, one per MapClosures policy, descriptor ``map_closures``), which
add the columns :data:`qcsa.diagnostics.runtime.MAP_CLOSURES_RUNTIME_COLUMNS` (empty in the families' rows). The
LaTeX table has one row per family, the two policies side by side, and the Aggregate row below a rule; below it a
second tabular holds MapClosures' rows in milliseconds per keyframe (:data:`MAP_CLOSURES_COLUMNS`). Its numbers are
timings: the one tracked table that differs between runs and machines.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from qcsa.descriptors.registry import descriptor_label
from qcsa.diagnostics.runtime import AGGREGATE, QCSA, TOP1, TimedSequence
from qcsa.policies import label
from qcsa.report.tables import Column, escape_latex, format_cell, latex_table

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
#: The columns of MapClosures' tabular, below the families' (:func:`map_closures_view`).
MAP_CLOSURES_COLUMNS = [
    Column("label", "Policy", "l"),
    Column("keyframes", "Keyframes", fmt="{:.0f}"),
    Column("local_maps", "Local maps", fmt="{:.0f}"),
    Column("maps_ms_kf", "Maps [ms/kf]", fmt="{:.2f}"),
    Column("closures_ms_kf", "Closures [ms/kf]", fmt="{:.2f}"),
    Column("gicp_q", "G-ICP/q", fmt="{:.3f}"),
    Column("gate_pairs", "Pairs", fmt="{:.0f}"),
    Column("gate", "Gate mean/med./p95 [ms]"),
    Column("cost_ms_kf", "Cost [ms/kf]", fmt="{:.2f}"),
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


#: The caption's sentence on MapClosures' tabular.
MAP_CLOSURES_CAPTION = (
    " Below: MapClosures (its own front end, no descriptor) on the same sequence, one thread, ms per keyframe (kf) "
    "of the sequence: Maps, building its local maps along the odometry (reading the keyframes' scans, moving them "
    "into the anchor frame, thinning); Closures, its voxel maps and closure search (map-closures in its own "
    "process); both timed once, in its closures job. G-ICP/q, Pairs and Gate as above, for the closures' keyframe "
    "pairs MapClosures+G-ICP registers (none without G-ICP, whose inlier test admits). Cost: Maps + Closures + "
    "G-ICP evaluations $\\times$ gate mean over the keyframes; map building and retrieval included, unlike the "
    "costs above."
)


def map_closures_view(rows: pd.DataFrame) -> pd.DataFrame:
    """One LaTeX row per MapClosures policy (the order of ``rows``, :func:`qcsa.diagnostics.runtime.map_closures_rows`):
    its catalogue label, ms per keyframe, G-ICP/q and the gate statistics (-- without timed pairs)."""
    view = rows.assign(label=[label(name, "runtime") for name in rows["policy"]])
    view["gate"] = [
        f"{r.gate_mean_ms:.1f}/{r.gate_median_ms:.1f}/{r.gate_p95_ms:.1f}" if r.gate_pairs else np.nan
        for r in rows.itertuples()
    ]
    return view[[c.key for c in MAP_CLOSURES_COLUMNS]].reset_index(drop=True)


def map_closures_tabular(view: pd.DataFrame) -> list[str]:
    """The lines of MapClosures' tabular (:data:`MAP_CLOSURES_COLUMNS`), set below the families' one."""
    lines = [r"\par\medskip", rf"\begin{{tabular}}{{{''.join(c.align for c in MAP_CLOSURES_COLUMNS)}}}", r"\toprule"]
    lines += [" & ".join(c.header for c in MAP_CLOSURES_COLUMNS) + r" \\", r"\midrule"]
    for _, row in view.iterrows():
        lines.append(" & ".join(format_cell(row[c.key], c.fmt) for c in MAP_CLOSURES_COLUMNS) + r" \\")
    return [*lines, r"\bottomrule", r"\end{tabular}"]


def write_runtime_table(
    rows: pd.DataFrame,
    tex_path: str | Path,
    csv_path: str | Path,
    caption: str,
    map_closures: pd.DataFrame | None = None,
) -> None:
    """Write the LaTeX table (one row per family, the Aggregate below; MapClosures' tabular below that when
    ``map_closures`` has rows) and the tidy CSV of ``rows`` followed by ``map_closures``."""
    families = family_view(rows[rows["descriptor"] != AGGREGATE])
    aggregate = family_view(rows[rows["descriptor"] == AGGREGATE])
    text = latex_table(families, RUNTIME_COLUMNS, caption, "tab:runtime", aggregate)
    csv_rows = rows
    if map_closures is not None and len(map_closures):
        end = "\\end{table}\n"
        text = text.removesuffix(end) + "\n".join(map_closures_tabular(map_closures_view(map_closures))) + "\n" + end
        counts = {"keyframes": "Int64", "local_maps": "Int64"}  # integers, empty in the families' rows
        csv_rows = pd.concat([rows, map_closures], ignore_index=True).astype(counts)
    tex_path, csv_path = Path(tex_path), Path(csv_path)
    for path in (tex_path, csv_path):
        path.parent.mkdir(parents=True, exist_ok=True)
    tex_path.write_text(text)
    csv_rows.to_csv(csv_path, index=False)
