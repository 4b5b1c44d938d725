"""The ``admission_funnel`` table (LaTeX + CSV) and figure from :mod:`qcsa.diagnostics.funnel`.

The LaTeX keeps each policy's pooled row (all descriptor families; MapClosures' policies: their one run); the CSV
every row. Missing counts (MapClosures' query kinds, its gate-less policy's passes) are -- in the LaTeX and empty in
the CSV.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from qcsa.diagnostics.funnel import POOLED  # noqa: E402
from qcsa.policies import label  # noqa: E402
from qcsa.report.tables import Column, escape_latex, latex_table  # noqa: E402

FUNNEL_LATEX_COLUMNS = [
    Column("policy_label", "Policy", "l"),
    Column("queries", "Queries", fmt="{:d}"),
    Column("triggered_split", "Trig. (pos/HN/amb/none)", "r"),
    Column("representatives", "Reps.", fmt="{:d}"),
    Column("suppressed", "Supp.", fmt="{:d}"),
    Column("gate_evaluations", "G-ICP", fmt="{:d}"),
    Column("passed", "Passed", fmt="{:d}"),
    Column("factors", "Factors", fmt="{:d}"),
    Column("tp", "TP", fmt="{:d}"),
    Column("fp_split", "FP (near/rev./wrong)", "r"),
]


def _latex_rows(table: pd.DataFrame) -> pd.DataFrame:
    pooled = table[table["descriptor"] == POOLED].copy()
    pooled["policy_label"] = [label(p, "admission_funnel") for p in pooled["policy"]]
    pooled["triggered_split"] = [
        f"{r.triggered}"
        if pd.isna(r.triggered_positive)  # no query kinds (MapClosures: no descriptor)
        else f"{r.triggered} ({r.triggered_positive}/{r.triggered_hard_negative}/{r.triggered_ambiguous}/"
        f"{r.triggered_no_path})"
        for r in pooled.itertuples()
    ]
    pooled["fp_split"] = [f"{r.fp} ({r.fp_near_miss}/{r.fp_reverse_revisit}/{r.fp_wrong})" for r in pooled.itertuples()]
    return pooled


def funnel_caption(dataset: str, delta: float, near_miss_m: float, map_closures: bool = False) -> str:
    """The LaTeX caption of the funnel table: what is pooled and what each stage counts (and, with
    ``map_closures``, what MapClosures' rows count)."""
    caption = (
        f"Admission funnel on {escape_latex(dataset)}, every descriptor family and sequence pooled (QCSA at "
        f"$\\delta={delta:g}$, the main horizon; SeqSLAM cut to QCSA's budget): triggered queries by kind (a "
        "reference-positive candidate path / all clear hard negatives / ambiguous / no path), representative "
        "pairs, suppressed ones, G-ICP evaluations, passing ones, factors; false factors split into near misses "
        f"(within {near_miss_m:g} m, correct measurement), correctly measured reverse-direction revisits and "
        "wrong ones."
    )
    if map_closures:
        caption += (
            " MapClosures (no descriptor, one run over the sequences): queries are the keyframes past the "
            "retrieval exclusion, triggered the query maps' anchor keyframes with a closure above its inlier "
            "threshold (no query kinds), Reps. those closures; without G-ICP its inlier test admits every one "
            "(no gate: Passed --)."
        )
    return caption


def write_funnel(table: pd.DataFrame, tex_path: str | Path, csv_path: str | Path, caption: str) -> None:
    """Write the LaTeX table (pooled rows per policy) and the CSV (every row)."""
    for path in (Path(tex_path), Path(csv_path)):
        path.parent.mkdir(parents=True, exist_ok=True)
    Path(tex_path).write_text(latex_table(_latex_rows(table), FUNNEL_LATEX_COLUMNS, caption, "tab:admission_funnel"))
    table.to_csv(csv_path, index=False)


STAGES = [
    ("queries", "queries"),
    ("triggered", "triggered"),
    ("representatives", "reps."),
    ("gate_evaluations", "G-ICP evals"),
    ("passed", "passed"),
    ("factors", "factors"),
]
TRIGGER_PARTS = [("triggered_positive", "positive"), ("triggered_hard_negative", "clear HN"),
                 ("triggered_ambiguous", "ambiguous"), ("triggered_no_path", "no path")]  # fmt: skip
FACTOR_PARTS = [("tp", "TP"), ("fp_near_miss", "FP near miss"), ("fp_reverse_revisit", "FP reverse"),
                ("fp_wrong", "FP wrong")]  # fmt: skip


def plot_funnel(table: pd.DataFrame, path: str | Path) -> None:
    """Left: pooled stage counts per policy (log scale). Right: the composition of each policy's triggered
    queries (by query kind) and of its factors (TP and the kinds of FP), as shares."""
    pooled = table[table["descriptor"] == POOLED].set_index("policy")
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4), constrained_layout=True)
    x, width = np.arange(len(STAGES)), 0.8 / len(pooled)
    for k, (policy, row) in enumerate(pooled.iterrows()):
        counts = np.array([0 if pd.isna(row[key]) else row[key] for key, _ in STAGES], dtype=float)
        bars = left.bar(x + (k - (len(pooled) - 1) / 2) * width, np.maximum(counts, 0.5), width,
                        label=label(policy, "admission_funnel"))  # fmt: skip
        shown = ["--" if pd.isna(row[key]) else f"{int(row[key])}" for key, _ in STAGES]
        left.bar_label(bars, labels=shown, fontsize=6, rotation=90, padding=2)
    left.set_yscale("log")
    left.set_xticks(x, [label for _, label in STAGES], rotation=20)
    left.set_ylabel("count (all families and sequences)")
    left.set_title("admission funnel")
    left.legend(fontsize=8)
    colours = plt.get_cmap("tab10").colors
    labels, y = [], 0
    for policy, row in pooled.iterrows():
        for stage, parts, offset in (("triggered", TRIGGER_PARTS, 0), ("factors", FACTOR_PARTS, 4)):
            if any(pd.isna(row[key]) for key, _ in parts):
                continue  # no query kinds (MapClosures)
            total, start = max(row[stage], 1), 0.0
            for j, (key, part) in enumerate(parts):
                share = row[key] / total
                right.barh(y, share, left=start, color=colours[j + offset], label=part if len(labels) < 2 else None)
                start += share
            labels.append(f"{label(policy, 'admission_funnel')}: {stage}")
            y += 1
    right.set_yticks(range(len(labels)), labels, fontsize=8)
    right.invert_yaxis()
    right.set_xlim(0, 1)
    right.set_xlabel("share")
    right.set_title("triggered queries by kind, factors by TP / kind of FP")
    right.legend(fontsize=7, ncols=4, loc="upper center", bbox_to_anchor=(0.5, -0.15))
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
