"""The worlds study: the claims table (:mod:`qcsa.report.claims`) on world overlays, one row block per world.

Each study world's configuration (:func:`qcsa.pipeline.worlds.world_run_config`) runs the pipeline's
``claims_table`` under ``results/world_<name>/`` (``workflow/rules/worlds.smk``); :func:`world_blocks` stacks
the default run's claims and each world's into ``claims_worlds`` (CSV columns :data:`CLAIMS_WORLDS_COLUMNS`, one
block of rows per world, the default first).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import pandas as pd

from qcsa.report.claims import CLAIMS_CSV_COLUMNS, TIMED_CLAIMS, tracked_cells
from qcsa.report.tables import escape_latex, format_cell, latex_opening

CLAIMS_WORLDS_COLUMNS = ("world", "dataset", *CLAIMS_CSV_COLUMNS)
HOLDS_VALUES = ("yes", "no", "n.a.")
def world_blocks(blocks: Mapping[str, tuple[str, pd.DataFrame]]) -> pd.DataFrame:
    """One block of claim rows per world, in the order given: ``{world: (dataset, claims rows)}``.

    Each claims frame has the columns of :data:`qcsa.report.claims.CLAIMS_CSV_COLUMNS`; the result adds
    ``world`` and ``dataset`` in front (:data:`CLAIMS_WORLDS_COLUMNS`).
    """
    frames = []
    for world, (dataset, rows) in blocks.items():
        missing = set(CLAIMS_CSV_COLUMNS) - set(rows.columns)
        if missing:
            raise ValueError(f"world {world!r}: claims rows lack columns {sorted(missing)}")
        frames.append(rows.loc[:, list(CLAIMS_CSV_COLUMNS)].assign(world=world, dataset=dataset))
    return pd.concat(frames, ignore_index=True).loc[:, list(CLAIMS_WORLDS_COLUMNS)]


def holds_counts(rows: pd.DataFrame) -> pd.DataFrame:
    """Per world (in block order): how many claims hold (yes), fail (no) and are undefined (n.a.)."""
    counts = pd.crosstab(rows["world"], rows["holds"]).reindex(columns=list(HOLDS_VALUES), fill_value=0)
    return counts.reindex(rows["world"].drop_duplicates())


def claims_worlds_caption(
    descriptions: Mapping[str, str], families: Mapping[str, list[str]], sweeps: Mapping[str, Mapping[str, list]]
) -> str:
    """The LaTeX caption: per world (in block order) what it is, its descriptor families and its sweeps."""
    worlds = "; ".join(
        f"\\textbf{{{escape_latex(world)}}}: {escape_latex(description)} "
        f"(families {escape_latex(', '.join(families[world]))}; sweeps $\\delta \\in \\{{"
        f"{', '.join(f'{d:g}' for d in sweeps[world]['delta'])}\\}}$, horizons "
        f"{', '.join(f'[{a}, {b}]' for a, b in sweeps[world]['horizon'])})"
        for world, description in descriptions.items()
    )
    return (
        "Claims of the paper's Sec.~V, tested as in the claims table, on the default world and on study worlds, "
        f"one block per world. {worlds}. The study worlds run with shorter sweeps (two deltas, two horizons), which "
        "keeps the study within an hour on two cores. "
        "Paper: the paper's numbers; ours: that world's; holds: yes/no/n.a. as in the claims table."
    )


def claims_worlds_latex(rows: pd.DataFrame, caption: str, label: str = "tab:claims_worlds") -> str:
    """The stacked claims as a booktabs ``table*``: a header line per world with its yes/no/n.a. counts."""
    counts = holds_counts(rows[~rows["claim"].isin(TIMED_CLAIMS)])
    lines = [
        *latex_opening(caption, label, "lp{7.0cm}p{3.2cm}p{3.6cm}l", wide=True, tabcolsep_pt=3),
        r"Table & Claim (test) & Paper & Ours & Holds \\",
    ]
    for world, block in rows.groupby("world", sort=False):
        yes, no, undefined = (int(counts.loc[world, value]) for value in HOLDS_VALUES)
        header = (f"World {world} (dataset {block['dataset'].iloc[0]}): {yes} yes, {no} no, {undefined} n.a., "
                  f"{int(block['claim'].isin(TIMED_CLAIMS).sum())} timed")  # fmt: skip
        lines += [r"\midrule", rf"\multicolumn{{5}}{{l}}{{\textbf{{{escape_latex(header)}}}}} \\"]
        previous = None
        for row in block.to_dict(orient="records"):
            if row["table"] != previous and previous is not None:
                lines.append(r"\cmidrule(lr){1-5}")
            name = "" if row["table"] == previous else row["table"]
            cells = [name, row["claim"], row["paper"], *tracked_cells(row)]
            lines.append(" & ".join(format_cell(c, "{}") for c in cells) + r" \\")
            previous = row["table"]
    lines += [r"\bottomrule", r"\end{tabular}", r"\end{table*}", ""]
    return "\n".join(lines)


def write_claims_worlds(rows: pd.DataFrame, tex_path: str | Path, csv_path: str | Path, caption: str) -> None:
    """Write the stacked claims as LaTeX and CSV (columns :data:`CLAIMS_WORLDS_COLUMNS`)."""
    for path in (Path(tex_path), Path(csv_path)):
        path.parent.mkdir(parents=True, exist_ok=True)
    Path(tex_path).write_text(claims_worlds_latex(rows, caption))
    rows.to_csv(csv_path, index=False)
